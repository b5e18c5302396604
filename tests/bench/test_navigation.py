"""The benchmark runner's bookkeeping, with a stand-in episode (fast, deterministic per seed)."""

import functools
import json
from pathlib import Path

import pytest
from fakes import fake_execute, raising_execute, slow_execute, world_execute

from agrnav.bench.navigation import (
    BenchConfig,
    bench_config_from_args,
    read_rows,
    run_benchmark,
    run_trial,
    trial_specs,
)
from agrnav.errors import BadArgumentError, BadConfigError

FAKE = functools.partial(run_trial, execute=fake_execute)
WORLD = functools.partial(run_trial, execute=world_execute)


def _cfg(tmp_path, name="run", **kw):
    base = dict(envs=("square_room", "corridor"), methods=("zhang", "agrnav"), trials=4, seed=7, workers=1,
                out_dir=str(tmp_path / name), plots=False)
    base.update(kw)
    return BenchConfig(**base)


def _stable(rows):
    return sorted(tuple(sorted((k, v) for k, v in r.items() if not k.startswith("wall_"))) for r in rows)


def test_rows_config_and_summary_are_written(tmp_path):
    out = run_benchmark(_cfg(tmp_path), trial_fn=FAKE)
    rows = read_rows(out / "results.jsonl")
    assert len(rows) == 16
    assert {(r["env"], r["method"], r["trial"]) for r in rows} == {
        (e, m, i) for e in ("square_room", "corridor") for m in ("zhang", "agrnav") for i in range(4)}
    # every method meets the same world seeds: seed + trial
    assert all(r["seed"] == 7 + r["trial"] for r in rows)
    assert (out / "config.yaml").is_file() and (out / "results.csv").is_file()
    csv_lines = (out / "results.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 17 and csv_lines[0].startswith("env,method,trial,seed,outcome")
    summary = json.loads((out / "summary.json").read_text())
    assert sum(e["trials"] for e in summary["rows"]) == 16
    assert len(list((out / "traces").glob("*.npz"))) == 4  # trial 0 of each env x method


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path):
    full = read_rows(run_benchmark(_cfg(tmp_path, "full"), trial_fn=FAKE) / "results.jsonl")

    class Stop(Exception):
        pass

    def stop_after_5(done, total, row):
        if done == 5:
            raise Stop

    cfg = _cfg(tmp_path, "part")
    with pytest.raises(Stop):
        run_benchmark(cfg, progress=stop_after_5, trial_fn=FAKE)
    path = tmp_path / "part" / "results.jsonl"
    assert len(read_rows(path)) == 5
    # the derived CSV is written once, also when the run is interrupted: the rows that finished
    assert len((tmp_path / "part" / "results.csv").read_text().strip().splitlines()) == 1 + 5
    # a run killed in the middle of writing a row leaves a torn line: it must be redone, not kept
    with open(path, "a") as f:
        f.write('{"env": "corridor", "method": "zhang", "tri')
    seen = []
    out = run_benchmark(_cfg(tmp_path, "part", resume=True), progress=lambda d, t, r: seen.append(r),
                        trial_fn=FAKE)
    resumed = read_rows(out / "results.jsonl")
    assert out == tmp_path / "part" and len(seen) == 11
    assert len(resumed) == 16 and _stable(resumed) == _stable(full)
    # resuming a finished run runs nothing and duplicates nothing
    run_benchmark(_cfg(tmp_path, "part", resume=True), trial_fn=FAKE)
    assert _stable(read_rows(out / "results.jsonl")) == _stable(full)


def test_resume_can_extend_trials_but_not_change_the_seed(tmp_path):
    run_benchmark(_cfg(tmp_path, trials=2), trial_fn=FAKE)
    out = run_benchmark(_cfg(tmp_path, trials=3, resume=True), trial_fn=FAKE)
    assert len(read_rows(out / "results.jsonl")) == 12
    with pytest.raises(BadConfigError, match="seed"):
        run_benchmark(_cfg(tmp_path, trials=3, resume=True, seed=8), trial_fn=FAKE)


