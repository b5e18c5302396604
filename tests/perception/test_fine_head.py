"""The fine occupancy head: an untrained head is the block rule, checkpoints round-trip, the Predictor's fine path."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError, BadConfigError, CheckpointMismatchError
from agrnav.perception.checkpoint import load_checkpoint, save_checkpoint
from agrnav.perception.fine_head import (
    FINE_HEAD_DIR,
    FINE_HEAD_NAME,
    FineHeadConfig,
    FineOccupancyHead,
    build_fine_head,
    coarse_occupancy_logit,
    upsample_blocks,
)
from agrnav.perception.predictor import Predictor
from agrnav.perception.registry import build_model

SHAPE = (16, 16, 8)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 6), st.integers(0, 10_000))
def test_coarse_occupancy_logit_is_the_log_odds_of_not_empty(c, seed):
    logits = torch.from_numpy(np.random.default_rng(seed).normal(0, 4, (2, c, 3, 2, 2))).double()
    p_empty = torch.softmax(logits, 1)[:, 0]
    want = torch.log1p(-p_empty) - torch.log(p_empty)
    torch.testing.assert_close(coarse_occupancy_logit(logits), want, rtol=1e-9, atol=1e-9)


def test_upsample_blocks_repeats_each_voxel_over_its_block():
    x = torch.arange(2 * 3 * 2 * 4, dtype=torch.float32).reshape(2, 3, 2, 4)
    up = upsample_blocks(x, 2)
    assert up.shape == (2, 6, 4, 8)
    for i, j, k in [(0, 0, 0), (5, 3, 7), (3, 2, 5)]:
        assert torch.equal(up[:, i, j, k], x[:, i // 2, j // 2, k // 2])


def test_an_untrained_head_is_exactly_the_block_rule():
    torch.manual_seed(0)
    head = FineOccupancyHead(FineHeadConfig(coarse_z=SHAPE[2])).eval()
    logits = torch.randn(2, 20, *SHAPE) * 3
    fine_x = (torch.rand(2, 2, *(2 * n for n in SHAPE)) < 0.3).float()
    out = head(logits, fine_x)
    want = upsample_blocks(coarse_occupancy_logit(logits), 2)
    torch.testing.assert_close(out, want)
    # and a head whose last conv is not zero moves the answer (the test above is not vacuous)
    torch.nn.init.normal_(head.out.weight)
    assert not torch.allclose(head(logits, fine_x), want)


def test_the_head_reads_the_fine_input_only_in_its_receptive_field():
    torch.manual_seed(1)
    head = FineOccupancyHead(FineHeadConfig(coarse_z=SHAPE[2], hidden=8)).eval()
    for p in head.parameters():
        torch.nn.init.normal_(p, std=0.3)
    logits = torch.randn(1, 20, *SHAPE)
    fx = torch.zeros(1, 2, *(2 * n for n in SHAPE))
    a = head(logits, fx)
    fx[0, 0, 10, 10, 4] = 1.0
    changed = (head(logits, fx) - a).abs().amax(dim=3)[0] > 0  # [kX, kY]: columns that moved
    xs, ys = np.nonzero(changed.numpy())
    assert changed[10, 10] and max(abs(xs - 10).max(), abs(ys - 10).max()) <= 4  # 3x3 then 3x3 dilated 2: +-4


def test_bad_shapes_and_configs_are_named():
    head = FineOccupancyHead(FineHeadConfig(coarse_z=8))
    with pytest.raises(BadArgumentError, match="fine head input: expected shape"):
        head(torch.zeros(1, 20, 16, 16, 8), torch.zeros(1, 2, 32, 32, 8))
    with pytest.raises(BadArgumentError, match="coarse occupancy: expected"):
        head.forward_occupancy(torch.zeros(1, 16, 16, 4), torch.zeros(1, 2, 32, 32, 8))
    with pytest.raises(BadConfigError, match="factor"):
        FineHeadConfig(factor=1)
    with pytest.raises(BadArgumentError, match="fine_head"):
        build_fine_head("sconet")


def _coarse_checkpoint(tmp_path):
    model = build_model("sconet", grid_z=SHAPE[2], in_channels=2).eval()
    d = save_checkpoint(tmp_path / "sconet", model, "sconet", {"grid_z": SHAPE[2], "in_channels": 2},
                        grid_shape=SHAPE, voxel_m=0.2)
    return d


def _trained_looking_head(seed=0, coarse_z=SHAPE[2]):
    torch.manual_seed(seed)
    head = FineOccupancyHead(FineHeadConfig(coarse_z=coarse_z, hidden=8))
    torch.nn.init.normal_(head.out.weight, std=0.5)
    return head.eval()


def test_fine_head_checkpoints_round_trip_and_refuse_other_models(tmp_path):
    head = _trained_looking_head()
    d = save_checkpoint(tmp_path / "fine", head, FINE_HEAD_NAME, {"coarse_z": SHAPE[2], "hidden": 8},
                        grid_shape=tuple(2 * n for n in SHAPE), voxel_m=0.1, builder=build_fine_head)
    back, cfg = load_checkpoint(d, expect_model=FINE_HEAD_NAME, builder=build_fine_head)
    for k, v in head.state_dict().items():
        assert torch.equal(back.state_dict()[k], v)
    assert cfg.voxel_m == 0.1 and tuple(cfg.grid_shape) == tuple(2 * n for n in SHAPE)
    with pytest.raises(CheckpointMismatchError, match="model_name"):
        load_checkpoint(d, expect_model="sconet")


def test_predictor_loads_fine_folder_and_predict_fine_matches_the_head(tmp_path):
    d = _coarse_checkpoint(tmp_path)
    head = _trained_looking_head()
    save_checkpoint(d / FINE_HEAD_DIR, head, FINE_HEAD_NAME, {"coarse_z": SHAPE[2], "hidden": 8},
                    grid_shape=tuple(2 * n for n in SHAPE), voxel_m=0.1, builder=build_fine_head)
    pred = Predictor.from_checkpoint(d)
    assert pred.fine_factor == 2 and pred.fine_shape == (32, 32, 16)
    assert Predictor.from_checkpoint(d, fine=False).fine_head is None
    rng = np.random.default_rng(0)
    occ = rng.random(SHAPE) < 0.1
    free = ~occ & (rng.random(SHAPE) < 0.5)
    focc = occ.repeat(2, 0).repeat(2, 1).repeat(2, 2) & (rng.random((32, 32, 16)) < 0.5)
    ffree = free.repeat(2, 0).repeat(2, 1).repeat(2, 2)
    p_c, cls_c, p_f, cls_f = pred.predict_fine(occ, free, focc, ffree)
    p_ref, cls_ref = pred.predict_proba(occ, free)
    np.testing.assert_allclose(p_c, p_ref, rtol=1e-6)
    assert np.array_equal(cls_c, cls_ref) and np.array_equal(cls_f, cls_ref.repeat(2, 0).repeat(2, 1).repeat(2, 2))
    with torch.inference_mode():
        x = torch.from_numpy(np.stack([occ, free]).astype(np.float32))[None]
        fx = torch.from_numpy(np.stack([focc, ffree]).astype(np.float32))[None]
        want = torch.sigmoid(head(pred.model(x), fx))[0].numpy()
    np.testing.assert_allclose(p_f, want, rtol=1e-5, atol=1e-6)
    with pytest.raises(BadArgumentError, match="fine_occupancy: expected shape"):
        pred.predict_fine(occ, free, focc[:16], ffree)


def test_a_head_for_another_window_or_a_network_without_one_is_refused(tmp_path):
    pred = Predictor.from_checkpoint(_coarse_checkpoint(tmp_path))
    with pytest.raises(BadArgumentError, match="has no fine head"):
        pred.predict_fine(*(np.zeros(SHAPE, bool),) * 2, *(np.zeros((32, 32, 16), bool),) * 2)
    with pytest.raises(CheckpointMismatchError, match="coarse_z 4"):
        pred.attach_fine_head(_trained_looking_head(coarse_z=4))


def test_bf16_runs_the_head_channels_last_with_the_fp32_answer(tmp_path):
    d = _coarse_checkpoint(tmp_path)
    head = _trained_looking_head()
    save_checkpoint(d / FINE_HEAD_DIR, head, FINE_HEAD_NAME, {"coarse_z": SHAPE[2], "hidden": 8},
                    grid_shape=tuple(2 * n for n in SHAPE), voxel_m=0.1, builder=build_fine_head)
    p32, p16 = Predictor.from_checkpoint(d), Predictor.from_checkpoint(d, dtype="bf16")
    assert p16.fine_head.channels_last and not p32.fine_head.channels_last
    rng = np.random.default_rng(3)
    occ = rng.random(SHAPE) < 0.1
    free = ~occ & (rng.random(SHAPE) < 0.5)
    focc = occ.repeat(2, 0).repeat(2, 1).repeat(2, 2) & (rng.random((32, 32, 16)) < 0.5)
    ffree = free.repeat(2, 0).repeat(2, 1).repeat(2, 2)
    a, b = p32.predict_fine(occ, free, focc, ffree)[2], p16.predict_fine(occ, free, focc, ffree)[2]
    assert np.abs(a - b).max() < 0.05 and ((a >= 0.5) == (b >= 0.5)).mean() > 0.99
