"""Multi-process training: two CPU ranks on gloo (as torchrun would start them) train the tiny preset,
shard the data without overlap, and reduce the validation confusion so that it equals a
single-process evaluation of the saved weights (no frame counted twice, none left out)."""

from __future__ import annotations

import math

import pytest

from agrnav.errors import BadArgumentError
from agrnav.training.ddp import ShardSampler, launch_local
from agrnav.training.train import load_train_config, read_train_log, train

TINY_GRID = (16, 16, 8)


@pytest.mark.parametrize("length, world", [(7, 2), (3, 3), (2, 4), (0, 2)])
def test_shards_partition_the_dataset(length, world):
    shards = [ShardSampler(length, r, world).indices for r in range(world)]
    flat = sorted(i for s in shards for i in s)
    assert flat == list(range(length))
    assert max(len(s) for s in shards) - min(len(s) for s in shards) <= 1


def test_shard_sampler_rejects_a_bad_rank():
    with pytest.raises(BadArgumentError, match="rank"):
        ShardSampler(4, 2, 2)


def test_two_gloo_ranks_train_and_reduce_metrics_exactly(tmp_path):
    from agrnav.datasets.synthetic import SynthConfig, generate_dataset
    from agrnav.training.evaluate_checkpoint import evaluate_checkpoint

    data = tmp_path / "data"
    # 5 training frames (odd: the last DistributedSampler round pads) and 3 validation frames (odd:
    # rank 0 validates 2, rank 1 validates 1).
    generate_dataset(data, frames=8, grid=TINY_GRID, voxel_m=0.2, seed=7, cfg=SynthConfig(valid_fraction=0.375))
    cfg = load_train_config("tiny", [f"data_root={data}", f"out_dir={tmp_path / 'run'}", "epochs=1",
                                     "batch_size=1", "max_steps_per_epoch=null"])
    launch_local(train, (cfg,), world_size=2)
    rows = read_train_log(tmp_path / "run")
    assert [r["epoch"] for r in rows] == [1]
    # Each rank takes ceil(5 / 2) = 3 steps of batch 1.
    assert rows[0]["steps"] == math.ceil(5 / 2)
    assert all(r["val_frames"] == 3 and math.isfinite(r["train_loss"]) for r in rows)
    single = evaluate_checkpoint(tmp_path / "run" / "last", data, split="valid")
    assert single["frames"] == 3
    for key in ("iou", "precision", "recall", "miou"):
        assert rows[-1][f"val_{key}"] == pytest.approx(single["metrics"][key], abs=1e-12), key
    assert rows[-1]["val_per_class_iou"] == pytest.approx(single["metrics"]["per_class_iou"], abs=1e-12)
