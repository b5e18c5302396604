"""Predictor: one load, batch-1 inference, the output contract and docs/bad_inputs.md rows 9 and 11."""

import numpy as np
import pytest
import torch

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.perception import Predictor, build_model, save_checkpoint
from agrnav.perception.predictor import OCCUPIED_NO_SEMANTICS

GRID = (16, 16, 8)


@pytest.fixture(scope="module")
def sconet_dir(tmp_path_factory):
    torch.manual_seed(0)
    d = tmp_path_factory.mktemp("sconet")
    save_checkpoint(d, build_model("sconet", grid_z=8), "sconet", {"grid_z": 8}, grid_shape=GRID, voxel_m=0.2)
    return d


@pytest.fixture(scope="module")
def opnet_dir(tmp_path_factory):
    torch.manual_seed(0)
    d = tmp_path_factory.mktemp("opnet")
    save_checkpoint(d, build_model("opnet"), "opnet", {}, grid_shape=GRID, voxel_m=0.2)
    return d


def _grid(seed=0):
    return np.random.default_rng(seed).random(GRID) < 0.3


def test_predict_matches_logits_argmax(sconet_dir):
    pred = Predictor.from_checkpoint(sconet_dir)
    assert pred.grid_shape == GRID and pred.voxel_m == 0.2 and pred.num_classes == 20 and pred.semantic
    occ = _grid()
    before = occ.copy()
    occupied, classes = pred.predict(occ)
    np.testing.assert_array_equal(occ, before)  # input untouched
    assert occupied.dtype == np.bool_ and classes.dtype == np.uint8
    assert occupied.shape == classes.shape == GRID
    logits = pred.predict_logits(occ)
    assert logits.shape == (20, *GRID) and logits.dtype == np.float32
    np.testing.assert_array_equal(classes, logits.argmax(0))
    np.testing.assert_array_equal(occupied, classes != 0)


def test_same_as_the_model_itself(sconet_dir):
    pred = Predictor.from_checkpoint(sconet_dir)
    occ = _grid(1)
    with torch.no_grad():
        ref = pred.model(torch.from_numpy(occ.astype(np.float32))[None, None])[0].numpy()
    np.testing.assert_allclose(pred.predict_logits(occ), ref, rtol=1e-5, atol=1e-5)
    assert not pred.model.training


def test_opnet_classes_are_free_or_occupied_no_semantics(opnet_dir):
    pred = Predictor.from_checkpoint(opnet_dir)
    assert not pred.semantic
    occ = _grid(2)
    occupied, classes = pred.predict(occ)
    logits = pred.predict_logits(occ)
    np.testing.assert_array_equal(occupied, logits[1] > logits[0])
    assert set(np.unique(classes)) <= {0, OCCUPIED_NO_SEMANTICS}
    np.testing.assert_array_equal(classes == OCCUPIED_NO_SEMANTICS, occupied)


@pytest.mark.parametrize("dtype", [np.uint8, np.int64, np.float32, np.float64])
def test_numeric_binary_grids_are_cast(sconet_dir, dtype):
    pred = Predictor.from_checkpoint(sconet_dir)
    occ = _grid(3)
    ref = pred.predict_logits(occ)
    np.testing.assert_array_equal(pred.predict_logits(occ.astype(dtype)), ref)
    # non-contiguous and read-only inputs are fine too
    view = np.asfortranarray(occ)
    view.flags.writeable = False
    np.testing.assert_array_equal(pred.predict_logits(view), ref)


def test_all_zero_and_all_one_succeed(sconet_dir):
    pred = Predictor.from_checkpoint(sconet_dir)
    for occ in (np.zeros(GRID, bool), np.ones(GRID, bool)):
        occupied, classes = pred.predict(occ)
        assert occupied.shape == GRID


@pytest.mark.parametrize("shape", [(16, 16, 7), (16, 16), (8, 16, 8), (1, 16, 16, 8)])
def test_wrong_shape_names_expected_and_found(sconet_dir, shape):
    pred = Predictor.from_checkpoint(sconet_dir)
    with pytest.raises(BadArgumentError, match=r"expected shape \(16, 16, 8\).*found"):
        pred.predict(np.zeros(shape, bool))


@pytest.mark.parametrize("bad", [2, -1, 0.5, np.nan, np.inf])
def test_non_binary_values_are_refused(sconet_dir, bad):
    pred = Predictor.from_checkpoint(sconet_dir)
    occ = _grid(4).astype(np.float64)
    occ[3, 4, 5] = bad
    with pytest.raises(BadArgumentError, match="0/1"):
        pred.predict(occ)


