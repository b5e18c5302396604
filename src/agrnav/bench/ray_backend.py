"""Run benchmark trials on a Ray cluster (optional extra: pip install 'agrnav[dist]').

The same `TrialSpec`s and the same trial function as the local process pool, as Ray tasks of one
CPU each; rows come back as tasks finish and go through the same sink (results.jsonl, resume), so
a Ray run and a process-pool run of one config give the same rows apart from wall-clock fields.
`address=None` starts a local Ray instance with `workers` CPUs; otherwise it joins the cluster at
`address` ("auto", "ray://host:10001", ...). A task that raises inside Ray (a worker that died)
is recorded as an `error` row; the run goes on.
"""

from __future__ import annotations

from collections.abc import Callable

from agrnav.errors import AgrnavError


def _ray():
    try:
        import ray
    except ImportError:
        raise AgrnavError("backend 'ray': the ray package is not installed; install the optional extra with "
                          "pip install 'agrnav[dist]' (or use backend 'process')") from None
    return ray


def _call(trial_fn: Callable, spec, plugins: tuple[str, ...] = ()):
    """The Ray task: `trial_fn` travels as an argument (Ray only decorates plain functions); the run's
    plug-ins are loaded first (once per worker process: loading is idempotent, agrnav.plugins)."""
    import os

    from agrnav.plugins import load_plugins

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    load_plugins(plugins)
    return trial_fn(spec)


def run_trials_ray(specs, address: str | None, workers: int, trial_fn: Callable, sink: Callable,
                   failure_row: Callable, plugins: tuple[str, ...] = ()) -> None:
    """Run `trial_fn(spec)` for every spec as Ray tasks; call `sink(row, trace)` as each finishes;
    a task that fails becomes `failure_row(spec, "error", message)` (the runner's row, passed in so
    that this module needs nothing from it). Each task loads `plugins` first (file plug-ins must exist
    at the same path on every node)."""
    ray = _ray()
    started_here = not ray.is_initialized()
    if started_here:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}})
        else:
            try:
                ray.init(address=address, log_to_driver=False)
            except (ConnectionError, RuntimeError, TimeoutError) as e:  # what ray raises when no cluster answers
                raise AgrnavError(f"--address: expected a running Ray cluster at {address!r}, found none "
                                  f"({type(e).__name__}: {e}); start one with `ray start --head`, or leave "
                                  f"--address out for a local instance") from None
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(_call)
        fn_ref = ray.put(trial_fn)
        refs = {remote.remote(fn_ref, s, tuple(plugins)): s for s in specs}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    row, trace = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - a lost task is a recorded failure, not the end
                    row, trace = failure_row(refs[ref], "error", f"ray task failed: {type(e).__name__}: {e}"), None
                sink(row, trace)
    finally:
        if started_here:
            ray.shutdown()