def test_one_and_two_workers_give_identical_rows(tmp_path):
    a = read_rows(run_benchmark(_cfg(tmp_path, "w1", workers=1), trial_fn=FAKE) / "results.jsonl")
    b = read_rows(run_benchmark(_cfg(tmp_path, "w2", workers=2), trial_fn=FAKE) / "results.jsonl")
    assert _stable(a) == _stable(b) and len(a) == 16


def test_a_raising_trial_is_recorded_and_the_run_goes_on(tmp_path):
    out = run_benchmark(_cfg(tmp_path, trials=3), trial_fn=functools.partial(run_trial, execute=raising_execute))
    rows = read_rows(out / "results.jsonl")
    errs = [r for r in rows if r["outcome"] == "error"]
    assert len(rows) == 12 and len(errs) == 4 and all(r["trial"] == 1 for r in errs)
    assert "planner exploded" in errs[0]["error"]
    summary = json.loads((out / "summary.json").read_text())
    assert all(e["outcomes"]["error"] == 1 for e in summary["rows"])


def test_a_trial_past_its_time_limit_is_stopped_and_recorded(tmp_path, monkeypatch):
    done = tmp_path / "slept"
    monkeypatch.setenv("AGRNAV_TEST_SLEEP_DONE", str(done))
    cfg = _cfg(tmp_path, envs=("square_room",), methods=("zhang",), trials=2, trial_time_limit_s=0.3)
    out = run_benchmark(cfg, trial_fn=functools.partial(run_trial, execute=slow_execute))
    rows = {r["trial"]: r for r in read_rows(out / "results.jsonl")}
    assert rows[0]["outcome"] == "trial_timeout" and rows[1]["outcome"] in ("success", "collision")
    assert not done.exists()  # the 10 s sleep was cut short (this process, so nothing runs on behind the run)


def test_existing_output_is_never_overwritten(tmp_path):
    first = run_benchmark(_cfg(tmp_path, trials=1), trial_fn=FAKE)
    before = (first / "results.jsonl").read_text()
    second = run_benchmark(_cfg(tmp_path, trials=1), trial_fn=FAKE)
    assert second == tmp_path / "run-2" and (first / "results.jsonl").read_text() == before


@pytest.mark.parametrize("kw, match", [
    ({"trials": 0}, "trials"), ({"trials": -3}, "trials"), ({"methods": ("zhang", "nope")}, "methods"),
    ({"envs": ("mars",)}, "envs"), ({"methods": ("zhang", "zhang")}, "duplicates"), ({"workers": 0}, "workers"),
    ({"seed": 999_999, "trials": 5}, "seed"), ({"address": "x:1"}, "address"),
    ({"perception_dtype": "int8"}, "perception_dtype")])
def test_bad_arguments_are_named(tmp_path, kw, match):
    with pytest.raises(BadArgumentError, match=match):
        run_benchmark(_cfg(tmp_path, **kw), trial_fn=FAKE)


def test_unwritable_out_dir_is_a_clear_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(BadArgumentError, match="out_dir"):
        run_benchmark(_cfg(tmp_path, out_dir=str(blocker / "sub")), trial_fn=FAKE)


def test_config_from_args_and_yaml(tmp_path):
    y = tmp_path / "b.yaml"
    y.write_text("trials: 9\nseed: 3\nepisode:\n  timeout_s: 20.0\n")
    cfg = bench_config_from_args(methods=["agrnav"], trials=2, config_file=str(y))
    assert cfg.trials == 2 and cfg.seed == 3 and cfg.methods == ("agrnav",) and cfg.episode.timeout_s == 20.0
    y.write_text("trails: 9\n")
    with pytest.raises(BadConfigError, match="trails"):
        bench_config_from_args(config_file=str(y))


def test_trial_specs_are_trial_major_and_share_worlds():
    specs = trial_specs(BenchConfig(trials=2, seed=5))
    assert [s.trial for s in specs[:8]] == [0] * 8
    assert {s.world_seed for s in specs if s.trial == 1} == {6}


