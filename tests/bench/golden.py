"""Golden benchmark rows: seed 0, one trial per world and network-free method (shared by the test
and benchmarks/golden_rows.py, which regenerates them on a deliberate change)."""

from __future__ import annotations

import math
from pathlib import Path

GOLDEN_FILE = Path(__file__).with_name("golden_rows.json")
ENVS = ("square_room", "corridor")
METHODS = ("fan", "zhang", "agrnav_nopred", "oracle_window", "oracle_world")
#: Pinned exactly: the outcome and the counts; to a relative 1e-6: the continuous metrics.
EXACT = ("env", "method", "outcome", "replans", "takeoffs", "camera_frames", "perception_calls", "plan_failures")
CLOSE = ("time_s", "path_length_m", "energy_j", "air_time_s", "ground_dist_m", "max_height_m")


def compute_rows() -> list[dict]:
    from agrnav.sim.episode import EpisodeConfig, run_episode
    from agrnav.sim.methods import make_method
    from agrnav.world.generators import make_world

    rows = []
    for env in ENVS:
        world = make_world(env, 0)
        for m in METHODS:
            metrics = run_episode(world, make_method(m), EpisodeConfig(), seed=0).metrics
            rows.append({"env": env, "method": m, **{k: metrics[k] for k in EXACT[2:] + CLOSE}})
    return rows


def differences(pinned: list[dict], rows: list[dict]) -> list[str]:
    want = {(r["env"], r["method"]): r for r in pinned}
    out = []
    for r in rows:
        p = want.get((r["env"], r["method"]))
        if p is None:
            out.append(f"{r['env']}/{r['method']}: not pinned")
            continue
        for k in EXACT:
            if p[k] != r[k]:
                out.append(f"{r['env']}/{r['method']} {k}: pinned {p[k]!r}, now {r[k]!r}")
        for k in CLOSE:
            if not math.isclose(p[k], r[k], rel_tol=1e-6, abs_tol=1e-9):
                out.append(f"{r['env']}/{r['method']} {k}: pinned {p[k]!r}, now {r[k]!r}")
    return out
