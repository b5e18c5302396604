"""Training the fine head: the loss, the block rule as the untrained head, learning, resume, bad inputs."""

import json

import numpy as np
import pytest
import torch

from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.perception.checkpoint import save_checkpoint
from agrnav.perception.fine_head import FineHeadConfig, FineOccupancyHead
from agrnav.perception.predictor import Predictor
from agrnav.perception.registry import build_model
from agrnav.sim.episode import EpisodeConfig
from agrnav.sim.loop_data import LoopDataConfig, generate_loop_dataset
from agrnav.training.train_fine import FineTrainConfig, evaluate_head, fine_loss, load_fine_frames, train_fine


@pytest.fixture(scope="module")
def fine_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("fine")
    cfg = LoopDataConfig(worlds=("corridor",), methods=("zhang",), train_episodes=1, valid_episodes=1,
                         fine_voxel_m=0.1)
    generate_loop_dataset(root / "data", cfg, episode_cfg=EpisodeConfig(timeout_s=3.0))
    torch.manual_seed(0)
    kw = {"grid_z": 16, "in_channels": 2, "channels": [8, 8, 8, 8]}
    base = save_checkpoint(root / "base", build_model("sconet", **kw), "sconet", kw, grid_shape=(64, 64, 16),
                           voxel_m=0.2)
    return root, base


def test_fine_loss_is_the_mean_bce_over_scored_voxels():
    logit = torch.tensor([[0.0, 2.0, -1.0, 5.0]])
    target = torch.tensor([[1.0, 0.0, 0.0, 1.0]])
    scored = torch.tensor([[True, True, False, False]])
    want = (np.log(2) + np.log1p(np.exp(2.0))) / 2
    assert float(fine_loss(logit, target, scored)) == pytest.approx(want, rel=1e-6)
    assert float(fine_loss(logit, target, torch.zeros_like(scored))) == 0.0


def test_the_untrained_head_scores_as_the_block_rule_and_training_moves_it(fine_data, tmp_path):
    root, base = fine_data
    pred = Predictor.from_checkpoint(base, dtype="fp32")
    frames = load_fine_frames(root / "data", ["00"], pred, floor_layers=2)
    assert len(frames) >= 2 and frames.fine_shape == (128, 128, 32)
    m = evaluate_head(FineOccupancyHead(FineHeadConfig(coarse_z=16, hidden=8)), frames)
    assert m["head"] == m["block"] and m["head"]["tp"] + m["head"]["fn"] > 0
    cfg = FineTrainConfig(base=str(base), data_root=str(root / "data"), out_dir=str(tmp_path / "run"), hidden=8,
                          batch_size=2, max_steps=30, valid_every=15, lr=3e-3, amp=False, num_threads=1)
    out = train_fine(cfg, log=lambda s: None)
    rows = [json.loads(x) for x in (out / "train_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [15, 30]
    assert rows[0]["block_iou"] == rows[1]["block_iou"]  # the block rule does not train
    assert rows[1]["train_loss"] < rows[0]["train_loss"]
    head = Predictor.from_checkpoint(base, dtype="fp32")
    head.attach_fine_head(out / "best")
    assert head.fine_factor == 2
    # resume: continues from step 30 to 45, one more row; a new run over the folder is refused
    train_fine(FineTrainConfig(**{**cfg.__dict__, "max_steps": 45}), resume=True, log=lambda s: None)
    rows = [json.loads(x) for x in (out / "train_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [15, 30, 45]
    with pytest.raises(BadArgumentError, match="new or empty folder"):
        train_fine(cfg, log=lambda s: None)
    with pytest.raises(BadArgumentError, match="trainer state"):
        train_fine(FineTrainConfig(**{**cfg.__dict__, "out_dir": str(tmp_path / "none")}), resume=True,
                   log=lambda s: None)


def test_data_without_fine_windows_or_a_one_channel_base_is_refused(fine_data, tmp_path):
    root, base = fine_data
    kw = {"grid_z": 16, "channels": [8, 8, 8, 8]}
    one = save_checkpoint(tmp_path / "one", build_model("sconet", **kw), "sconet", kw, grid_shape=(64, 64, 16),
                          voxel_m=0.2)
    with pytest.raises(BadArgumentError, match="2-channel"):
        load_fine_frames(root / "data", ["00"], Predictor.from_checkpoint(one), 2)
    (tmp_path / "plain" / "sequences" / "00" / "voxels").mkdir(parents=True)
    with pytest.raises(BadInputFileError, match="voxels_fine"):
        load_fine_frames(tmp_path / "plain", ["00"], Predictor.from_checkpoint(base), 2)
