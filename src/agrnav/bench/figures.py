"""Figures outside a benchmark run: a finished run's figures drawn again for chosen trials (`redraw_figures`,
`agrnav figures`) and one demo episode with its figure (`demo`, `agrnav demo`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from agrnav.bench.navigation import BenchConfig, _table_rows, _unique, _writable_dir, read_rows
from agrnav.config import load_yaml
from agrnav.errors import BadArgumentError
from agrnav.sim.episode import EpisodeConfig


def traced_trials(run_dir: str | Path) -> dict[str, list[int]]:
    """env -> the trials with at least one saved trace in run_dir/traces (sorted)."""
    out: dict[str, set[int]] = {}
    for f in (Path(run_dir) / "traces").glob("*__*__*.npz"):
        env, _, trial = f.stem.split("__")
        if trial.isdigit():
            out.setdefault(env, set()).add(int(trial))
    return {e: sorted(t) for e, t in sorted(out.items())}


def redraw_figures(run_dir: str | Path, trials=None) -> list[Path]:
    """Draw the figures of a benchmark run folder again from its rows and traces (`agrnav figures`):
    the paths and heights of `trials` (default the run's `figure_trials`), every one of which must have
    a saved trace, and the bars; returns the figure paths. The run's plug-ins are loaded first (their
    worlds are drawn from `make_world` like the shipped ones). A folder a benchmark is still writing (its lock held
    by a live process) is refused."""
    from agrnav.bench.report import summarize
    from agrnav.errors import BadInputFileError
    from agrnav.plugins import load_plugins
    from agrnav.viz.bench_plots import plot_benchmark

    run = Path(run_dir)
    for name in ("results.jsonl", "config.yaml"):
        if not (run / name).is_file():
            raise BadInputFileError(f"{run / name}: expected the {name} of a benchmark run folder, found no such "
                                    f"file")
    cfg = load_yaml(BenchConfig, run / "config.yaml")
    load_plugins(cfg.plugins)
    chosen = cfg.figure_trials if trials is None else tuple(trials)
    bad = [t for t in chosen if isinstance(t, bool) or not isinstance(t, int) or t < 0]
    if bad or not chosen:
        raise BadArgumentError(f"trials: expected one or more trial numbers >= 0, found {list(chosen)!r}")
    have = traced_trials(run)
    saved = sorted({t for ts in have.values() for t in ts})
    missing = [t for t in chosen if t not in saved]
    if missing:
        raise BadArgumentError(f"trials: expected trials with saved traces in {run / 'traces'} ({saved}), found "
                               f"{missing} without one (agrnav bench --figure-trials N saves them)")
    from agrnav.folder_lock import FolderLock

    with FolderLock(run / ".lock"):  # not while a benchmark is still writing the folder
        rows = _table_rows(cfg, _unique(read_rows(run / "results.jsonl")))
        if not rows:
            raise BadInputFileError(f"{run / 'results.jsonl'}: expected rows of the run's worlds and methods, "
                                    f"found none")
        return plot_benchmark(run, rows, summarize(rows, cfg.confidence), trials=sorted(set(chosen)))


def demo(out_dir: str | Path = "out/demo", seed: int = 0, method: str = "agrnav", env: str = "square_room",
         episode: EpisodeConfig | None = None, checkpoints_dir: str | None = None,
         perception_dtype: str = "auto", rerun: str | Path | None = None) -> dict:
    """One episode of `method` in `env` (world seed `seed`): a figure and a short summary dict.

    `rerun`: also write the episode's 3D recording to this `.rrd` file (agrnav.viz.rerun_log; the
    optional extra `viewer`), checked before the episode runs."""
    from agrnav.sim.episode import run_episode
    from agrnav.sim.methods import limit_threads, make_method
    from agrnav.viz.bench_plots import plot_episode
    from agrnav.world.generators import make_world

    if rerun is not None:
        from agrnav.viz.rerun_log import check_target

        check_target(rerun)
    out = _writable_dir(Path(out_dir))
    t0 = time.perf_counter()
    world = make_world(env, int(seed))
    m = make_method(method, checkpoints_dir=checkpoints_dir, perception_dtype=perception_dtype)
    prev = limit_threads(1)  # one thread, as the benchmark's workers: faster on this 2-core machine, same numbers
    try:
        result = run_episode(world, m, episode or EpisodeConfig(), seed=int(seed), record_trace=True)
    finally:
        if prev is not None:
            limit_threads(prev)
    fig = plot_episode(world, result.trace, out / "demo.png", title=f"{method} in {env} (seed {seed})")
    keys = ("outcome", "time_s", "path_length_m", "energy_j", "avg_power_w", "air_time_s", "ground_time_s",
            "takeoffs", "replans")
    summary = {k: result.metrics.get(k) for k in keys}
    summary.update({"method": method, "env": env, "seed": int(seed), "figure": str(fig)})
    if rerun is not None:
        from agrnav.viz.rerun_log import log_episode

        summary["rerun"] = str(log_episode(result.trace, world, rerun))
    summary["wall_s"] = round(time.perf_counter() - t0, 3)
    (out / "demo.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


__all__ = ["demo", "redraw_figures", "traced_trials"]
