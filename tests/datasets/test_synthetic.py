"""Synthetic scene-completion frames: determinism, seed bands, consistency, files round trip."""

import json

import numpy as np
import pytest

from agrnav.config import load_yaml, save_yaml
from agrnav.datasets.labels import raw_to_learning
from agrnav.datasets.semantic_kitti import read_frame
from agrnav.datasets.synthetic import (
    SynthConfig,
    frame_seeds,
    generate_dataset,
    generate_frame,
    read_index,
)
from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.grid import GridSpec
from agrnav.world import BENCHMARK_SEED_LIMIT, TRAIN_SEED_BASE, VALID_SEED_BASE, CameraConfig, make_world

SMALL = SynthConfig(grid_shape=(32, 32, 8), extra_views=2, camera=CameraConfig(stride_px=8))
SEEDS = [TRAIN_SEED_BASE + i for i in range(6)]


@pytest.fixture(scope="module")
def frames():
    return {s: generate_frame(s, SMALL) for s in SEEDS}


def test_deterministic(frames):
    s = SEEDS[0]
    again = generate_frame(s, SMALL)
    for key in ("input", "target", "invalid", "occluded"):
        np.testing.assert_array_equal(frames[s][key], again[key])
    assert frames[s]["pose"] == again["pose"] and frames[s]["grid"] == again["grid"]
    assert frames[s]["extra_poses"] == again["extra_poses"]
    assert not np.array_equal(frames[SEEDS[1]]["target"], frames[s]["target"]) or \
        frames[SEEDS[1]]["pose"] != frames[s]["pose"]


def test_benchmark_seeds_refused():
    for bad in (0, 7, BENCHMARK_SEED_LIMIT - 1):
        with pytest.raises(BadArgumentError, match="benchmark"):
            generate_frame(bad, SMALL)
    with pytest.raises(BadArgumentError):
        generate_frame(1.5e7, SMALL)


def test_frame_seed_bands():
    plan = frame_seeds(20, 5, 0.25)
    train = [s for q, s in plan if q == "00"]
    valid = [s for q, s in plan if q == "08"]
    assert len(train) == 15 and len(valid) == 5
    assert train == list(range(TRAIN_SEED_BASE + 5, TRAIN_SEED_BASE + 20))
    assert valid == list(range(VALID_SEED_BASE + 5, VALID_SEED_BASE + 10))
    assert all(TRAIN_SEED_BASE <= s < VALID_SEED_BASE for s in train)
    assert frame_seeds(1, 0, 0.5) == [("00", TRAIN_SEED_BASE)]
    assert [q for q, _ in frame_seeds(5, 0, 0.1)] == ["00"] * 4 + ["08"]  # small sets still get a valid frame
    assert [q for q, _ in frame_seeds(5, 0, 0.0)] == ["00"] * 5
    for frames, seed in ((0, 0), (5, -1), (10, 10_000_000 - 5)):
        with pytest.raises(BadArgumentError):
            frame_seeds(frames, seed, 0.1)


def test_grid_is_robot_centred_with_floor_layer(frames):
    for fr in frames.values():
        x, y, _ = fr["pose"].position_m
        g = fr["grid"]
        assert g == GridSpec.centered((x, y, -0.2), 0.2, (32, 32, 8))
        np.testing.assert_allclose(g.origin, [x - 3.2, y - 3.2, -0.2])
        world = make_world(fr["world"], fr["seed"])
        under = world.floor_class([[x, y]])[0]
        assert fr["target"][16, 16, 0] == under != 0  # layer 0 under the robot is the floor


def test_input_lies_on_target_surfaces(frames):
    for fr in frames.values():
        occ = fr["target"] > 0
        assert fr["input"].any()
        assert not np.any(fr["input"] & ~occ)  # every seen point is inside an occupied voxel
        assert not np.any(fr["input"] & fr["invalid"])  # seen voxels are valid
        assert not np.any(fr["invalid"] & ~fr["occluded"])  # invalid -> unseen by the main view too


def test_target_classes_come_from_the_world(frames):
    for fr in frames.values():
        world = make_world(fr["world"], fr["seed"])
        assert set(np.unique(fr["target"]).tolist()) <= world.classes() | {0}
        occ, cls = world.voxelize(fr["grid"])
        np.testing.assert_array_equal(cls, fr["target"])


def test_poses_are_free_and_plausible(frames):
    for fr in frames.values():
        world = make_world(fr["world"], fr["seed"])
        for p in [fr["pose"], *fr["extra_poses"]]:
            x, y, z = p.position_m
            assert (fr["mode"] == "ground" and z == pytest.approx(0.3)) or (fr["mode"] == "air" and 1 <= z <= 2)
            assert not world.collides_sphere((x, y, max(z, 0.301)), 0.3)
            assert SMALL.pitch_min_rad <= p.pitch_rad <= SMALL.pitch_max_rad
        assert len(fr["extra_poses"]) == 2


