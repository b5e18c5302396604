"""`agrnav replay` end to end on recordings the tests write themselves (tests/replay/recorder.py): frames of
the simulator's camera in a crafted world, written as a ROS 1 bag, ROS 2 bags (sqlite3 and mcap storage) and a
plain MCAP file, replayed with the shipped SCONet (`agrnav`) and without a network (docs/CONTRACTS.md, "Replay")."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("mcap")

import recorder as R  # noqa: E402 - after the skips

from agrnav.cli import main  # noqa: E402
from agrnav.datasets.semantic_kitti import read_bin, read_free, read_prediction  # noqa: E402
from agrnav.mapping.occupancy import OccupancyMap  # noqa: E402
from agrnav.provenance import read_provenance  # noqa: E402
from agrnav.replay import ReplaySettings, replay  # noqa: E402
from agrnav.replay.foxglove import CHANNELS, decode_point_cloud  # noqa: E402
from agrnav.sim.depth_fusion import frame_points  # noqa: E402
from agrnav.sim.episode_config import EpisodeConfig, map_grid, occupancy_config  # noqa: E402
from agrnav.sim.robot import RobotConfig  # noqa: E402
from agrnav.world.camera import DepthCamera  # noqa: E402

GOAL = (6.0, 0.0, 0.0)
_TESTS = Path(__file__).resolve().parents[1]
BOUNDS = (-10.0, -10.0, 10.0, 10.0)  # the world's box: the replayed map is then the simulator's grid


def _settings(bag, out, method="agrnav", **kw) -> ReplaySettings:
    return ReplaySettings(str(bag), R.DEPTH_TOPIC, R.ODOM_TOPIC, GOAL, str(out), camera_info_topic=R.INFO_TOPIC,
                          method=method, map_bounds_m=BOUNDS, perception_dtype="fp32", **kw)


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    """The world, its frames, and the recordings of them (one depth frame past the last pose in each)."""
    root = tmp_path_factory.mktemp("recordings")
    world = R.crafted_world()
    frames = R.render(world, 10)
    bags = {
        "ros1": R.write_recording(root / "run.bag", 1, R.recording_messages(frames, 1, extra_frames=1)),
        "ros2_sqlite3": R.write_recording(root / "run_sqlite", 2, R.recording_messages(frames, 2, extra_frames=1)),
        "ros2_mcap": R.write_recording(root / "run_mcap", 2, R.recording_messages(frames, 2, extra_frames=1),
                                       storage="mcap"),
    }
    bags["mcap_file"] = shutil.copy(root / "run_mcap" / "run_mcap.mcap", root / "plain.mcap")
    return {"root": root, "world": world, "frames": frames, "bags": bags}


@pytest.fixture(scope="module")
def replays(rec):
    """Each recording replayed with `agrnav` (the shipped SCONet and the query update): out folder, summary."""
    out = {}
    for name, bag in rec["bags"].items():
        d = rec["root"] / f"out_{name}"
        out[name] = (d, replay(_settings(bag, d)))
    return out


def _reference_map(world, frames) -> OccupancyMap:
    """The simulator's own fusion of the same frames from the same poses (agrnav.sim.episode, step 1)."""
    cfg = EpisodeConfig()  # camera period 0.2 s = the recording's
    omap = OccupancyMap(map_grid(world, cfg), occupancy_config(cfg))
    cam = DepthCamera(R.CAMERA)
    for f in frames:
        rays = cam.cast(world, f.camera_pose)
        pts, cls, _ = frame_points(rays)
        omap.integrate(pts, rays.origin_m, cls)
    return omap


def _stable(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("wall")}


def test_replayed_map_equals_the_simulators_fusion_of_the_same_frames(rec, tmp_path):
    ref = _reference_map(rec["world"], rec["frames"])
    bag = R.write_recording(tmp_path / "f64.bag", 1, R.recording_messages(rec["frames"], 1, "64FC1"))
    summary = replay(_settings(bag, tmp_path / "out64", method="agrnav_nopred"))
    m = np.load(tmp_path / "out64" / "map.npz")
    assert tuple(m["shape"]) == ref.grid.shape and np.allclose(m["origin_m"], ref.grid.origin)
    # 64FC1 holds the simulator's depths exactly: the same log-odds in every voxel
    assert np.array_equal(m["log_odds"], ref.log_odds)
    assert np.array_equal(m["known"], ref.known()) and np.array_equal(m["occupied"], ref.occupied())
    assert ref.occupied().sum() > 100 and summary["map"]["occupied_voxels"] == int(ref.occupied().sum())
    # the floor seen (a depth image has no classes, so the class is 0 where the simulator's is road)
    assert np.array_equal(m["ground_class"] != 255, ref.ground_class != 255)
    assert set(np.unique(m["ground_class"])) <= {0, 255}


