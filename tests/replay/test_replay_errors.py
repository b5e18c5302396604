"""Bad inputs to `agrnav replay` end with `agrnav: error: ...` (exit 2) naming the file, topic or flag, the
expected and the found value; NaN and zero depth pixels are dropped and counted, not an error
(docs/bad_inputs.md rows 3, 5, 8, 20 and 27; docs/CONTRACTS.md, "Replay")."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("mcap")

import recorder as R  # noqa: E402 - after the skips

from agrnav.cli import main  # noqa: E402

GOAL = ("6", "0", "0")
BOUNDS = ("-10", "-10", "10", "10")


@pytest.fixture(scope="module")
def frames():
    return R.render(R.crafted_world(), 3)


def _argv(bag, out, *extra, info=True, goal=GOAL, depth=R.DEPTH_TOPIC, odom=R.ODOM_TOPIC):
    argv = ["replay", str(bag), "--depth-topic", depth, "--odom-topic", odom, "--goal", *goal, "--out", str(out),
            "--method", "agrnav_nopred", "--map-bounds", *BOUNDS]
    if info:
        argv += ["--camera-info-topic", R.INFO_TOPIC]
    return argv + list(extra)


def _error(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("agrnav: error: ")
    return err


def _bag(tmp_path, frames, rows=None, name="b.bag"):
    return R.write_recording(tmp_path / name, 1, R.recording_messages(frames, 1) if rows is None else rows)


def test_a_missing_recording_is_named(tmp_path, capsys):
    err = _error(_argv(tmp_path / "nope.bag", tmp_path / "o"), capsys)
    assert "nope.bag" in err and "expected a ROS 1 .bag file" in err and "found no such file or folder" in err
    assert not (tmp_path / "o").exists()  # nothing written before the inputs are checked


def test_a_path_of_another_kind_is_named(tmp_path, capsys):
    (tmp_path / "x.txt").write_text("hello")
    err = _error(_argv(tmp_path / "x.txt", tmp_path / "o"), capsys)
    assert "x.txt" in err and "found a file ending in '.txt'" in err
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "a.db3").write_bytes(b"")
    err = _error(_argv(tmp_path / "folder", tmp_path / "o"), capsys)
    assert "found a folder without metadata.yaml" in err and "a.db3" in err


def test_a_corrupt_or_truncated_recording_is_named(tmp_path, frames, capsys):
    (tmp_path / "junk.bag").write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 8)
    err = _error(_argv(tmp_path / "junk.bag", tmp_path / "o"), capsys)
    assert "junk.bag" in err and "expected a readable ros1 recording" in err
    good = _bag(tmp_path, frames).read_bytes()
    (tmp_path / "cut.bag").write_bytes(good[: len(good) // 2])
    err = _error(_argv(tmp_path / "cut.bag", tmp_path / "o"), capsys)
    assert "cut.bag" in err and "expected" in err and "found" in err
    (tmp_path / "junk.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    err = _error(_argv(tmp_path / "junk.mcap", tmp_path / "o"), capsys)
    assert "junk.mcap" in err and "expected a readable mcap recording" in err


def test_a_topic_not_in_the_recording_lists_the_topics_it_has(tmp_path, frames, capsys):
    bag = _bag(tmp_path, frames)
    err = _error(_argv(bag, tmp_path / "o", depth="/camera/depth"), capsys)
    assert "--depth-topic /camera/depth: expected a topic of" in err
    assert f"{R.DEPTH_TOPIC} (sensor_msgs/msg/Image, 3 messages)" in err and f"{R.ODOM_TOPIC} (nav_msgs" in err
    err = _error(_argv(bag, tmp_path / "o", odom="/odometry/filtered"), capsys)
    assert "--odom-topic /odometry/filtered" in err


def test_a_topic_of_the_wrong_type_is_named_with_both_types(tmp_path, frames, capsys):
    bag = _bag(tmp_path, frames)
    err = _error(_argv(bag, tmp_path / "o", depth=R.ODOM_TOPIC), capsys)
    assert f"topic {R.ODOM_TOPIC} (--depth-topic): expected messages of type sensor_msgs/msg/Image, " \
           "found nav_msgs/msg/Odometry" in err
    err = _error(_argv(bag, tmp_path / "o", odom=R.DEPTH_TOPIC), capsys)
    assert "expected messages of type nav_msgs/msg/Odometry or geometry_msgs/msg/PoseStamped" in err
    err = _error(_argv(bag, tmp_path / "o", info=False) + ["--camera-info-topic", R.ODOM_TOPIC], capsys)
    assert "(--camera-info-topic): expected messages of type sensor_msgs/msg/CameraInfo" in err


def test_an_unsupported_encoding_or_a_short_image_is_named(tmp_path, frames, capsys):
    ts = R.typestore(1)
    rows = [r for r in R.recording_messages(frames, 1) if r[0] != R.DEPTH_TOPIC]
    f = frames[0]
    rgb = R.image_msg(ts, 1, f.t_ns, f.depth_m, "32FC1")
    rgb.encoding = "rgb8"
    err = _error(_argv(_bag(tmp_path, frames, rows + [(R.DEPTH_TOPIC, "sensor_msgs/msg/Image", f.t_ns, rgb)]),
                       tmp_path / "o"), capsys)
    assert "message 0: expected a depth image with encoding 16UC1 or 32FC1 or 64FC1, found encoding 'rgb8'" in err
    assert not (tmp_path / "o").exists()  # the first frame is checked before the output folder is made
    short = R.image_msg(ts, 1, f.t_ns, f.depth_m, "32FC1")
    short.data = short.data[:-8]
    err = _error(_argv(_bag(tmp_path, frames, rows + [(R.DEPTH_TOPIC, "sensor_msgs/msg/Image", f.t_ns, short)],
                            "short.bag"), tmp_path / "o"), capsys)
    assert f"topic {R.DEPTH_TOPIC}: message 0: expected step x height = 320 x 60 = 19200 bytes" in err
    assert "found 19192" in err


def test_nan_and_zero_depth_pixels_are_dropped_and_counted_not_an_error(tmp_path, frames, capsys):
    ts = R.typestore(1)
    rows = [r for r in R.recording_messages(frames, 1) if r[0] != R.DEPTH_TOPIC]
    n_bad = 0
    for k, f in enumerate(frames):
        d = f.depth_m.copy()
        d[5:10, :] = np.nan
        d[20:22, 10:30] = 0.0
        n_bad += 5 * d.shape[1] + 2 * 20
        # big-endian and padded rows decode the same
        rows.append((R.DEPTH_TOPIC, "sensor_msgs/msg/Image", f.t_ns,
                     R.image_msg(ts, 1, f.t_ns, d, "32FC1", k, big_endian=k % 2 == 1, pad=8 * (k % 2))))
    bag = _bag(tmp_path, frames, rows)
    with pytest.warns(RuntimeWarning, match=f"dropped {n_bad} of {3 * 80 * 60} used pixels"):
        assert main(_argv(bag, tmp_path / "o")) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["pixels"]["invalid_dropped"] == n_bad and summary["frames"]["fused"] == 3
    px = summary["pixels"]
    assert px["hits"] + px["no_return"] + px["too_near"] + px["invalid_dropped"] == px["total"] == 3 * 80 * 60


def test_a_goal_outside_the_map_is_named_with_the_map(tmp_path, frames, capsys):
    err = _error(_argv(_bag(tmp_path, frames), tmp_path / "o", goal=("30", "0", "0")), capsys)
    assert "--goal X Y Z: expected a point inside the map, x in [-10.00, 10.00)" in err
    assert "found [30.0, 0.0, 0.0]" in err
    assert not (tmp_path / "o").exists()
    err = _error(_argv(_bag(tmp_path, frames, name="c.bag"), tmp_path / "o", goal=("0", "0", "-1")), capsys)
    assert "z in [0.00, 3.00) m, found [0.0, 0.0, -1.0]" in err


def test_a_zero_quaternion_or_a_nan_pose_is_named(tmp_path, frames, capsys):
    ts = R.typestore(1)
    rows = [r for r in R.recording_messages(frames, 1) if r[0] != R.ODOM_TOPIC]
    t = frames[0].t_ns
    bad = rows + [(R.ODOM_TOPIC, "nav_msgs/msg/Odometry", t, R.odom_msg(ts, 1, t, (0, 0, 0), 0, (0, 0, 0, 0)))]
    err = _error(_argv(_bag(tmp_path, frames, bad), tmp_path / "o"), capsys)
    assert f"topic {R.ODOM_TOPIC}: message 0: expected a rotation quaternion of norm 1" in err
    nan = rows + [(R.ODOM_TOPIC, "nav_msgs/msg/Odometry", t, R.odom_msg(ts, 1, t, (np.nan, 0, 0), 0))]
    err = _error(_argv(_bag(tmp_path, frames, nan, "n.bag"), tmp_path / "o"), capsys)
    assert "expected a finite pose, found position [nan, 0.0, 0.0]" in err


def test_intrinsics_need_a_camera_info_topic_or_all_four_flags(tmp_path, frames, capsys):
    bag = _bag(tmp_path, frames)
    err = _error(_argv(bag, tmp_path / "o", info=False), capsys)
    assert "expected exactly one of --camera-info-topic T or --fx/--fy/--cx/--cy" in err
    err = _error(_argv(bag, tmp_path / "o", "--fx", "48.4", "--fy", "48.4", info=False), capsys)
    assert "['--cx', '--cy'] missing" in err
    err = _error(_argv(bag, tmp_path / "o", "--fx", "1", "--fy", "1", "--cx", "0", "--cy", "0"), capsys)
    assert "expected exactly one of" in err


def test_camera_info_of_another_image_size_is_named(tmp_path, frames, capsys):
    ts = R.typestore(1)
    fx, fy, cx, cy, w, h = R.ros_intrinsics()
    rows = [r for r in R.recording_messages(frames, 1) if r[0] != R.INFO_TOPIC]
    t = frames[0].t_ns
    rows.append((R.INFO_TOPIC, "sensor_msgs/msg/CameraInfo", t, R.info_msg(ts, 1, t, (fx, fy, cx, cy, 640, 480))))
    err = _error(_argv(_bag(tmp_path, frames, rows), tmp_path / "o"), capsys)
    assert "depth image: expected the camera info's size 640 x 480 px, found 80 x 60 px" in err


def test_zero_header_stamps_need_the_log_clock(tmp_path, frames, capsys):
    ts = R.typestore(1)
    rows = [r for r in R.recording_messages(frames, 1) if r[0] != R.ODOM_TOPIC]
    for t, p, yaw in R.odometry(frames):
        m = R.odom_msg(ts, 1, t, p, yaw)
        m.header.stamp.sec, m.header.stamp.nanosec = 0, 0
        rows.append((R.ODOM_TOPIC, "nav_msgs/msg/Odometry", t, m))
    bag = _bag(tmp_path, frames, rows)
    err = _error(_argv(bag, tmp_path / "o"), capsys)
    assert "expected a header stamp > 0 (--clock header), found 0; replay with --clock log" in err
    assert main(_argv(bag, tmp_path / "o", "--clock", "log")) == 0


def test_frames_with_no_pose_anywhere_near_are_an_error_naming_the_span(tmp_path, frames, capsys):
    ts = R.typestore(1)
    rows = [r for r in R.recording_messages(frames, 1) if r[0] != R.ODOM_TOPIC]
    t = frames[-1].t_ns + 10_000_000_000  # 10 s after the last frame
    rows.append((R.ODOM_TOPIC, "nav_msgs/msg/Odometry", t, R.odom_msg(ts, 1, t, (0, 0, 0), 0)))
    err = _error(_argv(_bag(tmp_path, frames, rows), tmp_path / "o"), capsys)
    assert "expected at least one depth frame with a pose" in err and "found none of 3 frames" in err


def test_a_method_that_reads_the_ground_truth_is_refused(tmp_path, frames, capsys):
    argv = _argv(_bag(tmp_path, frames), tmp_path / "o")
    argv[argv.index("agrnav_nopred")] = "oracle_window"
    err = _error(argv, capsys)
    assert "--method oracle_window: expected a method that does not read the simulator's ground truth" in err


def test_bad_flag_values_are_named(tmp_path, frames, capsys):
    bag = _bag(tmp_path, frames)
    err = _error(_argv(bag, tmp_path / "o", "--pose-tolerance-s", "-1"), capsys)
    assert "--pose-tolerance-s: expected a number >= 0, found -1.0" in err
    with pytest.raises(SystemExit):
        main(_argv(bag, tmp_path / "o", "--every", "0"))
    assert "expected a whole number >= 1, found 0" in capsys.readouterr().err
    err = _error(_argv(bag, tmp_path / "o") + ["--map-bounds", "5", "0", "-5", "1"], capsys)
    assert "expected XMIN < XMAX and YMIN < YMAX, found [5.0, 0.0, -5.0, 1.0]" in err
    err = _error(_argv(bag, tmp_path / "o", "--episode.window-lead-m", "-1"), capsys)
    assert "window_lead_m" in err and "-1" in err
    with pytest.raises(SystemExit):
        main(_argv(bag, tmp_path / "o", "--planner.search.no-such-field", "1"))
    assert "unrecognized arguments: --planner.search.no-such-field" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # refused before the output folder is made


def test_settings_of_the_wrong_kind_are_named(tmp_path, frames):
    from agrnav.errors import BadArgumentError
    from agrnav.replay import ReplaySettings, replay

    bag = _bag(tmp_path, frames)
    s = ReplaySettings(str(bag), "/depth", "/odom", (1.0, 0.0, 0.0), str(tmp_path / "o"), intrinsics=(1, 1, 1, 1),
                       episode={"window_lead_m": 2.0})
    with pytest.raises(BadArgumentError, match=r"ReplaySettings\.episode: expected None or EpisodeConfig, found dict"):
        replay(s)