def test_extra_views_only_shrink_invalid():
    s = SEEDS[2]
    lone = generate_frame(s, SynthConfig(grid_shape=(32, 32, 8), extra_views=0, camera=CameraConfig(stride_px=8)))
    many = generate_frame(s, SynthConfig(grid_shape=(32, 32, 8), extra_views=4, camera=CameraConfig(stride_px=8)))
    np.testing.assert_array_equal(lone["invalid"], lone["occluded"])  # one view: unseen = invalid
    np.testing.assert_array_equal(lone["input"], many["input"])
    assert not np.any(many["invalid"] & ~lone["invalid"]) and many["invalid"].sum() < lone["invalid"].sum()


def test_camera_voxel_is_observed(frames):
    checked = 0
    for fr in frames.values():
        # The camera sits on a voxel corner (the grid is centred on it), so test a point just ahead.
        ahead = np.asarray(fr["pose"].position_m) + 0.05 * (fr["pose"].rotation() @ [1.0, 0.0, 0.0])
        ijk = fr["grid"].world_to_index(ahead)
        if fr["grid"].contains_index(ijk):  # a flying camera may be above this small grid
            assert not fr["invalid"][tuple(ijk)]
            checked += 1
    assert checked >= 1


def test_dataset_files_read_back(tmp_path):
    calls = []

    def progress(n):  # the CLI passes a tqdm bar's update
        calls.append(n)

    cfg = SynthConfig(extra_views=1, camera=CameraConfig(stride_px=8), valid_fraction=0.34)
    index_path = generate_dataset(tmp_path / "ds", frames=3, grid=(32, 32, 8), voxel_m=0.25, seed=11,
                                  progress=progress, cfg=cfg)
    assert calls == [1, 1, 1]
    index = json.loads(index_path.read_text())
    assert [(r["sequence"], r["frame_id"], r["seed"]) for r in index["frames"]] == [
        ("00", "000000", TRAIN_SEED_BASE + 11), ("00", "000001", TRAIN_SEED_BASE + 12),
        ("08", "000000", VALID_SEED_BASE + 11)]
    assert index["splits"] == {"train": ["00"], "valid": ["08"]}
    back = read_index(tmp_path / "ds")
    used = load_yaml(SynthConfig, tmp_path / "ds" / "synth_config.yaml")
    assert used.grid_shape == (32, 32, 8) and used.voxel_m == 0.25
    for rec in back["frames"]:
        fr = generate_frame(rec["seed"], used)
        assert rec["grid"] == fr["grid"] and rec["pose"] == fr["pose"] and rec["world"] == fr["world"]
        f = read_frame(tmp_path / "ds" / "sequences" / rec["sequence"] / "voxels", rec["frame_id"], (32, 32, 8),
                       require_labels=True, strict_labels=True)
        np.testing.assert_array_equal(f.input, fr["input"])
        np.testing.assert_array_equal(raw_to_learning(f.label), fr["target"])
        np.testing.assert_array_equal(f.invalid, fr["invalid"])
        np.testing.assert_array_equal(f.occluded, fr["occluded"])
        t = f.target()
        assert np.all(t[fr["invalid"]] == 255) and np.all(t[~fr["invalid"]] == fr["target"][~fr["invalid"]])
    with pytest.raises(BadArgumentError, match="existing"):
        generate_dataset(tmp_path / "ds", frames=1, grid=(32, 32, 8), seed=0, cfg=cfg)
    generate_dataset(tmp_path / "ds", frames=1, grid=(32, 32, 8), seed=0, cfg=cfg, overwrite=True)


@pytest.mark.parametrize("kwargs", [dict(worlds=("nowhere",), world_weights=(1.0,)), dict(world_weights=(1.0,)),
                                    dict(world_weights=(0.0, 0.0, 0.0)), dict(grid_shape=(64, 64)),
                                    dict(extra_views=-1), dict(voxel_m=0.0), dict(ground_probability=1.5),
                                    dict(flight_height_min_m=3.0)])
def test_bad_config(kwargs):
    with pytest.raises(BadConfigError):
        SynthConfig(**kwargs)


def test_config_yaml_round_trip(tmp_path):
    cfg = SynthConfig(grid_shape=(16, 16, 8), worlds=("street",), world_weights=(1.0,),
                      camera=CameraConfig(stride_px=2))
    assert load_yaml(SynthConfig, save_yaml(cfg, tmp_path / "c.yaml")) == cfg


def test_world_weights_select_worlds():
    cfg = SynthConfig(grid_shape=(16, 16, 8), worlds=("street", "corridor"), world_weights=(0.0, 1.0),
                      extra_views=0, camera=CameraConfig(stride_px=16))
    assert {generate_frame(TRAIN_SEED_BASE + i, cfg)["world"] for i in range(4)} == {"corridor"}
