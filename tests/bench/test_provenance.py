"""provenance.json (agrnav.provenance): what produced a benchmark folder, one record per run, appended."""

import functools
import json
import subprocess
import sys
from datetime import datetime
from pathlib import Path

import pytest
from fakes import fake_execute

import agrnav
from agrnav.bench.navigation import BenchConfig, run_benchmark, run_trial
from agrnav.errors import BadInputFileError
from agrnav.provenance import (
    finish_provenance,
    git_state,
    read_provenance,
    recorded_run,
    write_provenance,
)

FAKE = functools.partial(run_trial, execute=fake_execute)
ROOT = Path(__file__).resolve().parents[2]


def _git(*args, cwd=ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout.strip()


def _cfg(tmp_path, **kw):
    return BenchConfig(envs=("corridor",), methods=("zhang",), trials=2, seed=1, workers=1,
                       out_dir=str(tmp_path / "run"), plots=False, **kw)


def test_a_benchmark_folder_records_its_run_with_the_checkouts_revision(tmp_path):
    # the package under test is this checkout's (PYTHONPATH=src or an editable install of it)
    assert Path(agrnav.__file__).resolve().is_relative_to(ROOT)
    out = run_benchmark(_cfg(tmp_path), trial_fn=FAKE)
    data = json.loads((out / "provenance.json").read_text())
    assert data["format"] == 1 and len(data["runs"]) == 1
    run = data["runs"][0]
    assert run["git"]["revision"] == _git("rev-parse", "HEAD")
    assert run["git"]["dirty"] == bool(_git("status", "--porcelain", "--untracked-files=no"))
    assert Path(run["git"]["root"]).resolve() == ROOT
    started, ended = (datetime.fromisoformat(run[k]) for k in ("started_utc", "ended_utc"))
    assert started.utcoffset().total_seconds() == 0 and started <= ended
    assert run["status"] == "completed" and run["extra"] == {"kind": "bench", "resume": False}
    assert run["command_line"] == sys.argv
    assert set(run["packages"]) == {"agrnav", "numpy", "scipy", "torch", "numba"}
    import numpy

    assert run["packages"]["numpy"] == numpy.__version__
    assert run["python"]["version"] == ".".join(map(str, sys.version_info[:3]))
    assert isinstance(run["cpu_count"], int) and run["cpu_count"] >= 1 and run["platform"] and run["machine"]
    torch = sys.modules.get("torch")  # only reported when the process imported torch
    assert run["torch_threads"] == (torch.get_num_threads() if torch is not None else None)


def test_resuming_appends_a_run_and_keeps_the_first(tmp_path):
    out = run_benchmark(_cfg(tmp_path), trial_fn=FAKE)
    first = read_provenance(out)["runs"][0]
    run_benchmark(_cfg(tmp_path, resume=True), trial_fn=FAKE)
    runs = read_provenance(out)["runs"]
    assert len(runs) == 2 and runs[0] == first
    assert runs[1]["extra"]["resume"] is True and runs[1]["ended_utc"] is not None
    assert runs[1]["started_utc"] >= first["ended_utc"]


def test_a_failed_or_interrupted_run_says_so_and_a_started_one_has_no_end(tmp_path):
    path = write_provenance(tmp_path / "f", command_line=["agrnav", "x"], extra={"kind": "test"})
    run = read_provenance(path.parent)["runs"][-1]
    assert run["ended_utc"] is None and run["status"] is None and run["command_line"] == ["agrnav", "x"]
    finish_provenance(path.parent, extra={"steps": 3})
    run = read_provenance(path.parent)["runs"][-1]
    assert run["status"] == "completed" and run["extra"] == {"kind": "test", "steps": 3}
    with pytest.raises(RuntimeError), recorded_run(tmp_path / "f"):
        raise RuntimeError("disk full")
    with pytest.raises(KeyboardInterrupt), recorded_run(tmp_path / "f"):
        raise KeyboardInterrupt
    runs = read_provenance(tmp_path / "f")["runs"]
    assert [r["status"] for r in runs] == ["completed", "failed", "interrupted"]
    assert runs[1]["extra"]["error"] == "RuntimeError: disk full"


def test_no_git_checkout_gives_null_and_a_foreign_file_is_named(tmp_path):
    assert git_state(tmp_path) is None  # not a checkout
    # a package copied into a folder that some other repository holds untracked (a venv in a project)
    subprocess.run(["git", "init", "-q", str(tmp_path / "repo")], check=True)
    pkg = tmp_path / "repo" / "venv" / "agrnav"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    assert git_state(pkg) is None
    assert git_state(ROOT / "src" / "agrnav")["revision"] == _git("rev-parse", "HEAD")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "provenance.json").write_text('["not", "runs"]')
    with pytest.raises(BadInputFileError, match=r"bad/provenance.json: expected a JSON object with a 'runs' list"):
        write_provenance(tmp_path / "bad")
