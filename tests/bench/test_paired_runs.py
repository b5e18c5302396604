"""benchmarks/paired_runs.py: rows of two runs labelled and paired on (env, trial) against a reference row,
the saving checked by hand."""

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "paired_runs.py"


def _module():
    spec = importlib.util.spec_from_file_location("paired_runs", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run(folder: Path, method: str, energies, outcomes=None):
    folder.mkdir()
    with open(folder / "results.jsonl", "w") as f:
        for t, e in enumerate(energies):
            out = "success" if outcomes is None else outcomes[t]
            f.write(json.dumps({"env": "square_room", "method": method, "trial": t, "outcome": out, "energy_j": e,
                                "air_time_s": 1.0}) + "\n")


def test_runs_are_labelled_and_paired_on_the_trials_both_finished(tmp_path, capsys):
    pr = _module()
    _run(tmp_path / "a", "agrnav_nopred", [1000.0, 2000.0, 3000.0])
    _run(tmp_path / "b", "agrnav", [900.0, 1700.0, 100.0], ["success", "success", "timeout"])
    pr.main(["--reference", "agrnav_nopred@base", f"base={tmp_path / 'a'}", f"w60={tmp_path / 'b'}"])
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if "agrnav@w60" in line)
    # trials 0 and 1 only (2 timed out): differences -100, -300 J on a reference mean of 1500 J -> 13.3 % saved
    assert "| 3 | 2 |" in row and "| 2 | 13.3 [" in row
    with pytest.raises(SystemExit, match="--reference"):
        pr.main(["--reference", "fan@base", f"base={tmp_path / 'a'}"])
    with pytest.raises(SystemExit, match="label=folder"):
        pr.main(["--reference", "agrnav_nopred@base", str(tmp_path / "a")])
