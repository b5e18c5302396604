"""Ray gives the same rows as the process pool (skipped where the optional ray extra is absent)."""

import functools
import os
from pathlib import Path

import pytest

from agrnav.bench.navigation import BenchConfig, read_rows, run_benchmark, run_trial

ray = pytest.importorskip("ray")
from fakes import fake_execute  # noqa: E402 - after the skip


def _stable(rows):
    return sorted(tuple(sorted((k, v) for k, v in r.items() if not k.startswith("wall_"))) for r in rows)


@pytest.mark.slow  # starting a local Ray instance takes ~40 s on this machine
def test_ray_matches_process_pool(tmp_path):
    # Ray workers import the stand-in from this folder; started here, the backend joins this instance.
    here = str(Path(__file__).parent)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}})
    try:
        fn = functools.partial(run_trial, execute=fake_execute)
        base = dict(envs=("square_room",), methods=("zhang", "agrnav"), trials=3, seed=11, workers=2, plots=False)
        a = run_benchmark(BenchConfig(out_dir=str(tmp_path / "pool"), **base), trial_fn=fn)
        b = run_benchmark(BenchConfig(out_dir=str(tmp_path / "ray"), backend="ray", **base), trial_fn=fn)
        assert _stable(read_rows(a / "results.jsonl")) == _stable(read_rows(b / "results.jsonl"))
    finally:
        ray.shutdown()
