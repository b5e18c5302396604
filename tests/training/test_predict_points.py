"""`agrnav predict` end to end: a hand-made scan (a wall ahead of a sensor at a known pose, and the floor)
through the shipped SCONet checkpoint writes input.bin / prediction.label / prediction.npz / prediction.png that
agree with each other and with the hand-computed window; 2-channel and occupancy-only checkpoints; the errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from agrnav.cli import main
from agrnav.datasets.labels import raw_to_learning
from agrnav.datasets.semantic_kitti import read_bin, read_label
from agrnav.grid import GridSpec
from agrnav.perception.points import SURFACE_PUSH_M, SensorPose

SCONET = Path(__file__).resolve().parents[2] / "src" / "agrnav" / "checkpoints" / "sconet"
POSE = SensorPose(4.0, -2.0, 0.8, math.radians(30.0))


def _scan(pose: SensorPose) -> np.ndarray:
    """float32 [N, 4] in the sensor frame: a wall 2.05 m ahead (x = 2.05, |y| <= 1, 0 < z_world < 1.5, heights
    off the voxel faces) and a floor patch (z_world = 0) between, plus a NaN row and a point far outside."""
    ys, zs = np.meshgrid(np.arange(-1.0, 1.0, 0.05), np.arange(0.025, 1.5, 0.05), indexing="ij")
    wall = np.stack([np.full(ys.size, 2.05), ys.ravel(), zs.ravel() - pose.z_m], axis=1)
    xs, ys = np.meshgrid(np.arange(0.5, 2.0, 0.1), np.arange(-0.5, 0.5, 0.1), indexing="ij")
    floor = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, -pose.z_m)], axis=1)
    pts = np.concatenate([wall, floor, [[np.nan, 0.0, 0.0], [50.0, 0.0, 0.0]]])
    return np.concatenate([pts, np.ones((len(pts), 1))], axis=1).astype(np.float32)


def _write_binary_ply(path: Path, pts: np.ndarray) -> Path:
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\nproperty float x\nproperty float y\n"
            "property float z\nproperty float intensity\nend_header\n")
    path.write_bytes(head.encode() + np.ascontiguousarray(pts, dtype="<f4").tobytes())
    return path


@pytest.fixture(scope="module")
def predicted(tmp_path_factory):
    d = tmp_path_factory.mktemp("predict")
    pts = _scan(POSE)
    src = _write_binary_ply(d / "scan.ply", pts)
    out = d / "out"
    argv = ["predict", "--points", str(src), "--checkpoint", str(SCONET), "--pose", *map(str, POSE.to_list()),
            "--out", str(out)]
    return pts, out, argv


def test_predict_writes_the_four_files_and_a_summary(predicted, capsys):
    pts, out, argv = predicted
    with pytest.warns(RuntimeWarning, match="dropped 1 of"):
        assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["points"] == len(pts) and summary["points_nonfinite_dropped"] == 1
    assert summary["points_outside_window"] == 1 and summary["points_in_window"] == len(pts) - 2
    for name in ("input.bin", "prediction.label", "prediction.npz", "prediction.png"):
        assert (out / name).is_file(), name
    assert (out / "prediction.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_window_and_input_are_the_hand_computed_ones(predicted):
    pts, out, argv = predicted
    if not (out / "prediction.npz").is_file():
        assert main(argv) == 0
    z = np.load(out / "prediction.npz")
    grid = GridSpec(tuple(z["origin_m"]), float(z["voxel_m"]), tuple(int(n) for n in z["shape"]))
    assert grid == GridSpec.centered((4.0, -2.0, -0.2), 0.2, (64, 64, 16))
    np.testing.assert_array_equal(z["pose"], POSE.to_list())
    inp = z["input"]
    np.testing.assert_array_equal(read_bin(out / "input.bin", grid.shape), inp)
    # the floor points sit in layer 0, none above it within 1.8 m of the sensor
    centres = grid.centers_m()
    d_xy = np.linalg.norm(centres[..., :2] - [4.0, -2.0], axis=-1)
    assert inp[:, :, 0].sum() > 10 and not inp[:, :, 1:][d_xy[:, :, 1:] < 1.8].any()
    # every wall point's voxel is occupied (the wall is 2.05 m along the 30 degree heading), each point taken
    # SURFACE_PUSH_M further along its ray, the documented rule
    wall = POSE.to_world(pts[:-2, :3][pts[:-2, 0] > 2.0].astype(np.float64))
    ray = wall - POSE.position_m
    wall = wall + ray * (SURFACE_PUSH_M / np.linalg.norm(ray, axis=1))[:, None]
    ijk = grid.world_to_index(wall)
    assert inp[tuple(ijk.T)].all()
    assert int(inp.sum()) == len({tuple(v) for v in ijk}) + int(inp[:, :, 0].sum())
    # the free channel: the voxels between the sensor and the wall, above the floor
    mid = grid.world_to_index(POSE.to_world([[1.0, 0.0, 0.0]]))[0]
    assert z["free"][tuple(mid)] and not (z["free"] & inp).any()


def test_the_label_file_holds_the_npz_classes_as_raw_ids(predicted):
    pts, out, argv = predicted
    if not (out / "prediction.npz").is_file():
        assert main(argv) == 0
    z = np.load(out / "prediction.npz")
    shape = tuple(int(n) for n in z["shape"])
    classes = raw_to_learning(read_label(out / "prediction.label", shape))
    np.testing.assert_array_equal(classes, z["classes"])
    np.testing.assert_array_equal(z["occupied"], z["classes"] != 0)
    assert z["occupied"].any()


def _tiny_checkpoint(d: Path, name: str, **kwargs) -> Path:
    from agrnav.perception import build_model, save_checkpoint

    return save_checkpoint(d, build_model(name, **kwargs), name, kwargs, grid_shape=(16, 16, 8), voxel_m=0.2)


def test_a_two_channel_checkpoint_gets_the_ray_cast_free_channel(tmp_path, monkeypatch):
    from agrnav.perception.predictor import Predictor
    from agrnav.training.predict_points import predict_points

    ckpt = _tiny_checkpoint(tmp_path / "ck2", "sconet", grid_z=8, in_channels=2)
    seen = {}
    real = Predictor.predict

    def spy(self, occupancy, free=None):
        seen["free"] = None if free is None else free.copy()
        return real(self, occupancy, free)

    monkeypatch.setattr(Predictor, "predict", spy)
    np.save(tmp_path / "p.npy", np.array([[0.65, 0.05, 0.0]]))
    s = predict_points(tmp_path / "p.npy", ckpt, tmp_path / "o", pose=SensorPose(0.1, 0.1, 0.5, 0.0))
    # window origin (-1.5, -1.5, -0.2): the sensor at the corner of voxel (8, 8, 3) (the window is centred on
    # it), the point (0.75, 0.15, 0.5) in (11, 8, 3); the ray crosses x = 8, 9, 10 within y-layer 8
    assert np.argwhere(seen["free"]).tolist() == [[8, 8, 3], [9, 8, 3], [10, 8, 3]]
    assert s["in_channels"] == 2 and s["input_free_voxels"] == 3 and s["input_occupied_voxels"] == 1
    np.testing.assert_array_equal(np.load(tmp_path / "o" / "prediction.npz")["free"], seen["free"])


def test_an_occupancy_only_checkpoint_writes_occupied_as_class_1(tmp_path):
    from agrnav.training.predict_points import predict_points

    ckpt = _tiny_checkpoint(tmp_path / "op", "opnet")
    np.save(tmp_path / "p.npy", np.array([[0.6, 0.0, 0.0], [0.0, 0.5, 0.2]]))
    predict_points(tmp_path / "p.npy", ckpt, tmp_path / "o", pose=SensorPose(0.0, 0.0, 0.5, 0.0))
    z = np.load(tmp_path / "o" / "prediction.npz")
    raw = read_label(tmp_path / "o" / "prediction.label", (16, 16, 8))
    np.testing.assert_array_equal(raw, np.where(z["occupied"], 10, 0))
    assert set(np.unique(z["classes"])) <= {0, 255}


def test_an_empty_cloud_runs_on_an_empty_window(tmp_path, capsys):
    np.save(tmp_path / "e.npy", np.zeros((0, 3), dtype=np.float32))
    assert main(["predict", "--points", str(tmp_path / "e.npy"), "--checkpoint", str(SCONET),
                 "--out", str(tmp_path / "o")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["points"] == 0 and summary["input_occupied_voxels"] == 0
    assert not read_bin(tmp_path / "o" / "input.bin", (64, 64, 16)).any()


@pytest.mark.parametrize("extra, words", [
    (["--grid", "32", "32", "16"], ["--grid", "(64, 64, 16)", "(32, 32, 16)"]),
    (["--voxel-m", "0.1"], ["--voxel-m", "0.2", "0.1"]),
    (["--pose", "0", "0", "nan", "0"], ["SensorPose.z_m", "nan"]),
])
def test_bad_arguments_are_named(tmp_path, capsys, extra, words):
    np.save(tmp_path / "p.npy", np.zeros((2, 3)))
    assert main(["predict", "--points", str(tmp_path / "p.npy"), "--checkpoint", str(SCONET),
                 "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err
    assert "agrnav: error:" in err and "expected" in err and "found" in err
    for w in words:
        assert w in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name, content, words", [
    ("missing.pcd", None, ["missing.pcd", "found none"]),
    ("scan.txt", b"1 2 3\n", ["scan.txt", ".npy", "'.txt'"]),
    ("bad.bin", b"\0" * 10, ["bad.bin", "multiple of 16 bytes", "10 bytes"]),
])
def test_bad_files_are_named(tmp_path, capsys, name, content, words):
    if content is not None:
        (tmp_path / name).write_bytes(content)
    assert main(["predict", "--points", str(tmp_path / name), "--checkpoint", str(SCONET),
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, err


def test_negative_pose_values_parse_as_numbers_not_flags():
    from agrnav.cli import build_parser

    args = build_parser(config_flags=False).parse_args(
        ["predict", "--points", "a.npy", "--checkpoint", "c", "--pose", "-1", "-2.5", "1.73", "-0.5"])
    assert args.pose == [-1.0, -2.5, 1.73, -0.5]