def test_32fc1_recording_reproduces_the_simulators_map(rec, replays):
    # float32 depths move a point by < 1 um: a voxel changes only where a point or a ray passes that close to a
    # voxel boundary, so at most a few in a thousand may differ (none did when this was written)
    ref = _reference_map(rec["world"], rec["frames"])
    m = np.load(replays["ros1"][0] / "map.npz")
    differ = (m["known"] != ref.known()) | (m["occupied"] != ref.occupied())
    assert differ.sum() <= 1e-3 * ref.known().sum(), int(differ.sum())
    assert ref.occupied().sum() > 100


def test_millimetre_depth_moves_surfaces_by_at_most_one_voxel_and_carves_nothing_past_the_hits(rec, tmp_path):
    from scipy.ndimage import binary_dilation

    ref = _reference_map(rec["world"], rec["frames"])
    bag = R.write_recording(tmp_path / "mm.bag", 1, R.recording_messages(rec["frames"], 1, "16UC1"))
    with pytest.warns(RuntimeWarning, match="dropped .* pixels with NaN, zero or negative depth"):
        summary = replay(_settings(bag, tmp_path / "out", method="agrnav_nopred"))
    m = np.load(tmp_path / "out" / "map.npz")
    near = np.ones((3, 3, 3), dtype=bool)
    occ, occ_ref = m["occupied"], ref.occupied()
    assert occ.sum() > 100
    assert not (occ & ~binary_dilation(occ_ref, near)).any()      # 1 mm steps: within one 0.1 m voxel
    assert not (occ_ref & ~binary_dilation(occ, near)).any()
    # 16UC1 cannot say "no return" (0 = no measurement): those pixels are dropped, so far less space is known
    no_return = summary["pixels"]["invalid_dropped"]
    assert no_return > 0 and summary["pixels"]["no_return"] == 0
    assert m["known"].sum() < 0.5 * ref.known().sum()


def test_the_same_recording_in_every_format_gives_identical_outputs(replays):
    first_dir, first = replays["ros1"]
    assert first["perception_calls"] == 2 and first["plans"]["total"] == 2  # frames over 1.8 s, periods 1 s
    base_map = np.load(first_dir / "map.npz")
    base_plans = [_stable(json.loads(line)) for line in (first_dir / "plans.jsonl").read_text().splitlines()]
    base_preds = sorted(p.relative_to(first_dir) for p in (first_dir / "predictions").rglob("*") if p.is_file())
    assert base_map["predicted"].sum() > 0 and len(base_preds) == 2 * 3 + 1  # .label, .bin, .free per call; index
    for name, (d, summary) in replays.items():
        m = np.load(d / "map.npz")
        for key in base_map.files:
            assert np.array_equal(m[key], base_map[key]), (name, key)
        plans = [_stable(json.loads(line)) for line in (d / "plans.jsonl").read_text().splitlines()]
        assert plans == base_plans, name
        preds = sorted(p.relative_to(d) for p in (d / "predictions").rglob("*") if p.is_file())
        assert preds == base_preds, name
        for p in preds:
            a, b = (first_dir / p).read_bytes(), (d / p).read_bytes()
            if p.suffix == ".json":
                a = [_stable(c) for c in json.loads(a)["calls"]]
                b = [_stable(c) for c in json.loads(b)["calls"]]
            assert a == b, (name, p)
        for key in ("frames", "pixels", "plans", "map", "perception_calls", "mcap_messages", "intrinsics"):
            assert summary[key] == first[key], (name, key)
    assert {s["recording"]["kind"] for _, s in replays.values()} == {"ros1", "ros2", "mcap"}
    assert {s["recording"]["storage"] for _, s in replays.values()} == {"bag", "sqlite3", "mcap"}


