"""Stand-in trial functions for the runner tests (importable by name in worker processes)."""

import time

import numpy as np


def fake_execute(spec):
    """Metrics that depend only on (world seed, method): what a deterministic episode gives."""
    rng = np.random.default_rng([spec.world_seed, len(spec.method)])
    t = float(rng.uniform(8, 20))
    outcome = "success" if rng.random() < 0.8 else "collision"
    return {"outcome": outcome, "time_s": t, "path_length_m": t * 2.0, "avg_power_w": float(rng.uniform(200, 900)),
            "energy_j": t * 500.0, "air_time_s": t * 0.2, "wall_total_s": float(np.random.default_rng().random())}, \
        ({"t_s": np.arange(3.0), "p_m": np.zeros((3, 3))} if spec.want_trace else None)


def raising_execute(spec):
    if spec.trial == 1:
        raise RuntimeError("planner exploded")
    return fake_execute(spec)


def slow_execute(spec):
    """Trial 0 sleeps 10 s, then (when `$AGRNAV_TEST_SLEEP_DONE` names a file) writes that file: a sleep cut short
    by the time limit leaves it unwritten."""
    if spec.trial == 0:
        time.sleep(10.0)
        import os
        from pathlib import Path

        if os.environ.get("AGRNAV_TEST_SLEEP_DONE"):
            Path(os.environ["AGRNAV_TEST_SLEEP_DONE"]).write_text("slept the whole 10 s")
    return fake_execute(spec)


def exiting_execute(spec):
    """Trial 1's worker dies on the spot (what a crash in native code or os._exit does)."""
    import os

    if spec.trial == 1:
        os._exit(3)
    return fake_execute(spec)


def sigkilled_execute(spec):
    """Trials 0 and 2 are killed by SIGKILL (what the OOM killer does)."""
    import os
    import signal

    if spec.trial in (0, 2):
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_execute(spec)


def native_hang_execute(spec):
    """Trial 0 spins for a minute inside one compiled call, where no Python signal handler can run; its worker's
    pid is written first to `$AGRNAV_TEST_HANG_DIR/METHOD.pid` (when set), for the test to check it was killed."""
    if spec.trial == 0:
        import os
        from pathlib import Path

        import numba

        if os.environ.get("AGRNAV_TEST_HANG_DIR"):
            Path(os.environ["AGRNAV_TEST_HANG_DIR"], f"{spec.method}.pid").write_text(str(os.getpid()))

        @numba.njit(cache=False)
        def spin(seconds):
            x = 0.0
            for i in range(int(seconds * 4e8)):
                x += (i % 7) * 1e-9
            return x

        spin(60.0)
    return fake_execute(spec)


def world_execute(spec):
    """`fake_execute`, after building the trial's world in this process (a worker must know the world's
    name: a plug-in's world needs the plug-in loaded there); adds its primitive count and the pid."""
    import os

    from agrnav.world.generators import make_world

    world = make_world(spec.env, spec.world_seed)
    metrics, trace = fake_execute(spec)
    return {**metrics, "primitives": len(world.primitives), "pid": os.getpid()}, trace
