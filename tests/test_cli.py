import subprocess
import sys

import pytest

from agrnav.cli import build_parser, main


def test_help_and_version_run_as_module():
    out = subprocess.run([sys.executable, "-m", "agrnav", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("agrnav ")


@pytest.mark.parametrize("argv,word", [
    (["data", "synth", "--out", "x", "--frames", "0"], "frames"),
    (["data", "synth", "--out", "x", "--voxel-m", "-1"], "voxel-m"),
    (["bench", "--trials", "abc"], "trials"),
])
def test_bad_arguments_are_named(argv, word, capsys):
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(argv)
    assert e.value.code == 2
    assert word in capsys.readouterr().err


@pytest.mark.parametrize("flag,value", [("--trials", "0"), ("--workers", "0"), ("--figure-trials", "9"),
                                        ("--confidence", "nan")])
def test_bench_values_the_config_refuses_are_named_before_anything_runs(flag, value, capsys, tmp_path):
    """The generated bench flags are checked by BenchConfig's own validation (one rule): exit 2, the field named,
    no run folder made."""
    out = tmp_path / "run"
    assert main(["bench", flag, value, "--trials" if flag != "--trials" else "--seed", "3" if flag != "--trials"
                 else "0", "--out", str(out)]) == 2
    assert flag.lstrip("-").replace("-", "_") in capsys.readouterr().err and not out.exists()


def test_an_unknown_plan_method_is_named_with_the_registered_ones(capsys, tmp_path):
    # any registered method may plan (its planner is the benchmark's), so the name is checked by the registry
    assert main(["plan", "--method", "teleport", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "method" in err and "teleport" in err and "agrnav_nopred" in err


def test_evaluate_needs_exactly_one_source(capsys, tmp_path):
    assert main(["ssc", "evaluate", "--data", str(tmp_path)]) == 2
    assert "exactly one of --predictions" in capsys.readouterr().err
