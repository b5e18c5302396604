"""The shipped checkpoints (src/agrnav/checkpoints/) load through the navigation Predictor and keep
their held-out quality: 8 frames from TEST_SEED_BASE (never seen in training or validation, which
use TRAIN_SEED_BASE / VALID_SEED_BASE) are completed and scored with the SemanticKITTI metrics.

Thresholds sit honestly below the values measured when the checkpoints were trained (quoted next
to each); a retrained or broken checkpoint that loses quality fails here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import agrnav
from agrnav.metrics import SSCConfusion

CHECKPOINTS = Path(agrnav.__file__).parent / "checkpoints"
N_FRAMES = 8


@pytest.fixture(scope="module")
def held_out_frames():
    from agrnav.datasets.synthetic import SynthConfig, generate_frame
    from agrnav.world.generators import TEST_SEED_BASE

    cfg = SynthConfig(grid_shape=(64, 64, 16), voxel_m=0.2)
    return [generate_frame(TEST_SEED_BASE + i, cfg) for i in range(N_FRAMES)]


def _score(name: str, frames) -> dict:
    from agrnav.perception import Predictor

    predictor = Predictor.from_checkpoint(CHECKPOINTS / name)
    assert predictor.grid_shape == (64, 64, 16) and predictor.voxel_m == pytest.approx(0.2)
    conf = SSCConfusion(20 if predictor.num_classes == 20 else 2)
    for fr in frames:
        occupied, classes = predictor.predict(fr["input"])
        assert occupied.shape == fr["target"].shape and occupied.dtype == bool
        if predictor.num_classes == 20:
            np.testing.assert_array_equal(occupied, classes > 0)
            conf.update(classes, fr["target"], fr["invalid"].astype(np.uint8))
        else:
            conf.update(occupied.astype(np.uint8), (fr["target"] > 0).astype(np.uint8),
                        fr["invalid"].astype(np.uint8))
    return conf.compute()


# Floors (IoU, mIoU) for these 8 frames, about 15-25 % below what was measured when shipped.
FLOORS = {
    "sconet": (0.40, 0.025),  # measured IoU 0.489, mIoU 0.0333 (precision 0.832, recall 0.542)
    "opnet": (0.43, None),  # measured IoU 0.514 (precision 0.840, recall 0.570); occupancy only, no mIoU
    "lmscnet_ss": (0.40, 0.027),  # measured IoU 0.490, mIoU 0.0362 (precision 0.838, recall 0.540)
}


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_shipped_checkpoint_keeps_its_held_out_quality(name, held_out_frames):
    if not (CHECKPOINTS / name / "model.safetensors").is_file():
        pytest.fail(f"shipped checkpoint {CHECKPOINTS / name} is missing")
    m = _score(name, held_out_frames)
    iou_floor, miou_floor = FLOORS[name]
    assert m["frames"] == N_FRAMES
    assert m["iou"] >= iou_floor, m
    if miou_floor is not None:
        assert m["miou"] >= miou_floor, m


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_shipped_checkpoints_are_one_channel_and_load_strictly_into_an_explicit_in_channels_1_net(name):
    import torch
    from safetensors.torch import load_file

    from agrnav.errors import BadArgumentError
    from agrnav.perception import Predictor, build_model, load_checkpoint

    model, cfg = load_checkpoint(CHECKPOINTS / name)
    assert "in_channels" not in cfg.model_kwargs and cfg.in_channels == 1 and model.in_channels == 1
    explicit = build_model(cfg.model_name, **cfg.model_kwargs, in_channels=1)
    explicit.load_state_dict(load_file(str(CHECKPOINTS / name / "model.safetensors")), strict=True)
    x = (torch.rand(1, 1, *cfg.grid_shape, generator=torch.Generator().manual_seed(0)) < 0.15).float()
    with torch.no_grad():
        assert torch.equal(model(x), explicit.eval()(x))
    predictor = Predictor(model, cfg)
    assert predictor.in_channels == 1
    with pytest.raises(BadArgumentError, match="takes 1 input channel"):
        predictor.predict(np.zeros(cfg.grid_shape, bool), free=np.ones(cfg.grid_shape, bool))


@pytest.fixture(scope="module")
def loop_windows():
    """The perception calls of one short test-seed corridor episode of `zhang` (the windows every loop-trained
    checkpoint below is scored on), run once for the module."""
    from agrnav.sim.episode import EpisodeConfig, run_episode
    from agrnav.sim.methods import make_method
    from agrnav.world.generators import TEST_SEED_BASE, make_world

    samples = []
    run_episode(make_world("corridor", TEST_SEED_BASE + 7), make_method("zhang"), EpisodeConfig(timeout_s=6.0),
                recorder=samples.append)
    return samples


@pytest.mark.parametrize("folder,name,channels,floor", [
    ("checkpoints_loop", "sconet", 2, 0.74), ("checkpoints_loop", "lmscnet_ss", 2, 0.76),  # measured 0.872 / 0.894
    ("checkpoints_loop_b", "lmscnet_ss", 2, 0.76),  # measured 0.893
    ("checkpoints_loop_b_s1", "sconet", 2, 0.70), ("checkpoints_loop_b_s1", "lmscnet_ss", 2, 0.73),  # 0.826 / 0.862
    ("checkpoints_loop_b_s1", "sconet_no_mvit", 2, 0.72),  # measured 0.854
    ("checkpoints_loop_b_s1", "sconet_no_dsc", 2, 0.76),  # measured 0.900
    ("checkpoints_loop_b_s1", "sconet_no_cca", 2, 0.67),  # measured 0.794
    ("checkpoints_loop_b_s1_e120", "sconet", 2, 0.72),  # measured 0.852
    ("checkpoints_loop_b_s1_e120", "lmscnet_ss", 2, 0.74),  # measured 0.879
    ("checkpoints_loop_b_s1_e180", "sconet", 2, 0.72),  # measured 0.849
    ("checkpoints_loop_b_s1_e180", "lmscnet_ss", 2, 0.74),  # measured 0.879
    ("checkpoints_loop_b_s1_lr3e-3", "sconet", 2, 0.73),  # measured 0.867
    ("checkpoints_loop_b_s1_lr3e-3", "lmscnet_ss", 2, 0.69),  # measured 0.818
    ("checkpoints_loop_d_s1_lr3e-3", "sconet", 2, 0.76),  # measured 0.902
    ("checkpoints_loop_d_s1_lr1e-3", "lmscnet_ss", 2, 0.74),  # measured 0.879
    ("checkpoints_loop_d_s1_lr5e-3", "sconet", 2, 0.70),  # measured 0.825
    ("checkpoints_loop_d_s1_lr3e-4", "lmscnet_ss", 2, 0.72),  # measured 0.855
    ("checkpoints_loop_b_1ch", "sconet", 1, 0.71), ("checkpoints_loop_b_1ch", "lmscnet_ss", 1, 0.73)])  # 0.832 / 0.855
def test_loop_trained_checkpoints_keep_their_quality_on_loop_windows(folder, name, channels, floor, loop_windows):
    """benchmarks/checkpoints_loop*/ (in the repository, not the package): networks trained on the loop's own
    windows (2 channels, or the paper's 1), scored above the floor layer on windows of a short test-seed episode."""
    from agrnav.metrics import SSCMetrics
    from agrnav.perception import Predictor

    d = Path(__file__).resolve().parents[2] / "benchmarks" / folder / name
    predictor = Predictor.from_checkpoint(d, expect_model=name)
    assert predictor.in_channels == channels
    samples = loop_windows
    assert len(samples) >= 4
    metrics = SSCMetrics(20, floor_layers=1)
    for s in samples:
        x = (s.views.occupied, s.views.free) if channels == 2 else (s.views.occupied,)
        _, classes = predictor.predict(*x)
        target = np.where(s.truth_occupied, s.truth_classes, 0).astype(np.uint8)
        target[~s.views.inside] = 255
        metrics.update(classes, target, unobserved=~s.views.observed)
    m = metrics.compute()
    assert m["iou_above_floor"] > floor, m["iou_above_floor"]


def test_loop_trained_opnet_keeps_its_occupancy_quality_on_loop_windows(loop_windows):
    """benchmarks/checkpoints_loop/opnet (occupancy only): IoU of occupied above the floor layer on the windows of
    the same short test-seed episode (measured 0.877)."""
    from agrnav.perception import Predictor

    d = Path(__file__).resolve().parents[2] / "benchmarks" / "checkpoints_loop" / "opnet"
    predictor = Predictor.from_checkpoint(d, expect_model="opnet")
    assert predictor.in_channels == 2 and not predictor.semantic
    tp = fp = fn = 0
    for s in loop_windows:
        occ, _ = predictor.predict(s.views.occupied, s.views.free)
        scored = s.views.inside.copy()
        scored[:, :, :1] = False
        tp += int((occ & s.truth_occupied & scored).sum())
        fp += int((occ & ~s.truth_occupied & scored).sum())
        fn += int((~occ & s.truth_occupied & scored).sum())
    assert tp / (tp + fp + fn) > 0.75