def test_a_frame_without_a_pose_within_the_tolerance_is_skipped_and_counted(replays):
    _, summary = replays["ros2_sqlite3"]
    f = summary["frames"]
    assert f["depth_messages"] == 11 and f["used"] == 11 and f["without_pose"] == 1 and f["fused"] == 10
    assert summary["frame_poses"] == {"exact": 10, "interpolated": 0, "nearest": 0}


def test_plans_are_collision_free_against_the_world_and_start_at_the_robot(rec, replays):
    world, frames = rec["world"], rec["frames"]
    r = RobotConfig().radius_m
    # the box is in the way: the straight line from the start to the goal collides
    line = np.linspace(world.start_m, GOAL, 200)
    assert world.collides_sphere(line + [0, 0, r], r).any()
    rows = [json.loads(line) for line in (replays["ros1"][0] / "plans.jsonl").read_text().splitlines()]
    ok = [row for row in rows if row["status"] == "OK"]
    assert len(ok) >= 1
    box = world.primitives[1]
    passing = 0
    for row in ok:
        traj = np.array([s[1:4] for s in row["trajectory"]])
        assert len(traj) >= 10 and row["duration_s"] > 0
        frame = frames[row["frame"]]
        assert np.allclose(traj[0], frame.position_m, atol=1e-3)  # the B-spline starts at the robot
        assert not world.collides_sphere(traj + [0, 0, r], r).any()
        passing += bool(((traj[:, 0] > box.min_m[0]) & (traj[:, 0] < box.max_m[0])).any())
        # towards the goal: it ends nearer to the goal than it starts
        assert np.linalg.norm(traj[-1] - GOAL) < np.linalg.norm(traj[0] - GOAL) - 1.0
    assert passing >= 1  # a plan that gets past the box (around it or over it) without touching it


def test_predictions_are_semantickitti_files_of_each_perception_call(replays):
    d, summary = replays["ros1"]
    index = json.loads((d / "predictions" / "index.json").read_text())
    assert [c["call"] for c in index["calls"]] == list(range(summary["perception_calls"]))
    for c in index["calls"]:
        shape = tuple(c["window"]["shape"])
        assert shape == tuple(EpisodeConfig().window_shape)
        raw = read_prediction(d / "predictions", "00", c["call"], shape)
        assert int(np.count_nonzero(raw)) == c["predicted_voxels"] > 0
        x = read_bin(d / "predictions" / "sequences" / "00" / "voxels" / f"{c['call']:06d}.bin", shape)
        free = read_free(d / "predictions" / "sequences" / "00" / "voxels" / f"{c['call']:06d}.free", shape)
        assert int(x.sum()) == c["input_occupied_voxels"] > 0 and not (x & free).any()