def test_non_numeric_dtype_is_refused(sconet_dir):
    pred = Predictor.from_checkpoint(sconet_dir)
    with pytest.raises(BadArgumentError, match="dtype"):
        pred.predict(np.full(GRID, "1"))


def test_nan_logits_raise_never_returned(sconet_dir):
    pred = Predictor.from_checkpoint(sconet_dir)
    with torch.no_grad():
        pred.model.head.conv_out.bias[3] = float("nan")
    with pytest.raises(AgrnavError, match="NaN/Inf"):
        pred.predict(_grid())
    with torch.no_grad():
        pred.model.head.conv_out.bias[3] = float("inf")
    with pytest.raises(AgrnavError, match="finite"):
        pred.predict_logits(_grid())
    with torch.no_grad():
        pred.model.head.conv_out.bias[3] = float("-inf")  # found by the min, not the max
    with pytest.raises(AgrnavError, match="NaN/Inf"):
        pred.predict(_grid())
    with pytest.raises(AgrnavError, match="NaN/Inf"):  # the probabilities' path checks the same way
        pred.predict_proba(_grid())
    with pytest.raises(AgrnavError, match="NaN/Inf"):
        pred.predict_and_proba(_grid())


@pytest.mark.parametrize("which", ["sconet", "opnet"])
def test_predict_and_proba_is_predict_and_predict_proba_in_one_pass(sconet_dir, opnet_dir, which, monkeypatch):
    pred = Predictor.from_checkpoint(sconet_dir if which == "sconet" else opnet_dir)
    occ = _grid(3)
    occupied, classes = pred.predict(occ)
    p_occ, _ = pred.predict_proba(occ)
    calls = []
    forward = pred.model.forward
    monkeypatch.setattr(pred.model, "forward", lambda x: calls.append(1) or forward(x))
    both = pred.predict_and_proba(occ)
    assert len(calls) == 1
    np.testing.assert_array_equal(both[0], occupied)
    np.testing.assert_array_equal(both[1], classes)
    np.testing.assert_array_equal(both[2], p_occ)
    assert both[0].dtype == np.bool_ and both[1].dtype == np.uint8 and both[2].dtype == np.float32


def test_bf16_predictor_close_to_fp32(sconet_dir):
    occ = _grid(5)
    ref = Predictor.from_checkpoint(sconet_dir).predict_logits(occ)
    pred = Predictor.from_checkpoint(sconet_dir, dtype="bf16")
    logits = pred.predict_logits(occ)
    assert logits.dtype == np.float32
    # bf16 keeps 8 mantissa bits: relative error ~ 2^-8 per op, a few ops deep
    assert np.abs(logits - ref).max() <= 0.05 * max(1.0, np.abs(ref).max())
    with pytest.raises(BadArgumentError, match="dtype"):
        Predictor.from_checkpoint(sconet_dir, dtype="int8")


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("channels_last", [False, True])
def test_class_argmax_equals_torch_argmax_ties_included(seed, channels_last):
    from agrnav.perception.predictor import _argmax_classes

    g = torch.Generator().manual_seed(seed)
    for logits in (torch.randint(-3, 3, (20, 8, 6, 5), generator=g).float(),  # few values: many ties
                   torch.randn(20, 8, 6, 5, generator=g), torch.randn(2, 8, 8, 4, generator=g).bfloat16()):
        if channels_last:  # the layout a channels-last head returns: [C,X,Y,Z] with C innermost
            logits = logits[None].contiguous(memory_format=torch.channels_last_3d)[0]
            assert not logits.is_contiguous()
        idx, bad = _argmax_classes(logits)
        assert idx.dtype == np.uint8 and bad == 0
        np.testing.assert_array_equal(idx, logits.float().argmax(0).numpy())


@pytest.mark.parametrize("channels_last", [False, True])
def test_class_argmax_counts_non_finite(channels_last):
    from agrnav.perception.predictor import _argmax_classes

    logits = torch.randn(5, 4, 4, 3, generator=torch.Generator().manual_seed(3))
    logits[0, 0, 0, 0] = float("nan")
    logits[4, 1, 2, 0] = float("-inf")
    logits[2, 3, 3, 2] = float("inf")
    if channels_last:
        logits = logits[None].contiguous(memory_format=torch.channels_last_3d)[0]
    assert _argmax_classes(logits)[1] == 3


