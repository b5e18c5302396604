"""Point cloud files and the scan window (agrnav.perception.points): every reader against the array it was
written from (files written here by hand, not by the code under test), the pose transform and the
voxelisation against hand-computed voxels, the free channel along a ray, and the bad inputs of
docs/bad_inputs.md rows 1-4 and 6 (empty, wrong shape, NaN / Inf, outside points)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.grid import GridSpec
from agrnav.perception.points import (
    SURFACE_PUSH_M,
    SensorPose,
    read_point_cloud,
    scan_window_grid,
    voxelize_scan,
)


@pytest.fixture
def cloud() -> np.ndarray:
    """float32 [7, 4]: x, y, z, intensity with negative, large and tiny values (exact in float32)."""
    rng = np.random.default_rng(3)
    a = rng.normal(0.0, 5.0, size=(7, 4)).astype(np.float32)
    a[0, :3] = (-1e4, 3.5e-7, 0.0)
    return a


def _ascii_value(v) -> str:
    return repr(float(v))  # a float32 value printed exactly (as float64 text)


# ----- readers: round trips ------------------------------------------------------------------------------
def test_npy_round_trips_and_ignores_extra_columns(tmp_path, cloud):
    np.save(tmp_path / "a.npy", cloud)
    np.save(tmp_path / "b.npy", cloud[:, :3].astype(np.float64))
    np.save(tmp_path / "c.npy", np.arange(12, dtype=np.int16).reshape(4, 3))
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "a.npy"), cloud[:, :3].astype(np.float64))
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "b.npy"), cloud[:, :3])
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "c.npy"), np.arange(12.0).reshape(4, 3))


def test_npy_structured_array_uses_the_xyz_fields(tmp_path, cloud):
    s = np.zeros(len(cloud), dtype=[("intensity", "f4"), ("z", "f8"), ("x", "f4"), ("y", "f4")])
    s["x"], s["y"], s["z"], s["intensity"] = cloud[:, 0], cloud[:, 1], cloud[:, 2], cloud[:, 3]
    np.save(tmp_path / "s.npy", s)
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "s.npy"), cloud[:, :3].astype(np.float64))


def test_kitti_bin_round_trips(tmp_path, cloud):
    cloud.astype("<f4").tofile(tmp_path / "000000.bin")
    got = read_point_cloud(tmp_path / "000000.bin")
    assert got.dtype == np.float64 and got.shape == (7, 3)
    np.testing.assert_array_equal(got, cloud[:, :3])
    (tmp_path / "empty.bin").write_bytes(b"")
    assert read_point_cloud(tmp_path / "empty.bin").shape == (0, 3)


def test_ascii_ply_round_trips_skipping_other_elements_and_properties(tmp_path, cloud):
    head = ["ply", "format ascii 1.0", "comment made by hand", "element camera 1", "property float focal",
            f"element vertex {len(cloud)}", "property float intensity", "property float x", "property float y",
            "property float z", "element face 1", "property list uchar int vertex_indices", "end_header"]
    body = ["35.0"] + [" ".join(_ascii_value(v) for v in (r[3], r[0], r[1], r[2])) for r in cloud] + ["3 0 1 2"]
    (tmp_path / "A.PLY").write_text("\n".join(head + body) + "\n")  # the suffix in any case
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "A.PLY"), cloud[:, :3])


@pytest.mark.parametrize("order, fmt", [("<", "binary_little_endian"), (">", "binary_big_endian")])
def test_binary_ply_round_trips(tmp_path, cloud, order, fmt):
    v = np.zeros(len(cloud), dtype=[("x", order + "f4"), ("red", "u1"), ("y", order + "f4"), ("z", order + "f8"),
                                    ("intensity", order + "f4")])
    v["x"], v["y"], v["z"], v["intensity"] = cloud[:, 0], cloud[:, 1], cloud[:, 2], cloud[:, 3]
    before = np.zeros(2, dtype=[("a", order + "i2")])  # a fixed-size element ahead of the vertices
    head = (f"ply\nformat {fmt} 1.0\nelement info 2\nproperty short a\nelement vertex {len(cloud)}\n"
            "property float x\nproperty uchar red\nproperty float y\nproperty double z\nproperty float intensity\n"
            "end_header\n")
    (tmp_path / "b.ply").write_bytes(head.encode() + before.tobytes() + v.tobytes())
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "b.ply"), cloud[:, :3].astype(np.float64))


def _pcd_header(fields, sizes, types, counts, n, data):
    return (f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {' '.join(fields)}\n"
            f"SIZE {' '.join(map(str, sizes))}\nTYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
            f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n")


def test_ascii_pcd_round_trips_nan_rows_included(tmp_path, cloud):
    c = cloud.copy()
    c[2, 1] = np.nan  # an organised cloud's missing return
    head = _pcd_header(["x", "y", "z", "intensity"], [4] * 4, ["F"] * 4, [1] * 4, len(c), "ascii")
    body = "\n".join(" ".join(_ascii_value(v) for v in r) for r in c) + "\n"
    (tmp_path / "a.pcd").write_text(head + body)
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "a.pcd"), c[:, :3].astype(np.float64))


def test_binary_pcd_round_trips_with_padding_and_multi_count_fields(tmp_path, cloud):
    rows = np.zeros(len(cloud), dtype=[("i", "<f4"), ("x", "<f4"), ("y", "<f4"), ("label", "<u2", (3,)),
                                       ("z", "<f8")])
    rows["i"], rows["x"], rows["y"], rows["z"] = cloud[:, 3], cloud[:, 0], cloud[:, 1], cloud[:, 2]
    rows["label"] = 7
    head = _pcd_header(["intensity", "x", "y", "label", "z"], [4, 4, 4, 2, 8], ["F", "F", "F", "U", "F"],
                       [1, 1, 1, 3, 1], len(cloud), "binary")
    (tmp_path / "b.pcd").write_bytes(head.encode() + rows.tobytes())
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "b.pcd"), cloud[:, :3].astype(np.float64))


# ----- readers: bad files --------------------------------------------------------------------------------
def _expect_file_error(path, *words):
    with pytest.raises(BadInputFileError) as e:
        read_point_cloud(path)
    msg = str(e.value)
    assert str(path) in msg and "expected" in msg and "found" in msg, msg
    for w in words:
        assert w in msg, msg


def test_missing_file_and_unknown_suffix(tmp_path):
    _expect_file_error(tmp_path / "nope.ply", "found none")
    (tmp_path / "a.xyz").write_text("1 2 3\n")
    _expect_file_error(tmp_path / "a.xyz", ".xyz", ".pcd")


@pytest.mark.parametrize("shape, word", [((5,), "(5,)"), ((5, 2), "(5, 2)"), ((3, 10), "transposed")])
def test_npy_of_the_wrong_shape(tmp_path, shape, word):
    np.save(tmp_path / "w.npy", np.zeros(shape, dtype=np.float32))
    _expect_file_error(tmp_path / "w.npy", word)


def test_npy_not_numeric_or_not_an_array(tmp_path):
    np.save(tmp_path / "o.npy", np.array([["a", "b", "c"]]))
    _expect_file_error(tmp_path / "o.npy", "dtype")
    (tmp_path / "t.npy").write_text("not numpy")
    _expect_file_error(tmp_path / "t.npy")


def test_bin_of_a_size_that_is_not_whole_points(tmp_path):
    (tmp_path / "x.bin").write_bytes(b"\0" * 20)
    _expect_file_error(tmp_path / "x.bin", "16", "20 bytes")


def test_ply_errors(tmp_path):
    head = "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
    (tmp_path / "noz.ply").write_bytes((head + "end_header\n").encode() + b"\0" * 32)
    _expect_file_error(tmp_path / "noz.ply", "x, y, z")
    full = head + "property float z\nend_header\n"
    (tmp_path / "short.ply").write_bytes(full.encode() + b"\0" * 40)  # 4 x 12 bytes needed
    _expect_file_error(tmp_path / "short.ply", "48 bytes", "40")
    (tmp_path / "nohead.ply").write_bytes(b"ply\nformat ascii 1.0\n")
    _expect_file_error(tmp_path / "nohead.ply", "end_header")
    (tmp_path / "ascii.ply").write_text(full.replace("binary_little_endian", "ascii") + "1 2 3\n4 5\n")
    _expect_file_error(tmp_path / "ascii.ply", "4 vertex lines")


def test_pcd_errors(tmp_path):
    head = _pcd_header(["x", "y", "z"], [4] * 3, ["F"] * 3, [1] * 3, 2, "binary_compressed")
    (tmp_path / "c.pcd").write_bytes(head.encode() + b"\0" * 24)
    _expect_file_error(tmp_path / "c.pcd", "binary_compressed")
    head = _pcd_header(["x", "y", "rgb"], [4] * 3, ["F"] * 3, [1] * 3, 2, "binary")
    (tmp_path / "noz.pcd").write_bytes(head.encode() + b"\0" * 24)
    _expect_file_error(tmp_path / "noz.pcd", "x, y, z", "rgb")
    head = _pcd_header(["x", "y", "z"], [4] * 3, ["F"] * 3, [1] * 3, 2, "binary")
    (tmp_path / "short.pcd").write_bytes(head.encode() + b"\0" * 12)
    _expect_file_error(tmp_path / "short.pcd", "24 bytes", "12")


# ----- pose and voxelisation -----------------------------------------------------------------------------
def test_pose_rotates_about_z_then_translates():
    pose = SensorPose(10.0, -5.0, 1.0, math.pi / 2)
    np.testing.assert_allclose(pose.to_world([[1.0, 0.0, 0.0], [0.0, 1.0, -1.0]]),
                               [[10.0, -4.0, 1.0], [9.0, -5.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("bad", [{"x_m": math.nan}, {"yaw_rad": math.inf}, {"z_m": "1"}, {"y_m": True}])
def test_pose_rejects_non_finite_or_non_numbers(bad):
    with pytest.raises(BadArgumentError, match=f"SensorPose.{next(iter(bad))}"):
        SensorPose(**bad)


def test_window_is_centred_on_the_sensor_with_the_floor_layer_below_zero():
    g = scan_window_grid(SensorPose(10.0, -5.0, 1.7, 0.4), 0.2, (8, 8, 6))
    assert g == GridSpec((9.2, -5.8, -0.2), 0.2, (8, 8, 6))


def test_points_land_in_the_hand_computed_voxels():
    """Pose (10, -5, 1) yaw 90 deg, window origin (9.2, -5.8, -0.2), 0.2 m voxels:
    sensor (0.3, -0.1, -0.3) -> world (10.1, -4.7, 0.7) -> voxel (4, 5, 4);
    sensor (0.1, 0.1, -1.0) -> world (9.9, -4.9, 0.0), a floor point -> pushed into the floor layer (3, 4, 0);
    sensor (5, 0, 0) -> world (10, 0, 1), outside the window."""
    pose = SensorPose(10.0, -5.0, 1.0, math.pi / 2)
    grid = scan_window_grid(pose, 0.2, (8, 8, 6))
    pts = np.array([[0.3, -0.1, -0.3, 9.0], [0.1, 0.1, -1.0, 9.0], [5.0, 0.0, 0.0, 9.0]])
    kept = pts.copy()
    w = voxelize_scan(pts, pose, grid)
    np.testing.assert_array_equal(pts, kept)  # the caller's array is not touched
    assert sorted(map(tuple, np.argwhere(w.occupied))) == [(3, 4, 0), (4, 5, 4)]
    assert (w.n_points, w.n_nonfinite, w.n_outside, w.n_inside) == (3, 0, 1, 2)
    assert not (w.free & w.occupied).any()


def test_a_floor_point_at_z_0_lands_in_layer_0_not_1():
    pose = SensorPose(0.0, 0.0, 1.0, 0.0)
    grid = scan_window_grid(pose, 0.2, (8, 8, 4))
    w = voxelize_scan(np.array([[0.5, 0.3, -1.0]]), pose, grid)
    assert np.argwhere(w.occupied).tolist() == [[6, 5, 0]]
    assert SURFACE_PUSH_M < 0.01 * grid.voxel_m  # small enough never to move a point that is not on a face


@pytest.mark.parametrize("yaw, hit, free_x", [(0.0, 6, [3, 4, 5]), (math.pi, 0, [1, 2, 3])])
def test_free_voxels_are_those_the_ray_crosses_before_its_point(yaw, hit, free_x):
    """Odd 7 x 7 grid: the sensor (0, 0, 0.5) is at the centre of voxel (3, 3, 3); a point 0.6 m ahead lies in
    voxel (6, 3, 3) (yaw 0) or (0, 3, 3) (yaw pi); the ray crosses the voxels between."""
    pose = SensorPose(0.0, 0.0, 0.5, yaw)
    grid = scan_window_grid(pose, 0.2, (7, 7, 6))
    w = voxelize_scan(np.array([[0.6, 0.0, 0.0]]), pose, grid)
    assert np.argwhere(w.occupied).tolist() == [[hit, 3, 3]]
    assert np.argwhere(w.free).tolist() == [[x, 3, 3] for x in free_x]


def test_a_voxel_both_hit_and_crossed_is_occupied_not_free():
    pose = SensorPose(0.0, 0.0, 0.5, 0.0)
    grid = scan_window_grid(pose, 0.2, (7, 7, 6))
    w = voxelize_scan(np.array([[0.6, 0.0, 0.0], [0.2, 0.0, 0.0]]), pose, grid)  # the second ends in (4, 3, 3)
    assert sorted(map(tuple, np.argwhere(w.occupied))) == [(4, 3, 3), (6, 3, 3)]
    assert np.argwhere(w.free).tolist() == [[3, 3, 3], [5, 3, 3]]


def test_rays_to_points_outside_still_mark_the_window_free():
    pose = SensorPose(0.0, 0.0, 0.5, 0.0)
    grid = scan_window_grid(pose, 0.2, (7, 7, 6))
    w = voxelize_scan(np.array([[10.0, 0.0, 0.0]]), pose, grid)
    assert not w.occupied.any() and w.n_outside == 1
    assert np.argwhere(w.free).tolist() == [[x, 3, 3] for x in range(3, 7)]


def test_nan_and_inf_rows_are_dropped_counted_and_warned_about():
    pose = SensorPose(0.0, 0.0, 1.0, 0.0)
    grid = scan_window_grid(pose, 0.2, (8, 8, 4))
    pts = np.array([[0.5, 0.3, -1.0], [np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.5, 0.3, -1.0]])
    with pytest.warns(RuntimeWarning, match="dropped 2 of 4 points"):
        w = voxelize_scan(pts, pose, grid, source="scan.pcd")
    assert (w.n_points, w.n_nonfinite, w.n_outside, w.n_inside) == (4, 2, 0, 2)
    assert np.argwhere(w.occupied).tolist() == [[6, 5, 0]]


def test_an_empty_cloud_gives_an_empty_window():
    pose = SensorPose(1.0, 2.0, 0.3, 0.0)
    grid = scan_window_grid(pose, 0.2, (8, 8, 4))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w = voxelize_scan(np.zeros((0, 3)), pose, grid)
    assert not w.occupied.any() and not w.free.any() and w.n_points == w.n_inside == 0


@pytest.mark.parametrize("bad", [np.zeros((4, 2)), np.zeros(6), np.array([["a", "b", "c"]])])
def test_voxelize_rejects_the_wrong_shape(bad):
    grid = scan_window_grid(SensorPose(), 0.2, (8, 8, 4))
    with pytest.raises(BadArgumentError, match=r"cloud: expected a numeric array \[N, 3\]"):
        voxelize_scan(bad, SensorPose(), grid, source="cloud")
