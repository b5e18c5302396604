"""Depth camera against analytic answers: plane, box corner, cylinder, range gate, stride, yaw/pitch."""

import math

import numpy as np
import pytest

from agrnav.config import from_dict
from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.world import Box, CameraConfig, CameraPose, Cylinder, DepthCamera, GroundPatch, World


def _world(*prims):
    return World("t", 0, (-50, -50, 0), (50, 50, 50), prims, (0, 0, 0), (1, 0, 0))


WALL_AT_3 = Box((3, -20, -20), (4, 20, 20), 13)


def test_defaults_match_facts():
    c = CameraConfig()
    assert (c.width_px, c.height_px, c.fx_px, c.fy_px, c.min_depth_m, c.max_depth_m) == (640, 480, 387.23, 387.23,
                                                                                        0.2, 5.0)
    assert c.principal_point_px == (320.0, 240.0)
    # Horizontal field of view about 79 degrees (docs/facts.md section 4).
    assert math.degrees(2 * math.atan(320 / 387.23)) == pytest.approx(79.2, abs=0.1)


def test_plane_at_known_depth():
    cam = DepthCamera(CameraConfig(stride_px=4))
    cap = cam.capture(_world(WALL_AT_3), CameraPose((0, 0, 1)))
    assert len(cap.points_m) == cam.num_rays == 160 * 120
    np.testing.assert_allclose(cap.points_m[:, 0], 3.0, atol=1e-12)  # pinhole depth = 3 for every pixel
    assert np.all(cap.classes == 13)
    np.testing.assert_array_equal(cap.origin_m, [0, 0, 1])
    depth, cls = cam.depth_image(_world(WALL_AT_3), CameraPose((0, 0, 1)))
    assert depth.shape == (120, 160) and np.allclose(depth, 3.0) and np.all(cls == 13)
    # The image's y axis points down and x right: the top-left pixel sees +y (left) and +z (up).
    cols = cap.points_m.reshape(120, 160, 3)
    assert cols[0, 0, 1] > 0 and cols[0, 0, 2] > 1 and cols[-1, -1, 1] < 0 and cols[-1, -1, 2] < 1
    half_w = 3 * (320 - 2) / 387.23  # outermost pixel centre u = 2 (stride 4) -> 318 px off centre
    assert cols[0, 0, 1] == pytest.approx(half_w)


def test_range_gate_on_pinhole_depth():
    cam = DepthCamera(CameraConfig(stride_px=8))
    far = Box((5.01, -20, -20), (6, 20, 20), 13)
    assert len(cam.capture(_world(far), CameraPose((0, 0, 1))).points_m) == 0
    # At 4.9 m every pixel is within the gate although the corner pixels' range exceeds 5 m.
    cap = cam.capture(_world(Box((4.9, -20, -20), (6, 20, 20), 13)), CameraPose((0, 0, 1)))
    assert len(cap.points_m) == cam.num_rays
    assert np.linalg.norm(cap.points_m - [0, 0, 1], axis=1).max() > 5.0
    # Nearer than 0.2 m: nothing, and nothing behind the near obstacle either.
    near = Box((0.1, -20, -20), (0.15, 20, 20), 13)
    assert len(cam.capture(_world(near, WALL_AT_3), CameraPose((0, 0, 1))).points_m) == 0


def test_nothing_behind_the_camera():
    cam = DepthCamera(CameraConfig(stride_px=8))
    behind = Box((-3, -20, -20), (-2, 20, 20), 13)
    side = Box((-1, 0.3, -20), (2, 0.5, 20), 14)  # half behind, half in front
    cap = cam.capture(_world(behind, side), CameraPose((0, 0, 1)))
    assert len(cap.points_m) > 0 and np.all(cap.points_m[:, 0] >= 0.2 - 1e-12) and np.all(cap.classes == 14)


def test_box_corner():
    # The optical axis (pixel 320, 240 with cx = 320.5, cy = 240.5) runs along the diagonal to the edge x = y = 0.
    cfg = CameraConfig(cx_px=320.5, cy_px=240.5, stride_px=1)
    cam = DepthCamera(cfg)
    box = Box((0, 0, 0), (1, 1, 1), 1)
    pose = CameraPose((-2, -2, 0.5), yaw_rad=math.pi / 4)
    depth, cls = cam.depth_image(_world(box), pose)
    assert depth[240, 320] == pytest.approx(2 * math.sqrt(2))
    cap = cam.capture(_world(box), pose)
    p = cap.points_m
    on_x0 = np.isclose(p[:, 0], 0) & (p[:, 1] >= -1e-9) & (p[:, 1] <= 1 + 1e-9)
    on_y0 = np.isclose(p[:, 1], 0) & (p[:, 0] >= -1e-9) & (p[:, 0] <= 1 + 1e-9)
    assert np.all((on_x0 | on_y0) & (p[:, 2] >= -1e-9) & (p[:, 2] <= 1 + 1e-9))  # only the two near faces
    assert on_x0.sum() > 1000 and on_y0.sum() > 1000