def test_planner_settings_from_the_yaml_reach_every_trial_and_the_planner(tmp_path):
    from agrnav.sim.methods import make_method

    y = tmp_path / "bench.yaml"
    y.write_text("trials: 1\nplanner:\n  search:\n    air_heuristic: crossing\n    max_nodes: 1234\n")
    cfg = bench_config_from_args(config_file=str(y))
    specs = trial_specs(cfg)
    assert {s.planner.search.air_heuristic for s in specs} == {"crossing"}
    planner = make_method("zhang", planner_config=specs[0].planner).planner
    assert planner.cfg.search.air_heuristic == "crossing" and planner.cfg.search.max_nodes == 1234
    # without a planner section the simulator's default heuristic is used
    assert make_method("zhang").planner.cfg.search.air_heuristic == "none"
    # fan keeps its own planner: a trial of it runs with the kinodynamic settings present
    from agrnav.bench.navigation import TrialSpec, execute_episode
    from agrnav.sim.episode import EpisodeConfig

    metrics, _ = execute_episode(TrialSpec("square_room", "fan", 0, 0, EpisodeConfig(timeout_s=1.0),
                                           planner=specs[0].planner))
    assert metrics["time_s"] <= 1.0 + 1e-9
    y.write_text("planner:\n  search:\n    max_nodez: 3\n")
    with pytest.raises(BadConfigError, match="max_nodez"):
        bench_config_from_args(config_file=str(y))


def test_perception_dtype_reaches_the_network_and_the_row():
    from agrnav.bench.navigation import TrialSpec, execute_episode
    from agrnav.perception.predictor import resolve_dtype
    from agrnav.sim.episode import EpisodeConfig

    cfg = bench_config_from_args(methods=["agrnav", "zhang"], trials=1, perception_dtype="fp32")
    assert {s.perception_dtype for s in trial_specs(cfg)} == {"fp32"}
    assert BenchConfig().perception_dtype == "auto"
    for dtype in ("fp32", "auto"):
        metrics, _ = execute_episode(TrialSpec("square_room", "agrnav", 0, 0, EpisodeConfig(timeout_s=0.5),
                                               perception_dtype=dtype))
        assert metrics["perception_dtype"] == resolve_dtype(dtype)
    metrics, _ = execute_episode(TrialSpec("square_room", "zhang", 0, 0, EpisodeConfig(timeout_s=0.5)))
    assert metrics["perception_dtype"] is None  # no network