def test_bf16_predictor_runs_a_channels_last_head_with_fp32_predictions(sconet_dir):
    fp32 = Predictor.from_checkpoint(sconet_dir)
    bf16 = Predictor.from_checkpoint(sconet_dir, dtype="bf16")
    assert not fp32.model.head.channels_last and bf16.model.head.channels_last
    assert bf16.model.head.conv_out.weight.is_contiguous(memory_format=torch.channels_last_3d)
    occ = _grid(7)
    occ_ref, cls_ref = fp32.predict(occ)
    occ_b, cls_b = bf16.predict(occ)
    # the labels are the argmax of the bf16 logits themselves ...
    logits = bf16.predict_logits(occ)
    np.testing.assert_array_equal(cls_b, logits.argmax(0))
    # ... and differ from fp32 only where fp32's top two classes are close
    top2 = np.sort(fp32.predict_logits(occ), axis=0)[-2:]
    differ = cls_b != cls_ref
    assert np.all(top2[1][differ] - top2[0][differ] < 0.1 * max(1.0, np.abs(top2).max()))


def test_auto_dtype_is_bf16_exactly_where_the_cpu_has_it(sconet_dir, monkeypatch):
    from agrnav.perception import predictor as mod

    for native in (True, False):
        monkeypatch.setattr(mod, "native_bf16_cpu", lambda native=native: native)
        assert mod.resolve_dtype("auto", "cpu") == ("bf16" if native else "fp32")
        assert mod.resolve_dtype("auto", "cuda") == "fp32"  # not measured there: full precision
        assert mod.resolve_dtype("fp16", "cpu") == "fp16"  # an explicit choice is kept
        assert Predictor.from_checkpoint(sconet_dir, dtype="auto").dtype_name == ("bf16" if native else "fp32")


# ----- 2-channel checkpoints (occupancy + observed free) -------------------------------------------------
@pytest.fixture(scope="module", params=["sconet", "opnet"])
def two_channel_dir(tmp_path_factory, request):
    torch.manual_seed(0)
    name = request.param
    kwargs = {"grid_z": 8, "in_channels": 2} if name == "sconet" else {"in_channels": 2}
    d = tmp_path_factory.mktemp(f"{name}_2ch")
    save_checkpoint(d, build_model(name, **kwargs), name, kwargs, grid_shape=GRID, voxel_m=0.2)
    return d


def test_two_channel_predict_feeds_occupied_then_free(two_channel_dir):
    pred = Predictor.from_checkpoint(two_channel_dir)
    assert pred.in_channels == 2
    occ, free = _grid(4), _grid(5) & ~_grid(4)
    before = (occ.copy(), free.copy())
    logits = pred.predict_logits(occ, free)
    np.testing.assert_array_equal(occ, before[0])  # inputs untouched
    np.testing.assert_array_equal(free, before[1])
    x = torch.from_numpy(np.stack([occ, free]).astype(np.float32))[None]  # [1, 2, X, Y, Z]: channel 0 occupied
    with torch.no_grad():
        ref = pred.model(x)[0].numpy()
    np.testing.assert_allclose(logits, ref, rtol=1e-5, atol=1e-5)
    occupied, classes = pred.predict(occ, free=free.astype(np.uint8))  # numeric 0/1 works as for occupancy
    np.testing.assert_array_equal(occupied, logits.argmax(0) == 1 if not pred.semantic else logits.argmax(0) != 0)
    # the channels are not interchangeable
    assert not np.allclose(pred.predict_logits(free, occ), logits, atol=1e-4)


def test_two_channel_checkpoint_requires_free(two_channel_dir):
    pred = Predictor.from_checkpoint(two_channel_dir)
    for call in (pred.predict, pred.predict_logits):
        with pytest.raises(BadArgumentError, match=r"free: .* takes 2 input channels .* found none"):
            call(_grid())


@pytest.mark.parametrize("bad,match", [(np.zeros((16, 16, 4), bool), r"free: expected shape \(16, 16, 8\)"),
                                       (np.full(GRID, 2, np.uint8), r"free: expected values 0/1 only"),
                                       (np.full(GRID, "a"), r"free: expected a bool or numeric")])
def test_two_channel_free_is_validated_like_occupancy(two_channel_dir, bad, match):
    pred = Predictor.from_checkpoint(two_channel_dir)
    with pytest.raises(BadArgumentError, match=match):
        pred.predict(_grid(), bad)


def test_one_channel_checkpoint_refuses_free(sconet_dir):
    pred = Predictor.from_checkpoint(sconet_dir)
    assert pred.in_channels == 1
    for call in (pred.predict, pred.predict_logits):
        with pytest.raises(BadArgumentError, match=r"free: .* takes 1 input channel .* found one of shape"):
            call(_grid(), free=_grid(1))