def test_cylinder_points_on_its_side():
    cfg = CameraConfig(cx_px=321.0, cy_px=241.0, stride_px=2)  # block (120, 160) is centred on the axis
    cam = DepthCamera(cfg)
    cyl = Cylinder((3, 0), 0.5, 0, 3, 18)
    cap = cam.capture(_world(cyl), CameraPose((0, 0, 1.5)))
    r = np.hypot(cap.points_m[:, 0] - 3, cap.points_m[:, 1])
    np.testing.assert_allclose(r, 0.5, atol=1e-9)
    assert np.all(cap.points_m[:, 0] < 3)  # only the near half is visible
    d, _ = cam.depth_image(_world(cyl), CameraPose((0, 0, 1.5)))
    assert d[120, 160] == pytest.approx(2.5)


@pytest.mark.parametrize("stride", [1, 3, 7, 640])
def test_stride_count(stride):
    cam = DepthCamera(CameraConfig(stride_px=stride))
    assert cam.num_rays == math.ceil(640 / stride) * math.ceil(480 / stride)
    assert CameraConfig(stride_px=stride).image_shape == (math.ceil(480 / stride), math.ceil(640 / stride))


def test_yaw_rotates_points():
    # Rotating world and camera by +90 degrees about z (x -> y, y -> -x) rotates the points.
    prims_a = (Box((2, -1, 0), (3, 0.5, 2), 13), Cylinder((2.5, 1.2), 0.3, 0, 1, 18))
    prims_b = (Box((-0.5, 2, 0), (1, 3, 2), 13), Cylinder((-1.2, 2.5), 0.3, 0, 1, 18))
    cam = DepthCamera(CameraConfig(stride_px=5))
    a = cam.capture(_world(*prims_a), CameraPose((0, 0, 1), yaw_rad=0.0))
    b = cam.capture(_world(*prims_b), CameraPose((0, 0, 1), yaw_rad=math.pi / 2))
    assert len(a.points_m) == len(b.points_m) > 100
    rot = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(a.points_m @ rot.T, b.points_m, atol=1e-9)
    np.testing.assert_array_equal(a.classes, b.classes)


def test_pitch_down_hits_floor_ahead():
    cam = DepthCamera(CameraConfig(cx_px=320.5, cy_px=240.5))
    floor = GroundPatch((-50, -50), (50, 50), 9)
    h, pitch = 1.2, math.radians(30)
    d, cls = cam.depth_image(_world(floor), CameraPose((0, 0, h), yaw_rad=0.3, pitch_rad=pitch))
    rng = h / math.sin(pitch)
    assert d[240, 320] == pytest.approx(rng)  # on-axis pixel: pinhole depth = range
    assert cls[240, 320] == 9
    # Looking up (negative pitch), the floor leaves the image's upper half.
    d_up, _ = cam.depth_image(_world(floor), CameraPose((0, 0, h), pitch_rad=-pitch))
    assert np.all(d_up[:240] == 0) and d_up[240, 320] == 0


def test_pitch_positive_means_down():
    R = CameraPose((0, 0, 0), pitch_rad=0.5).rotation()
    axis = R @ [1, 0, 0]
    assert axis[2] < 0 and axis[0] > 0
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("kwargs", [dict(position_m=(0, np.nan, 0)), dict(position_m=(0, 0)),
                                    dict(position_m=(0, 0, 0), yaw_rad=np.inf),
                                    dict(position_m=(0, 0, 0), pitch_rad=float("nan"))])
def test_bad_pose(kwargs):
    with pytest.raises(BadArgumentError):
        CameraPose(**kwargs)


@pytest.mark.parametrize("kwargs", [dict(width_px=0), dict(stride_px=0), dict(fx_px=-1.0), dict(min_depth_m=6.0),
                                    dict(max_depth_m=float("inf"))])
def test_bad_config(kwargs):
    with pytest.raises(BadConfigError):
        CameraConfig(**kwargs)


def test_config_from_yaml_dict():
    c = from_dict(CameraConfig, {"width_px": 320, "height_px": 240, "stride_px": 2})
    assert DepthCamera(c).num_rays == 160 * 120
    with pytest.raises(BadConfigError, match="focal"):
        from_dict(CameraConfig, {"focal": 3})
