"""The frames of a replay (docs/CONTRACTS.md, "Replay"): the pose of a frame (interpolated, nearest, none),
the optical -> body -> world axes, the camera mount, and depth images as rays; no rosbags needed."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.replay.frames import CameraMount, DepthRays, PoseTrack, yaw_of
from agrnav.replay.recording import Intrinsics, decode_depth, decode_pose

S = 1_000_000_000


def _q(yaw):
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


def test_a_frame_between_two_samples_gets_the_interpolated_pose():
    track = PoseTrack([0, S], [[0, 0, 0], [1, 2, 0]], [_q(0.0), _q(1.0)])
    p = track.at(S // 4, tolerance_s=1.0)
    assert p.rule == "interpolated"
    assert np.allclose(p.position_m, [0.25, 0.5, 0.0]) and p.yaw_rad == pytest.approx(0.25)  # slerp about z
    assert np.allclose(p.velocity_mps, [1.0, 2.0, 0.0])
    assert np.allclose(p.rotation @ [1, 0, 0], [math.cos(0.25), math.sin(0.25), 0])


def test_the_nearest_sample_within_the_tolerance_else_no_pose():
    track = PoseTrack([S, 2 * S], [[0, 0, 0], [1, 0, 0]], [_q(0.0), _q(0.0)])
    # both neighbours must lie within the tolerance to interpolate; otherwise the nearer one within it
    p = track.at(S + S // 10, tolerance_s=0.2)
    assert p.rule == "nearest" and np.allclose(p.position_m, [0, 0, 0]) and np.allclose(p.velocity_mps, [1, 0, 0])
    p = track.at(2 * S + S // 20, tolerance_s=0.1)  # after the last sample
    assert p.rule == "nearest" and np.allclose(p.position_m, [1, 0, 0])
    assert track.at(S - S // 5, tolerance_s=0.1) is None and track.at(3 * S, tolerance_s=0.5) is None
    assert track.at(S, tolerance_s=0.0).rule == "exact"


def test_samples_are_sorted_and_a_later_one_at_the_same_time_wins():
    track = PoseTrack([2 * S, 0, 2 * S], [[9, 9, 9], [0, 0, 0], [2, 0, 0]], [_q(0)] * 3)
    assert list(track.t_ns) == [0, 2 * S] and np.allclose(track.at(2 * S, 0.0).position_m, [2, 0, 0])
    single = PoseTrack([0], [[1, 1, 0]], [_q(0.5)])
    assert np.allclose(single.at(0, 0.1).velocity_mps, 0.0)


def test_optical_axes_map_to_the_body_frame():
    # a 3 x 3 image with the principal point at its centre pixel (ROS convention: pixel centres at whole u, v)
    rays = DepthRays(Intrinsics(1.0, 1.0, 1.0, 1.0), (3, 3))
    depth = np.full((3, 3), 2.0)
    r, counts = rays.rays(depth, np.zeros(3), np.eye(3))
    d = r.dirs.reshape(3, 3, 3)
    assert np.allclose(d[1, 1], [1, 0, 0])                      # the optical axis (z_opt) is body x
    assert d[1, 2][1] < 0 and abs(d[1, 2][2]) < 1e-12          # a pixel right of centre (x_opt) is body -y
    assert d[2, 1][2] < 0 and abs(d[2, 1][1]) < 1e-12          # a pixel below centre (y_opt) is body -z
    # range = pinhole depth x |(u - cx)/fx, (v - cy)/fy, 1|: the point lies on the plane at depth 2
    pts = r.origin_m + r.dirs * r.t_m[:, None]
    assert np.allclose(pts[:, 0], 2.0) and counts.hits == 9


def test_the_mount_offsets_and_pitches_the_camera_on_the_robot():
    yaw = math.pi / 2
    pose = SimpleNamespace(position_m=np.array([1.0, 2.0, 0.0]),
                           rotation=np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    origin, rot = CameraMount((0.5, 0.0, 0.3), pitch_rad=0.2).camera_pose(pose)
    assert np.allclose(origin, [1.0, 2.5, 0.3])                # 0.5 m forward along the robot's heading (+y)
    fwd = rot @ [1, 0, 0]
    assert fwd[2] == pytest.approx(-math.sin(0.2)) and yaw_of(rot) == pytest.approx(yaw)  # positive pitch: down
    with pytest.raises(BadArgumentError, match="camera mount"):
        CameraMount((0.0, float("nan"), 0.3))


def test_depth_values_sort_into_hits_no_return_too_near_and_invalid():
    rays = DepthRays(Intrinsics(10.0, 10.0, 1.5, 0.5), (2, 4))
    depth = np.array([[1.0, np.inf, -np.inf, np.nan], [0.0, -2.0, 0.1, 9.0]])
    r, c = rays.rays(depth, np.zeros(3), np.eye(3))
    assert (c.hits, c.no_return, c.too_near, c.invalid) == (1, 2, 2, 3)
    assert np.isfinite(r.t_m).sum() == 1
    # no return (+inf, 9 m beyond the 5 m gate) carves; too near and invalid do nothing
    assert list(r.too_near) == [False, False, True, True, True, True, True, False]


def test_a_stride_takes_the_pixel_nearest_each_block_centre_and_the_size_is_checked():
    rays = DepthRays(Intrinsics(100.0, 100.0, 7.5, 3.5, 16, 8), (8, 16), stride_px=4)
    assert list(rays.rows) == [1, 5] and list(rays.cols) == [1, 5, 9, 13]
    with pytest.raises(BadArgumentError, match="expected the camera info's size 16 x 8 px, found 32 x 8 px"):
        DepthRays(Intrinsics(100.0, 100.0, 7.5, 3.5, 16, 8), (8, 32))
    with pytest.raises(BadArgumentError, match="expected 16 x 8 px like the first frame, found 16 x 9 px"):
        rays.rays(np.ones((9, 16)), np.zeros(3), np.eye(3))


def _image(values: np.ndarray, encoding: str, big: bool = False, pad: int = 0):
    v = values.astype(values.dtype.newbyteorder(">" if big else "<"))
    rows = v.view(np.uint8).reshape(v.shape[0], -1)
    rows = np.concatenate([rows, np.zeros((rows.shape[0], pad), np.uint8)], axis=1)
    return SimpleNamespace(encoding=encoding, height=v.shape[0], width=v.shape[1], step=rows.shape[1],
                           is_bigendian=int(big), data=rows.reshape(-1), header=SimpleNamespace(frame_id="cam"))


def test_16uc1_is_millimetres_with_zero_as_no_measurement_in_either_byte_order():
    mm = np.array([[0, 1000, 65535], [250, 5, 1]], dtype=np.uint16)
    for big in (False, True):
        d = decode_depth(_image(mm, "16UC1", big, pad=2), "here").depth_m
        assert np.isnan(d[0, 0]) and d[0, 1] == 1.0 and d[0, 2] == pytest.approx(65.535)
        assert d[1].tolist() == pytest.approx([0.25, 0.005, 0.001])


def test_float_depth_keeps_inf_and_nan_and_a_wrong_size_is_named():
    m = np.array([[1.5, np.inf, -np.inf, np.nan]], dtype=np.float32)
    d = decode_depth(_image(m, "32FC1", big=True), "here").depth_m
    assert d[0, 0] == 1.5 and d[0, 1] == np.inf and d[0, 2] == -np.inf and np.isnan(d[0, 3])
    img = _image(m, "32FC1")
    img.step = 8
    with pytest.raises(BadInputFileError, match=r"here: expected height, width >= 1 and step >= width x 4 bytes"):
        decode_depth(img, "here")


def test_a_pose_is_normalised_and_a_zero_quaternion_refused():
    def msg(q):
        o = SimpleNamespace(x=q[0], y=q[1], z=q[2], w=q[3])
        pose = SimpleNamespace(position=SimpleNamespace(x=1.0, y=2.0, z=0.0), orientation=o)
        return SimpleNamespace(pose=pose, header=SimpleNamespace(frame_id="map"))

    s = decode_pose(msg([0, 0, 0, 2.0]), "geometry_msgs/msg/PoseStamped", "here")
    assert np.allclose(s.quaternion_xyzw, [0, 0, 0, 1]) and s.frame_id == "map"
    with pytest.raises(BadInputFileError, match="here: expected a rotation quaternion of norm 1"):
        decode_pose(msg([0, 0, 0, 0]), "geometry_msgs/msg/PoseStamped", "here")
