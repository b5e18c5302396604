"""A process pool in which a fault costs one trial: dying workers, hangs in native code.

`concurrent.futures.ProcessPoolExecutor` breaks as a whole when one worker dies (every pending
future fails with BrokenProcessPool) and cannot stop one task that hangs inside native code. The
benchmark needs both (docs/bad_inputs.md, fault rows), so this pool keeps `workers` long-lived
processes, each fed one trial at a time through its own pipe, and watches each one:

- a worker that dies while running a trial (SIGKILL by the OOM killer, `os._exit`, a segfault)
  costs that trial only: it is reported through `on_fault(spec, "error", message with the exit code)`
  and the worker is replaced; every other trial runs;
- a trial still running `grace_s` after its own `time_limit_s` (the in-worker SIGALRM limit did not
  fire: a loop inside a numba or C call) is killed with its worker and reported as
  `"trial_timeout"`; the worker is replaced;
- a result that cannot be received (unpicklable) is an `"error"` of that trial.

Workers start with the spawn method (no state shared with the parent) and run `initializer()`
first. Results come back in completion order.
"""

from __future__ import annotations

import multiprocessing
import time
from collections import deque
from collections.abc import Callable
from multiprocessing.connection import wait

#: Seconds a trial may run past its own limit before the pool kills its worker.
GRACE_S = 1.0


def _serve(conn, initializer, trial_fn) -> None:
    if initializer is not None:
        initializer()
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        conn.send(trial_fn(spec))


class _Worker:
    def __init__(self, ctx, initializer, trial_fn) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, initializer, trial_fn), daemon=True)
        self.proc.start()
        child.close()
        self.spec = None
        self.deadline = 0.0

    def give(self, spec, grace_s: float) -> None:
        self.spec = spec
        self.deadline = time.monotonic() + float(spec.time_limit_s) + grace_s
        self.conn.send(spec)

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.proc.kill()
        else:
            try:
                self.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        self.proc.join(timeout=5.0)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def run_isolated(specs, workers: int, trial_fn: Callable, sink: Callable, on_fault: Callable,
                 initializer: Callable | None = None, grace_s: float = GRACE_S) -> None:
    """Run every spec (each with `time_limit_s`) on `workers` processes; `sink(row, trace)` gets each
    result, `on_fault(spec, outcome, message)` returns the row of a trial lost to a fault, which is then
    sunk too (see the module doc)."""
    ctx = multiprocessing.get_context("spawn")
    queue = deque(specs)
    pool: list[_Worker] = []
    try:
        while queue or any(w.spec is not None for w in pool):
            while len(pool) < min(workers, len(queue) + sum(w.spec is not None for w in pool)):
                pool.append(_Worker(ctx, initializer, trial_fn))
            for w in pool:
                if w.spec is None and queue:
                    w.give(queue.popleft(), grace_s)
            busy = [w for w in pool if w.spec is not None]
            timeout = max(0.0, min(w.deadline for w in busy) - time.monotonic())
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=min(timeout, 1.0)))
            for w in busy:
                spec = w.spec
                lost = None
                if w.conn in ready or w.conn.poll():
                    try:
                        out = w.conn.recv()
                    except (EOFError, OSError):
                        w.proc.join(timeout=1.0)
                        lost = ("error", f"worker process died while running this trial (exit code "
                                         f"{w.proc.exitcode})")
                    except Exception as e:  # noqa: BLE001 - e.g. a result that cannot be unpickled
                        lost = ("error", f"the trial's result could not be received: {type(e).__name__}: {e}")
                    else:
                        w.spec = None
                        sink(*out)
                        continue
                elif not w.proc.is_alive():
                    lost = ("error", f"worker process died while running this trial (exit code {w.proc.exitcode})")
                elif time.monotonic() > w.deadline:
                    lost = ("trial_timeout", f"trial exceeded its wall-clock limit of {spec.time_limit_s:g} s and "
                                             f"did not stop within {grace_s:g} s more (stuck in native code?): "
                                             f"its worker was killed")
                if lost is not None:
                    w.stop(kill=True)
                    pool.remove(w)
                    sink(on_fault(spec, *lost), None)
    finally:
        for w in pool:
            w.stop(kill=w.spec is not None)