def test_demo_writes_a_figure_and_a_summary(tmp_path):
    from agrnav.bench.figures import demo
    from agrnav.sim.episode import EpisodeConfig

    s = demo(tmp_path / "demo", seed=0, method="zhang", episode=EpisodeConfig(timeout_s=3.0))
    assert s["outcome"] in ("success", "collision", "planner_failure", "timeout", "crash")
    assert s["time_s"] <= 3.0 + 1e-9 and s["method"] == "zhang"
    assert (tmp_path / "demo" / "demo.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "demo" / "demo.json").read_text())["seed"] == 0


@pytest.mark.slow  # real episodes in spawned workers (numba caches load per process)
def test_real_episodes_identical_with_one_and_two_workers(tmp_path):
    from agrnav.sim.episode import EpisodeConfig

    # agrnav: the network (bf16 where the CPU has it, one thread per worker) must not break determinism
    base = dict(envs=("square_room", "corridor"), methods=("zhang", "agrnav"), trials=2, seed=3, plots=False,
                episode=EpisodeConfig(timeout_s=4.0))
    a = read_rows(run_benchmark(BenchConfig(out_dir=str(tmp_path / "a"), workers=1, **base)) / "results.jsonl")
    b = read_rows(run_benchmark(BenchConfig(out_dir=str(tmp_path / "b"), workers=2, **base)) / "results.jsonl")
    assert len(a) == 8 and all(r["outcome"] != "error" for r in a), [r.get("error") for r in a]
    assert _stable(a) == _stable(b)


def test_perception_dtype_choices_are_the_predictors(tmp_path, capsys):
    from agrnav.bench.navigation import PERCEPTION_DTYPES
    from agrnav.cli import main
    from agrnav.perception.predictor import DTYPE_CHOICES

    assert PERCEPTION_DTYPES == DTYPE_CHOICES
    assert main(["bench", "--perception-dtype", "int8", "--out", str(tmp_path / "b")]) == 2
    assert "perception_dtype" in capsys.readouterr().err


def test_a_planner_config_that_cannot_plan_is_refused_before_the_first_trial(tmp_path):
    cfg_file = tmp_path / "bad.yaml"
    cfg_file.write_text("planner:\n  search:\n    max_vel_mps: -1\n")
    with pytest.raises(BadArgumentError, match=r"planner\.SearchConfig\.max_vel_mps.*found -1"):
        bench_config_from_args(config_file=str(cfg_file), out_dir=str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("line", ['[1, 2]', '{"note": "hand-written"}', '"text"'])
def test_a_json_line_that_is_not_a_row_is_a_clear_error_naming_the_line(tmp_path, line):
    out = run_benchmark(_cfg(tmp_path, "r", trials=1), trial_fn=FAKE)
    with open(out / "results.jsonl", "a") as f:
        f.write(line + "\n")
    with pytest.raises(BadConfigError, match=r"results.jsonl: line 5: expected a trial row"):
        run_benchmark(_cfg(tmp_path, "r", trials=1, resume=True), trial_fn=FAKE)


def test_a_second_run_on_a_folder_being_written_is_refused_and_a_dead_ones_lock_is_taken(tmp_path):
    import subprocess
    import sys

    out = run_benchmark(_cfg(tmp_path, trials=1), trial_fn=FAKE)
    assert not (out / ".lock").exists()
    writer = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(writer.pid))
        with pytest.raises(BadArgumentError, match="no other run writing"):
            run_benchmark(_cfg(tmp_path, trials=2, resume=True), trial_fn=FAKE)
        assert len(read_rows(out / "results.jsonl")) == 4  # nothing lost, nothing added
    finally:
        writer.kill()
        writer.wait()
    # the writer is gone now: its lock is stale and the resumed run completes
    run_benchmark(_cfg(tmp_path, trials=2, resume=True), trial_fn=FAKE)
    assert len(read_rows(out / "results.jsonl")) == 8 and not (out / ".lock").exists()


# ----- faults injected into worker processes (agrnav.bench.pool) -----------------------------------
def _pool_rows(tmp_path, execute, trials=4, **kw):
    from fakes import fake_execute as _  # noqa: F401 - the workers import the stand-ins by name

    cfg = _cfg(tmp_path, envs=("square_room",), methods=("zhang", "agrnav"), trials=trials, workers=2, **kw)
    out = run_benchmark(cfg, trial_fn=functools.partial(run_trial, execute=execute))
    rows = read_rows(out / "results.jsonl")
    assert len(rows) == 2 * trials and len({(r["method"], r["trial"]) for r in rows}) == 2 * trials
    return rows


def test_a_worker_that_exits_loses_only_its_own_trial(tmp_path):
    from fakes import exiting_execute

    rows = _pool_rows(tmp_path, exiting_execute)
    lost = sorted((r["method"], r["trial"]) for r in rows if r["outcome"] == "error")
    assert lost == [("agrnav", 1), ("zhang", 1)]
    assert all("exit code 3" in r["error"] for r in rows if r["outcome"] == "error")


def test_sigkilled_workers_lose_exactly_the_killed_trials(tmp_path):
    from fakes import sigkilled_execute

    rows = _pool_rows(tmp_path, sigkilled_execute, trials=5)
    lost = sorted((r["method"], r["trial"]) for r in rows if r["outcome"] == "error")
    assert lost == [("agrnav", 0), ("agrnav", 2), ("zhang", 0), ("zhang", 2)]
    assert all("exit code -9" in r["error"] for r in rows if r["outcome"] == "error")


def _process_running(pid: int) -> bool:
    """True while `pid` is a live process (a zombie, killed but not reaped, counts as gone); Linux /proc."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def test_a_hang_inside_native_code_is_killed_past_the_limit(tmp_path, monkeypatch):
    from fakes import native_hang_execute

    pids = tmp_path / "pids"
    pids.mkdir()
    monkeypatch.setenv("AGRNAV_TEST_HANG_DIR", str(pids))
    rows = _pool_rows(tmp_path, native_hang_execute, trials=2, trial_time_limit_s=3.0)
    by = {(r["method"], r["trial"]): r for r in rows}
    assert by[("zhang", 0)]["outcome"] == by[("agrnav", 0)]["outcome"] == "trial_timeout"
    assert "killed" in by[("zhang", 0)]["error"]
    assert by[("zhang", 1)]["outcome"] != "trial_timeout"
    # The hung workers are gone when the run returns (their spin alone lasts a minute): killed, not left behind.
    hung = sorted(pids.glob("*.pid"))
    assert [p.stem for p in hung] == ["agrnav", "zhang"]
    assert not any(_process_running(int(p.read_text())) for p in hung)


def test_the_time_limit_is_not_swallowed_as_a_planner_crash():
    from agrnav.bench.navigation import TrialTimeLimit
    from agrnav.sim.episode import plan_once

    class Hanging:
        def plan(self, *a):
            raise TrialTimeLimit("limit")

    with pytest.raises(TrialTimeLimit):
        plan_once(Hanging(), None, None, None)


def test_resume_runs_error_rows_again_unless_kept(tmp_path):
    from fakes import raising_execute

    cfg = _cfg(tmp_path, envs=("square_room",), methods=("zhang",), trials=3)
    out = run_benchmark(cfg, trial_fn=functools.partial(run_trial, execute=raising_execute))
    assert [r["outcome"] for r in read_rows(out / "results.jsonl")].count("error") == 1
    kept = run_benchmark(_cfg(tmp_path, envs=("square_room",), methods=("zhang",), trials=3, resume=True,
                              keep_errors=True), trial_fn=FAKE)
    assert [r["outcome"] for r in read_rows(kept / "results.jsonl")].count("error") == 1
    # the fault is repaired: a plain resume runs that trial again and replaces its row
    run_benchmark(_cfg(tmp_path, envs=("square_room",), methods=("zhang",), trials=3, resume=True), trial_fn=FAKE)
    rows = read_rows(out / "results.jsonl")
    assert len(rows) == 3 and sorted(r["trial"] for r in rows) == [0, 1, 2]
    assert all(r["outcome"] != "error" for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rows"][0]["trials"] == 3


def test_a_summary_counts_each_trial_once_whatever_the_file_holds(tmp_path):
    out = run_benchmark(_cfg(tmp_path, envs=("square_room",), methods=("zhang",), trials=2), trial_fn=FAKE)
    lines = (out / "results.jsonl").read_text().splitlines()
    (out / "results.jsonl").write_text("\n".join(lines + lines) + "\n")  # every row twice
    run_benchmark(_cfg(tmp_path, envs=("square_room",), methods=("zhang",), trials=2, resume=True), trial_fn=FAKE)
    assert json.loads((out / "summary.json").read_text())["rows"][0]["trials"] == 2


def test_a_method_that_cannot_load_its_checkpoint_fails_the_run_before_any_trial(tmp_path):
    from agrnav.errors import BadInputFileError

    empty = tmp_path / "no_checkpoints"
    empty.mkdir()
    cfg = _cfg(tmp_path, envs=("square_room",), methods=("zhang", "agrnav"), trials=1, checkpoints_dir=str(empty))
    with pytest.raises(BadInputFileError, match="method 'agrnav' cannot be built"):
        run_benchmark(cfg)
    assert not (tmp_path / "run").exists()


PLUGIN = """
from agrnav.world.generators import perimeter, register_world
from agrnav.world.primitives import CLS_ROAD, GroundPatch


@register_world("bench_plugin_room")
def room(rng):
    y = float(rng.uniform(-1.0, 1.0))
    return {"bounds_min_m": (-5, -5, 0), "bounds_max_m": (5, 5, 3), "start_m": (-3.0, y, 0.0), "goal_m": (3.0, y, 0.0),
            "primitives": (GroundPatch((-5, -5), (5, 5), CLS_ROAD), *perimeter((-5, -5), (5, 5), 0.2, 3.0))}
"""


def test_plugins_reach_every_worker_are_saved_resolved_and_must_match_on_resume(tmp_path, monkeypatch):
    import os
    import sys

    from agrnav.plugins import plugin_module_name
    from agrnav.world import layout

    (tmp_path / "plug").mkdir()
    plugin = tmp_path / "plug" / "room.py"
    plugin.write_text(PLUGIN)
    other = tmp_path / "plug" / "nothing.py"
    other.write_text("")
    monkeypatch.chdir(tmp_path)
    try:
        cfg = _cfg(tmp_path, envs=("bench_plugin_room",), trials=3, workers=2, plugins=("plug/room.py",))
        out = run_benchmark(cfg, trial_fn=WORLD)
        rows = read_rows(out / "results.jsonl")
        assert len(rows) == 6 and {r["outcome"] for r in rows} <= {"success", "collision"}
        assert all(r["primitives"] == 5 and r["pid"] != os.getpid() for r in rows)  # built in the workers
        assert f"plugins:\n- {plugin.resolve()}" in (out / "config.yaml").read_text()
        # the same plug-in named another way (absolute, from elsewhere) resumes; another list does not
        monkeypatch.chdir(tmp_path / "plug")
        out2 = run_benchmark(_cfg(tmp_path, envs=("bench_plugin_room",), trials=4, workers=2, resume=True,
                                  plugins=(str(plugin),)), trial_fn=WORLD)
        assert out2 == out and len(read_rows(out / "results.jsonl")) == 8
        with pytest.raises(BadConfigError, match=r"different \['plugins'\]"):
            run_benchmark(_cfg(tmp_path, envs=("bench_plugin_room",), trials=4, resume=True,
                               plugins=("room.py", "nothing.py")), trial_fn=WORLD)
    finally:
        layout._REGISTRY.pop("bench_plugin_room", None)
        for p in (plugin, other):
            sys.modules.pop(plugin_module_name(p), None)


def test_a_world_registered_in_this_process_only_is_refused_before_the_first_worker_trial(tmp_path):
    from agrnav.world import layout
    from agrnav.world.generators import register_world

    # as a notebook cell or an `if __name__ == "__main__":` block does: spawned workers never run this
    register_world("bench_local_room")(lambda rng: {})
    try:
        cfg = _cfg(tmp_path, envs=("bench_local_room",), trials=2, workers=2)
        with pytest.raises(BadArgumentError, match=r"\['bench_local_room'\] registered in this process only.*--plugin"):
            run_benchmark(cfg, trial_fn=FAKE)
        assert read_rows(tmp_path / "run" / "results.jsonl") == []
        # in this process (workers 1) the same trials run
        out = run_benchmark(_cfg(tmp_path, "one", envs=("bench_local_room",), trials=2, workers=1), trial_fn=FAKE)
        assert len(read_rows(out / "results.jsonl")) == 4
    finally:
        layout._REGISTRY.pop("bench_local_room", None)


def test_checkpoints_flag_reaches_the_config_and_a_missing_folder_fails_up_front(tmp_path, capsys):
    from agrnav.cli import main

    cfg = bench_config_from_args(checkpoints_dir=str(tmp_path), methods=["zhang"])
    assert cfg.checkpoints_dir == str(tmp_path)
    rc = main(["bench", "--methods", "agrnav", "--trials", "1", "--workers", "1", "--checkpoints", str(tmp_path),
               "--out", str(tmp_path / "run")])
    assert rc == 2 and "method 'agrnav' cannot be built" in capsys.readouterr().err