def test_replay_mcap_has_the_documented_channels_and_counts(replays):
    from mcap.reader import make_reader

    d, summary = replays["ros2_mcap"]
    rows = [json.loads(line) for line in (d / "plans.jsonl").read_text().splitlines()]
    msgs: dict[str, list] = {t: [] for t in CHANNELS}
    with open(d / "replay.mcap", "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert schema.name == CHANNELS[channel.topic]
            json.loads(schema.data)
            msgs[channel.topic].append((message.log_time, json.loads(message.data)))
    fused, n_plans = summary["frames"]["fused"], len(rows)
    assert {t: len(v) for t, v in msgs.items()} == {
        "/agrnav/pose": fused, "/tf": fused, "/agrnav/map/occupied": n_plans + 1, "/agrnav/map/predicted": n_plans + 1,
        "/agrnav/plan": n_plans, "/agrnav/plan_status": n_plans}
    # the last voxel messages are the final map of map.npz
    m = np.load(d / "map.npz")
    grid_origin, voxel = m["origin_m"], float(m["voxel_m"])
    for topic, key in (("/agrnav/map/occupied", "occupied"), ("/agrnav/map/predicted", "predicted")):
        pts = decode_point_cloud(msgs[topic][-1][1])
        ijk = np.floor((pts - grid_origin) / voxel).astype(int)
        assert len(pts) == int(m[key].sum()) > 0 and m[key][tuple(ijk.T)].all()
    for (t_ns, plan), (_, status), row in zip(msgs["/agrnav/plan"], msgs["/agrnav/plan_status"], rows):
        assert t_ns == row["stamp_ns"] and status["status"] == row["status"]
        got = np.array([[p["position"][k] for k in "xyz"] for p in plan["poses"]])
        assert np.allclose(got, np.array([s[1:4] for s in row["trajectory"]]).reshape(-1, 3))
    poses = np.array([[p["pose"]["position"][k] for k in "xyz"] for _, p in msgs["/agrnav/pose"]])
    assert np.allclose(poses[:, 0], [f.position_m[0] for f in R.render(R.crafted_world(), 10)])


def test_the_folder_gets_provenance_and_an_earlier_replay_is_never_overwritten(rec, tmp_path, capsys):
    bag = rec["bags"]["ros1"]
    argv = ["replay", str(bag), "--depth-topic", R.DEPTH_TOPIC, "--odom-topic", R.ODOM_TOPIC, "--camera-info-topic",
            R.INFO_TOPIC, "--goal", *map(str, GOAL), "--out", str(tmp_path / "o"), "--method", "agrnav_nopred",
            "--max-frames", "4", "--map-bounds", *map(str, BOUNDS)]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["frames"]["used"] == 4 and printed["frames"]["fused"] == 4
    runs = read_provenance(tmp_path / "o")["runs"]
    assert len(runs) == 1 and runs[0]["status"] == "completed" and runs[0]["extra"]["kind"] == "replay"
    assert main(argv) == 2
    assert "expected a new or empty folder, found an earlier replay's" in capsys.readouterr().err
    assert main([*argv, "--overwrite", "--every", "2"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["frames"]["skipped_by_every"] > 0 and summary["frames"]["used"] == 4
    assert summary["frame_period_s"] == pytest.approx(0.4)  # every 2nd frame of 5 Hz
    assert len(read_provenance(tmp_path / "o")["runs"]) == 2


def test_episode_and_planner_flags_reach_the_window_and_the_planner(rec, replays, tmp_path, capsys, monkeypatch):
    import agrnav.sim.methods as methods
    from agrnav.planning.planner import PlannerConfig

    built = []
    real = methods.make_method
    monkeypatch.setattr(methods, "make_method", lambda name, **kw: built.append(kw) or real(name, **kw))
    lead = 2.0
    argv = ["replay", str(rec["bags"]["ros1"]), "--depth-topic", R.DEPTH_TOPIC, "--odom-topic", R.ODOM_TOPIC,
            "--camera-info-topic", R.INFO_TOPIC, "--goal", *map(str, GOAL), "--out", str(tmp_path / "o"),
            "--map-bounds", *map(str, BOUNDS), "--perception-dtype", "fp32", "--episode.window-lead-m", str(lead),
            "--planner.search.horizon-m", "7"]
    assert main(argv) == 0
    capsys.readouterr()
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["episode_config"]["window_lead_m"] == lead
    assert summary["planner_config"]["search"]["horizon_m"] == 7.0
    assert built[-1]["planner_config"].search.horizon_m == 7.0 and isinstance(built[-1]["planner_config"],
                                                                               PlannerConfig)
    from agrnav.sim.methods import SIM_AIR_HEURISTIC  # over the simulator's planner, as in agrnav bench

    assert built[-1]["planner_config"].search.air_heuristic == SIM_AIR_HEURISTIC
    # the same calls as the default replay, each window moved `lead` towards the goal (to the lattice's voxel)
    led = json.loads((tmp_path / "o" / "predictions" / "index.json").read_text())["calls"]
    base = json.loads((replays["ros1"][0] / "predictions" / "index.json").read_text())["calls"]
    assert len(led) == len(base) >= 2
    voxel = EpisodeConfig().window_voxel_m
    for a, b in zip(led, base, strict=True):
        robot = np.array([b["pose"]["x_m"], b["pose"]["y_m"]])
        to_goal = (np.array(GOAL[:2]) - robot) / np.linalg.norm(np.array(GOAL[:2]) - robot)
        shift = np.array(a["window"]["origin_m"][:2]) - np.array(b["window"]["origin_m"][:2])
        assert np.all(np.abs(shift - lead * to_goal) <= voxel + 1e-9), (shift, lead * to_goal)


def test_pose_stamped_poses_and_flag_intrinsics_give_the_same_map(rec, tmp_path):
    bag = R.write_recording(tmp_path / "ps.bag", 1, R.recording_messages(rec["frames"], 1, pose_type="pose"))
    fx, fy, cx, cy, _, _ = R.ros_intrinsics()
    s = ReplaySettings(str(bag), R.DEPTH_TOPIC, R.ODOM_TOPIC, GOAL, str(tmp_path / "o"), intrinsics=(fx, fy, cx, cy),
                       method="agrnav_nopred", map_bounds_m=BOUNDS, clock="log")
    replay(s)
    ref = _reference_map(rec["world"], rec["frames"])
    m = np.load(tmp_path / "o" / "map.npz")
    differ = (m["known"] != ref.known()) | (m["occupied"] != ref.occupied())
    assert differ.sum() <= 1e-3 * ref.known().sum() and m["occupied"].sum() > 100


def test_the_default_map_covers_the_poses_and_the_sensor_range(rec, tmp_path):
    s = ReplaySettings(str(rec["bags"]["ros1"]), R.DEPTH_TOPIC, R.ODOM_TOPIC, (-1.0, 0.0, 0.0), str(tmp_path / "o"),
                       camera_info_topic=R.INFO_TOPIC, method="agrnav_nopred", max_frames=3)
    summary = replay(s)
    g = summary["map"]["grid"]
    xs = [f.position_m[0] for f in rec["frames"]]
    lo, hi = np.asarray(g["origin_m"]), np.asarray(g["origin_m"]) + np.asarray(g["shape"]) * g["voxel_m"]
    assert lo[0] <= min(xs) - 5.0 and hi[0] >= max(xs) + 5.0 and lo[2] == 0.0
    assert hi[2] == pytest.approx(EpisodeConfig().map_height_m)


def test_a_ros2_bag_without_message_definitions_is_read_with_the_standard_ones(rec, replays, tmp_path):
    import sqlite3

    bag = shutil.copytree(rec["bags"]["ros2_sqlite3"], tmp_path / "nodefs")
    (db_file,) = bag.glob("*.db3")
    with sqlite3.connect(db_file) as db:  # as rosbag2 of ROS 2 Humble records: no definitions
        db.execute("DELETE FROM message_definitions")
    db.close()
    summary = replay(_settings(bag, tmp_path / "o", method="agrnav_nopred"))
    m, base = np.load(tmp_path / "o" / "map.npz"), np.load(replays["ros1"][0] / "map.npz")
    assert summary["frames"]["fused"] == 10
    assert np.array_equal(m["log_odds"], base["log_odds"])  # the observed map does not depend on the network


def test_rerun_recording_of_a_replay_holds_the_robot_maps_and_plans(rec, tmp_path):
    """`--rerun FILE.rrd`: one robot position per fused frame, the maps and an event at every plan call, a
    trajectory per plan that has one; the last observed voxels are the final map's (read back from the file)."""
    pytest.importorskip("rerun")
    import importlib.util

    spec = importlib.util.spec_from_file_location("rerun_reader", str(_TESTS / "viz" / "test_rerun_log.py"))
    reader = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(reader)

    d = tmp_path / "out"
    summary = replay(_settings(rec["bags"]["ros1"], d, rerun=str(tmp_path / "replay.rrd")))
    got = reader._read(tmp_path / "replay.rrd")
    rows = [json.loads(line) for line in (d / "plans.jsonl").read_text().splitlines()]
    fused = summary["frames"]["fused"]
    assert len(got["robot/position"]) == fused == 10
    assert len(got["map/observed"]) == len(got["map/predicted"]) == len(got["events"]) == len(rows) >= 1
    assert len(got["plan/trajectory"]) == sum(r["trajectory"] != [] for r in rows) >= 1
    np.testing.assert_allclose([t for t, _ in got["map/observed"]], [r["t_s"] for r in rows], atol=1e-6)
    final = np.load(d / "map.npz")
    # the maps are logged at the plan calls, the last of which comes before the last frames: no more voxels than
    # the final map holds
    assert 0 < got["map/observed"][-1][1]["Boxes3D:centers"] <= int(final["occupied"].sum())
    assert got["world/goal"][0][0] is None  # static


def test_rerun_target_is_checked_before_the_recording_is_read(rec, tmp_path):
    from agrnav.errors import BadArgumentError

    with pytest.raises(BadArgumentError):
        replay(_settings(rec["bags"]["ros1"], tmp_path / "out", rerun=str(tmp_path / "replay.txt")))
    assert not (tmp_path / "out").exists()
