"""Every subcommand of the one `agrnav` command, run through `main()` on small inputs: exit code 0
and the files it promises."""

import json
import sys

import pytest

from agrnav.cli import main


def test_list_names_the_worlds_methods_and_models(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("square_room_wall", "corridor", "agrnav_nopred", "oracle_world", "sconet"):
        assert name in out


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    assert main(["data", "synth", "--out", str(root), "--frames", "8", "--grid", "16", "16", "8", "--seed", "0"]) == 0
    return root


def test_data_synth_writes_semantickitti_frames_and_an_index(tiny_data):
    assert (tiny_data / "index.json").is_file()
    assert len(list((tiny_data / "sequences").glob("*/voxels/*.bin"))) == 8


def test_data_loop_records_episodes_and_resumes(tmp_path, capsys):
    import json

    args = ["data", "loop", "--out", str(tmp_path), "--worlds", "corridor", "--methods", "zhang",
            "--train-episodes", "1", "--valid-episodes", "0", "--every", "3", "--episode.timeout-s", "6",
            "--planner.search.horizon-m", "7"]
    assert main(args) == 0
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["episode_config"]["timeout_s"] == 6.0 and index["planner_config"]["search"]["horizon_m"] == 7.0
    from agrnav.sim.methods import SIM_AIR_HEURISTIC  # the flag lands on the simulator's planner, as in agrnav bench

    assert index["planner_config"]["search"]["air_heuristic"] == SIM_AIR_HEURISTIC
    assert [e["key"] for e in index["episodes"]] == ["train/corridor/zhang/10000000"]
    n = len(index["frames"])
    assert n >= 2 and len(list((tmp_path / "sequences" / "00" / "voxels").glob("*.free"))) == n
    assert main(args) == 2 and "resume" in capsys.readouterr().err  # an existing dataset is not overwritten
    assert main([*args, "--resume"]) == 0 and len(json.loads((tmp_path / "index.json").read_text())["frames"]) == n


def test_ssc_train_then_evaluate_then_export_a_checkpoint(tiny_data, tmp_path):
    run = tmp_path / "run"
    assert main(["ssc", "train", "--config", "tiny", "--override", f"data_root={tiny_data}", f"out_dir={run}"]) == 0
    assert (run / "best" / "model.safetensors").is_file() and (run / "last" / "model.safetensors").is_file()
    js = tmp_path / "m.json"
    assert main(["ssc", "evaluate", "--checkpoint", str(run / "best"), "--data", str(tiny_data), "--split", "valid",
                 "--grid", "16", "16", "8", "--floor-layers", "1", "--json", str(js)]) == 0
    metrics = json.loads(js.read_text())["metrics"]
    assert 0.0 <= metrics["iou"] <= 1.0 and metrics["frames"] >= 1
    assert metrics["floor_layers"] == 1 and 0.0 <= metrics["iou_above_floor"] <= 1.0
    pytest.importorskip("onnx")
    onnx_path = tmp_path / "m.onnx"
    assert main(["ssc", "export", "--checkpoint", str(run / "best"), "--out", str(onnx_path),
                 "--grid", "16", "16", "8"]) == 0
    assert onnx_path.stat().st_size > 10_000


def test_ssc_speed_times_a_model(tmp_path, capsys, monkeypatch):
    js = tmp_path / "speed.json"
    assert main(["ssc", "speed", "--model", "sconet", "--grid", "16", "16", "8", "--warmup", "1", "--iters", "2",
                 "--json", str(js)]) == 0
    assert js.is_file() and js.read_text().strip()
    # `--json -` is standard output (the JSON alone), never a file named "-"
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["ssc", "speed", "--model", "sconet", "--grid", "16", "16", "8", "--warmup", "1", "--iters", "2",
                 "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out) and not (tmp_path / "-").exists()
    # the 2-channel form: the first conv reads twice the height channels, so more parameters and MACs
    capsys.readouterr()
    assert main(["ssc", "speed", "--model", "sconet", "--grid", "16", "16", "8", "--warmup", "1", "--iters", "2",
                 "--in-channels", "2", "--json", "-"]) == 0
    two = json.loads(capsys.readouterr().out)["sconet"]
    one = json.loads(js.read_text())["sconet"]
    assert two["params"] > one["params"] and two["macs"] > one["macs"]


def test_plan_writes_a_figure_and_json(tmp_path):
    assert main(["plan", "--world", "corridor", "--seed", "0", "--method", "zhang", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "plan.png").is_file() and (tmp_path / "plan.json").is_file()


def test_bench_writes_rows_and_a_summary(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["bench", "--envs", "corridor", "--methods", "agrnav_nopred,oracle_world", "--trials", "1",
                 "--workers", "1", "--out", str(out)]) == 0
    assert len((out / "results.jsonl").read_text().strip().splitlines()) == 2
    assert "oracle_world" in (out / "summary.md").read_text()


def test_demo_writes_a_figure(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--seed", "0"]) == 0
    assert (tmp_path / "demo.png").is_file()


def test_every_episode_and_planner_field_is_a_bench_flag_with_its_help(capsys):
    from agrnav.config import flag_name, leaf_fields
    from agrnav.planning.planner import PlannerConfig
    from agrnav.sim.episode_config import EpisodeConfig

    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    text = capsys.readouterr().out
    leaves = leaf_fields(EpisodeConfig, "episode.") + leaf_fields(PlannerConfig, "planner.")
    assert len(leaves) > 80
    for dotted, _tp, _default, _help in leaves:
        assert flag_name(dotted) in text, dotted
    assert "margin of a predicted (not observed) voxel" in text


def test_field_flags_reach_the_config_typed_and_checked(tmp_path):
    from agrnav.bench.navigation import bench_config_from_args
    from agrnav.errors import BadConfigError

    cfg = bench_config_from_args(out_dir=str(tmp_path), fields={
        "episode.prediction_inflation_m": "null", "episode.window_shape": "[32, 32, 16]",
        "planner.search.max_curvature_1pm": "5", "planner.speed.class_gains": "{9: 1.5}"})
    assert cfg.episode.prediction_inflation_m is None and cfg.episode.window_shape == (32, 32, 16)
    assert cfg.planner.search.max_curvature_1pm == 5.0 and cfg.planner.speed.class_gains == {9: 1.5}
    assert cfg.planner.search.air_heuristic == "none"  # the simulator's base, not the planner's default
    with pytest.raises(BadConfigError, match="--episode.dt-s"):
        bench_config_from_args(out_dir=str(tmp_path), fields={"episode.dt_s": "fast"})
    with pytest.raises(Exception, match="prediction_inflation_m"):
        bench_config_from_args(out_dir=str(tmp_path), fields={"episode.prediction_inflation_m": "0.9"})
    assert main(["bench", "--episode.dt-s", "fast", "--out", str(tmp_path / "x")]) == 2


PLUGIN_ROOM = '''
from agrnav.world.generators import perimeter, register_world
from agrnav.world.primitives import CLS_CAR, CLS_ROAD, Box, GroundPatch


@register_world("cli_plugin_room")
def room(rng):  # a 10 x 10 m room with one box beside the way: an easy drive
    y = float(rng.uniform(-1.0, 1.0))
    prims = [GroundPatch((-5, -5), (5, 5), CLS_ROAD), *perimeter((-5, -5), (5, 5), 0.2, 3.0),
             Box((-0.5, y + 1.5, 0.0), (0.5, y + 2.5, 1.0), CLS_CAR)]
    return {"bounds_min_m": (-5, -5, 0), "bounds_max_m": (5, 5, 3), "primitives": tuple(prims),
            "start_m": (-3.0, y, 0.0), "goal_m": (3.0, y, 0.0)}
'''


def test_bench_runs_a_world_of_a_plugin_file_in_two_worker_processes(tmp_path, capsys):
    from agrnav.plugins import plugin_module_name
    from agrnav.world import layout

    plugin = tmp_path / "my_world.py"
    plugin.write_text(PLUGIN_ROOM)
    out = tmp_path / "b"
    try:
        assert main(["bench", "--plugin", str(plugin), "--envs", "cli_plugin_room", "--methods", "zhang",
                     "--trials", "2", "--workers", "2", "--out", str(out), "--episode.timeout-s", "20"]) == 0
    finally:
        layout._REGISTRY.pop("cli_plugin_room", None)
        sys.modules.pop(plugin_module_name(plugin), None)
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert sorted(r["trial"] for r in rows) == [0, 1]
    assert all(r["outcome"] == "success" for r in rows), [(r["outcome"], r.get("error")) for r in rows]
    assert f"plugins:\n- {plugin.resolve()}" in (out / "config.yaml").read_text()
    # the folder without the plug-in: its world is unknown, and the message says how to bring it in
    capsys.readouterr()
    assert main(["bench", "--envs", "cli_plugin_room", "--methods", "zhang", "--trials", "2", "--workers", "2",
                 "--out", str(out), "--resume"]) == 2
    assert "--plugin" in capsys.readouterr().err


def test_a_broken_plugin_stops_bench_before_any_folder_with_exit_code_2(tmp_path, capsys):
    plugin = tmp_path / "broken_world.py"
    plugin.write_text("from agrnav.world.generators import register_world\n\nraise ValueError('half written')\n")
    out = tmp_path / "b"
    assert main(["bench", "--plugin", str(plugin), "--envs", "corridor", "--trials", "1", "--workers", "2",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "broken_world.py" in err and "ValueError: half written" in err and "broken_world.py:3" in err
    assert not out.exists()
    assert main(["list", "--plugin", "no_such_module_for_test"]) == 2
    assert "no_such_module_for_test" in capsys.readouterr().err


def test_a_reader_that_leaves_early_gets_no_traceback():
    """`agrnav list | head -0`: the pipe closes before agrnav writes; a quiet exit, no BrokenPipeError trace."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)  # the reader is gone before the child starts writing
    proc = subprocess.run([sys.executable, "-m", "agrnav", "list"], stdout=w, stderr=subprocess.PIPE, timeout=120)
    os.close(w)
    assert proc.returncode == 1 and b"Traceback" not in proc.stderr and b"BrokenPipe" not in proc.stderr


def test_train_field_flags_and_overrides_are_one_path(tmp_path, monkeypatch):
    """`--train.FIELD V` flags are generated from TrainConfig and parsed like `--override FIELD=V` (a flag wins)."""
    from agrnav import cli

    got = {}
    monkeypatch.setattr("agrnav.training.train.train", lambda cfg: got.setdefault("cfg", cfg) and tmp_path)
    rc = cli.main(["ssc", "train", "--config", "tiny", "--override", "epochs=3", "valid_sequences=[08]",
                   "--train.epochs", "5", "--train.train-sequences", "00,r2_00", "--train.lr", "1e-4"])
    cfg = got["cfg"]
    assert rc == 0 and cfg.epochs == 5 and cfg.lr == 1e-4
    assert cfg.train_sequences == ("00", "r2_00") and cfg.valid_sequences == ("08",)  # strings stay strings
    assert "--train.max-time-s" in cli.build_parser(config_flags=True)._subparsers._group_actions[0].choices[
        "ssc"]._subparsers._group_actions[0].choices["train"].format_help()
    assert cli.main(["ssc", "train", "--config", "tiny", "--train.epochs", "many"]) == 2
