"""SSC metrics against hand-computed matrices, a brute-force oracle and streaming invariants."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from agrnav.datasets import semantic_kitti as sk
from agrnav.errors import BadArgumentError
from agrnav.metrics import SSCConfusion, scores_from_confusion


def _oracle(pred, target, invalid, n):
    """Loop-based confusion matrix and scores written straight from the FACTS definitions."""
    c = np.zeros((n, n), dtype=np.int64)
    for p, t, inv in zip(pred.ravel(), target.ravel(), invalid.ravel()):
        if t == 255 or inv == 1:
            continue
        c[p, t] += 1
    ious = []
    for k in range(n):
        tp = c[k, k]
        fp = c[k, :].sum() - tp
        fn = c[:, k].sum() - tp
        ious.append(tp / (tp + fp + fn) if tp + fp + fn else 0.0)
    occ_tp = c[1:, 1:].sum()
    pred_occ = c[1:, :].sum()
    true_occ = c[:, 1:].sum()
    union = c.sum() - c[0, 0]
    return c, {
        "iou": occ_tp / union if union else 0.0,
        "precision": occ_tp / pred_occ if pred_occ else 0.0,
        "recall": occ_tp / true_occ if true_occ else 0.0,
        "miou": float(np.mean(ious[1:])),
        "per_class_iou": ious,
    }


def test_hand_computed_tiny_example():
    # 3 classes so every number can be checked by hand.
    target = np.array([0, 0, 1, 1, 2, 2, 255, 1])
    pred = np.array([0, 1, 1, 2, 2, 2, 1, 0])
    inv = np.array([0, 0, 0, 0, 0, 0, 0, 1])  # the last voxel is not scored
    conf = SSCConfusion(3)
    conf.update(pred, target, inv)
    # scored pairs (p, t): (0,0) (1,0) (1,1) (2,1) (2,2) (2,2)
    want = np.array([[1, 0, 0],
                     [1, 1, 0],
                     [0, 1, 2]])
    np.testing.assert_array_equal(conf.matrix, want)
    r = conf.compute()
    # IoU_0 = 1 / (1 + 0 + 1) ; IoU_1 = 1 / (1 + 1 + 1) ; IoU_2 = 2 / (2 + 1 + 0)
    assert r["per_class_iou"] == pytest.approx([1 / 2, 1 / 3, 2 / 3])
    assert r["miou"] == pytest.approx((1 / 3 + 2 / 3) / 2)
    # occupied TP = C[1:,1:].sum() = 4; predicted occupied = 5; truly occupied = 4; union = 6 - 1 = 5
    assert r["precision"] == pytest.approx(4 / 5)
    assert r["recall"] == pytest.approx(4 / 4)
    assert r["iou"] == pytest.approx(4 / 5)
    assert r["frames"] == 1 and r["voxels"] == 6


def test_rows_are_predictions_columns_truth():
    conf = SSCConfusion(20)
    conf.update(np.array([3]), np.array([7]))
    m = conf.matrix
    assert m[3, 7] == 1 and m.sum() == 1


def test_ignore_and_invalid_masks():
    target = np.array([[255, 255], [4, 4]], dtype=np.uint8)
    pred = np.array([[4, 9], [4, 0]], dtype=np.uint8)
    conf = SSCConfusion()
    conf.update(pred, target, invalid=np.array([[0, 0], [0, 1]], dtype=bool))
    assert conf.matrix.sum() == 1 and conf.matrix[4, 4] == 1
    conf_u8 = SSCConfusion()
    conf_u8.update(pred, target, invalid=np.array([[0, 0], [0, 1]], dtype=np.uint8))
    np.testing.assert_array_equal(conf_u8.matrix, conf.matrix)
    # without invalid both label-4 voxels count
    conf2 = SSCConfusion()
    conf2.update(pred, target)
    assert conf2.matrix[4, 4] == 1 and conf2.matrix[0, 4] == 1
    # an ignored voxel may carry any prediction, even out of range
    conf3 = SSCConfusion()
    conf3.update(np.array([99, 1]), np.array([255, 1]))
    assert conf3.matrix[1, 1] == 1


def test_absent_classes_count_zero_in_miou():
    conf = SSCConfusion(20)
    conf.update(np.array([1, 1, 0]), np.array([1, 1, 0]))
    r = conf.compute()
    assert r["per_class_iou"][1] == 1.0
    assert r["per_class_iou"][0] == 1.0
    assert r["miou"] == pytest.approx(1 / 19)  # 18 absent classes count as 0
    assert r["iou"] == r["precision"] == r["recall"] == 1.0


def test_empty_accumulator_is_all_zero():
    r = SSCConfusion().compute()
    assert r["iou"] == r["precision"] == r["recall"] == r["miou"] == 0.0
    assert r["per_class_iou"] == [0.0] * 20 and r["frames"] == 0
    # only empty voxels scored: every completion ratio is 0/0 -> 0
    conf = SSCConfusion()
    conf.update(np.zeros(5, np.uint8), np.zeros(5, np.uint8))
    r = conf.compute()
    assert r["iou"] == 0.0 and r["precision"] == 0.0 and r["recall"] == 0.0 and r["per_class_iou"][0] == 1.0


_frames = st.integers(1, 6).flatmap(lambda k: st.lists(
    st.tuples(
        hnp.arrays(np.uint8, (k, 3, 2), elements=st.integers(0, 4)),
        hnp.arrays(np.uint8, (k, 3, 2), elements=st.sampled_from([0, 1, 2, 3, 4, 255])),
        hnp.arrays(np.bool_, (k, 3, 2)),
    ), min_size=1, max_size=6))


@settings(max_examples=60, deadline=None)
@given(_frames)
def test_streaming_equals_one_shot_and_oracle(frames):
    n = 5
    streaming = SSCConfusion(n)
    for p, t, inv in frames:
        streaming.update(p, t, inv)
    one_shot = SSCConfusion(n)
    cat = [np.concatenate([f[i] for f in frames]) for i in range(3)]
    one_shot.update(*cat, frames=len(frames))
    np.testing.assert_array_equal(streaming.matrix, one_shot.matrix)
    c, want = _oracle(*cat, n)
    np.testing.assert_array_equal(streaming.matrix, c)
    got = streaming.compute()
    for key in ("iou", "precision", "recall", "miou"):
        assert got[key] == pytest.approx(want[key])
    assert got["per_class_iou"] == pytest.approx(want["per_class_iou"])
    # merging two halves equals the whole (distributed reduction)
    a, b = SSCConfusion(n), SSCConfusion(n)
    for i, (p, t, inv) in enumerate(frames):
        (a if i % 2 else b).update(p, t, inv)
    a.merge(b)
    np.testing.assert_array_equal(a.matrix, streaming.matrix)
    assert a.frames == streaming.frames == one_shot.frames == len(frames)


def test_frame_counting_with_batch_axis():
    conf = SSCConfusion()
    conf.update(np.zeros((4, 2, 2, 2), np.int64), np.zeros((4, 2, 2, 2), np.int64))
    assert conf.frames == 4
    conf.update(np.zeros((2, 2, 2), np.int64), np.zeros((2, 2, 2), np.int64))
    assert conf.frames == 5


def test_matrix_is_a_copy_and_inputs_untouched():
    conf = SSCConfusion()
    p, t = np.array([1, 2]), np.array([1, 255])
    tp, tt = p.copy(), t.copy()
    conf.update(p, t)
    m = conf.matrix
    m[:] = 100
    assert conf.matrix.sum() == 1
    np.testing.assert_array_equal(p, tp)
    np.testing.assert_array_equal(t, tt)
    conf.reset()
    assert conf.matrix.sum() == 0 and conf.frames == 0


def test_bad_inputs():
    conf = SSCConfusion()
    with pytest.raises(BadArgumentError, match="shape"):
        conf.update(np.zeros(3, int), np.zeros(4, int))
    with pytest.raises(BadArgumentError, match=r"pred: expected classes 0..19, found \[20\]"):
        conf.update(np.array([20]), np.array([1]))
    with pytest.raises(BadArgumentError, match=r"target: expected classes 0..19 or 255, found \[30\]"):
        conf.update(np.array([1]), np.array([30]))
    with pytest.raises(BadArgumentError, match="dtype float"):
        conf.update(np.array([1.0]), np.array([1]))
    with pytest.raises(BadArgumentError, match="invalid"):
        conf.update(np.array([1]), np.array([1]), invalid=np.array([0, 0]))
    with pytest.raises(BadArgumentError, match="num_classes 20, found 2"):
        conf.merge(SSCConfusion(2))
    with pytest.raises(BadArgumentError, match="num_classes"):
        SSCConfusion(1)
    with pytest.raises(BadArgumentError, match="square"):
        scores_from_confusion(np.zeros((2, 3)))
    assert conf.matrix.sum() == 0  # failed updates added nothing


def test_from_matrix_round_trip():
    rng = np.random.default_rng(0)
    m = rng.integers(0, 100, size=(20, 20))
    conf = SSCConfusion.from_matrix(m, frames=3)
    np.testing.assert_array_equal(conf.matrix, m)
    assert conf.compute()["frames"] == 3
    with pytest.raises(BadArgumentError, match="negative"):
        SSCConfusion.from_matrix(-m)


def test_predictions_written_as_raw_ids_score_perfectly(tmp_path):
    rng = np.random.default_rng(5)
    shape = (8, 8, 4)
    classes = rng.integers(0, 20, size=shape).astype(np.uint8)
    sk.write_prediction(tmp_path, 8, 0, classes)
    back = sk.read_prediction(tmp_path, 8, 0, shape)
    conf = SSCConfusion()
    conf.update(back, classes)
    r = conf.compute()
    assert r["iou"] == 1.0 and r["precision"] == 1.0 and r["recall"] == 1.0
    present = np.unique(classes)
    assert all(r["per_class_iou"][c] == 1.0 for c in present)
    assert np.trace(conf.matrix) == classes.size


def test_non_contiguous_and_wide_dtype_inputs_match_oracle():
    rng = np.random.default_rng(11)
    pred = rng.integers(0, 20, size=(6, 5, 4)).astype(np.int64)
    target = rng.choice(np.r_[np.arange(20), 255], size=(6, 5, 4)).astype(np.int32)
    invalid = rng.random((6, 5, 4)) < 0.3
    views = (np.asfortranarray(pred)[:, ::-1], np.asfortranarray(target)[:, ::-1], invalid[:, ::-1])
    conf = SSCConfusion()
    conf.update(*views)
    c, _ = _oracle(*(np.ascontiguousarray(v) for v in views), 20)
    np.testing.assert_array_equal(conf.matrix, c)


def test_max_num_classes_does_not_overflow():
    n = 255
    conf = SSCConfusion(n)
    p = np.array([254, 254, 0, 3], dtype=np.uint8)
    t = np.array([254, 0, 254, 255], dtype=np.uint8)
    conf.update(p, t)
    m = conf.matrix
    assert m[254, 254] == 1 and m[254, 0] == 1 and m[0, 254] == 1 and m.sum() == 3


def test_torch_tensors_accepted():
    torch = pytest.importorskip("torch")
    pred = torch.tensor([[1, 2], [0, 0]])
    target = torch.tensor([[1, 2], [255, 1]], dtype=torch.int64)
    conf = SSCConfusion()
    conf.update(pred, target, invalid=torch.tensor([[False, True], [False, False]]))
    m = conf.matrix
    assert m[1, 1] == 1 and m[0, 1] == 1 and m.sum() == 2


# ----- above-floor and never-observed scores (SSCMetrics) -------------------------------------------
def test_above_floor_and_unobserved_hand_computed():
    from agrnav.metrics import SSCMetrics

    # one column pair [X=1, Y=2, Z=3], floor_layers 1; per voxel (y, z): pred, target, invalid, unobserved
    #   (0,0) 9  9  .  .   floor layer
    #   (0,1) 1  1  .  U
    #   (0,2) 0 13  .  U
    #   (1,0) 9  0  .  U   floor layer: not in the unobserved scores
    #   (1,1) 13 0  I  U   invalid: nowhere
    #   (1,2) 13 13 .  .
    pred = np.array([[[9, 1, 0], [9, 13, 13]]], dtype=np.uint8)
    target = np.array([[[9, 1, 13], [0, 0, 13]]], dtype=np.uint8)
    invalid = np.array([[[0, 0, 0], [0, 1, 0]]], dtype=np.uint8)
    unobserved = np.array([[[0, 1, 1], [1, 1, 0]]], dtype=bool)
    m = SSCMetrics(20, floor_layers=1)
    m.update(pred, target, invalid, unobserved)
    r = m.compute()
    # all layers, pairs (9,9) (1,1) (0,13) (9,0) (13,13): 3 occupied hits of 4 predicted, 4 true, 5 in the union
    assert (r["precision"], r["recall"], r["iou"]) == (0.75, 0.75, 0.6)
    assert r["voxels"] == 5 and r["frames"] == 1 and r["floor_layers"] == 1
    # z >= 1, pairs (1,1) (0,13) (13,13): 2 hits of 2 predicted, 3 true, 3 in the union
    assert r["precision_above_floor"] == 1.0
    assert r["recall_above_floor"] == pytest.approx(2 / 3) and r["iou_above_floor"] == pytest.approx(2 / 3)
    assert r["voxels_above_floor"] == 3
    # car 1/1, building 1/(1 + 0 + 1), road absent above the floor
    assert r["per_class_iou_above_floor"][1] == 1.0 and r["per_class_iou_above_floor"][13] == 0.5
    assert r["per_class_iou_above_floor"][9] == 0.0 and r["per_class_iou"][9] == 0.5
    assert r["miou_above_floor"] == pytest.approx(1.5 / 19)
    # never observed, z >= 1, valid: (0,1) occupied hit, (0,2) an occupied voxel predicted empty
    assert (r["unobserved_precision"], r["unobserved_recall"], r["unobserved_iou"]) == (1.0, 0.5, 0.5)
    assert r["unobserved_voxels"] == 2
    # the all-layer keys are SSCConfusion's, value for value
    conf = SSCConfusion(20)
    conf.update(pred, target, invalid)
    assert {k: r[k] for k in conf.compute()} == conf.compute()


def _oracle_occupancy(pred, target, scored):
    tp = fp = fn = 0
    for p, t, s in zip(pred.ravel(), target.ravel(), scored.ravel()):
        if s:
            tp += p != 0 and t != 0
            fp += p != 0 and t == 0
            fn += p == 0 and t != 0
    div = lambda a, b: a / b if b else 0.0  # noqa: E731
    return div(tp, tp + fp), div(tp, tp + fn), div(tp, tp + fp + fn), tp + fp + fn


@pytest.mark.parametrize("seed,floor", [(0, 0), (1, 1), (2, 3)])
def test_ssc_metrics_equal_brute_force_and_stream(seed, floor):
    from agrnav.metrics import SSCMetrics

    rng = np.random.default_rng(seed)
    frames = []
    for _ in range(3):
        shape = (4, 3, 5)
        target = rng.choice(np.array([0, 0, 0, 1, 9, 13, 255], dtype=np.uint8), size=shape)
        frames.append((rng.integers(0, 20, size=shape).astype(np.uint8), target,
                       (rng.random(shape) < 0.15).astype(np.uint8), rng.random(shape) < 0.5))
    whole, merged = SSCMetrics(20, floor), SSCMetrics(20, floor)
    for p, t, inv, u in frames:
        whole.update(p, t, inv, u)
        part = SSCMetrics(20, floor)
        part.update(p, t, inv, u)
        merged.merge(part)
    r = whole.compute()
    assert r == merged.compute() and r["frames"] == 3
    p, t, inv, u = (np.concatenate([f[k] for f in frames]) for k in range(4))
    _, every = _oracle(p, t, inv, 20)
    _, above = _oracle(p[..., floor:], t[..., floor:], inv[..., floor:], 20)
    for suffix, want in (("", every), ("_above_floor", above)):
        for k in ("iou", "precision", "recall", "miou"):
            assert r[k + suffix] == pytest.approx(want[k]), k + suffix
        np.testing.assert_allclose(r["per_class_iou" + suffix], want["per_class_iou"], rtol=1e-12)
    if floor:  # the floor layers hold scored voxels, so leaving them out changes the scores
        assert r["voxels_above_floor"] < r["voxels"] and r["iou_above_floor"] != r["iou"]
    scored = u[..., floor:] & (t[..., floor:] != 255) & (inv[..., floor:] != 1)
    prec, rec, iou, n = _oracle_occupancy(p[..., floor:], t[..., floor:], scored)
    assert n > 0 and r["unobserved_voxels"] == int(scored.sum())
    assert (r["unobserved_precision"], r["unobserved_recall"], r["unobserved_iou"]) == pytest.approx((prec, rec, iou))


def test_ssc_metrics_without_masks_and_bad_inputs():
    from agrnav.metrics import SSCMetrics

    m = SSCMetrics(20, floor_layers=2)
    m.update(np.ones((2, 2, 4), np.uint8), np.ones((2, 2, 4), np.uint8))
    r = m.compute()
    assert r["unobserved_iou"] is None and r["unobserved_voxels"] == 0 and r["iou_above_floor"] == 1.0
    with pytest.raises(BadArgumentError, match=r"floor_layers: expected an int >= 0, found -1"):
        SSCMetrics(20, floor_layers=-1)
    with pytest.raises(BadArgumentError, match=r"more than floor_layers = 2 z layers .* found shape \(2, 2, 2\)"):
        m.update(np.ones((2, 2, 2), np.uint8), np.ones((2, 2, 2), np.uint8))
    with pytest.raises(BadArgumentError, match=r"unobserved: expected the target's shape \(2, 2, 4\), found \(2, 2\)"):
        m.update(np.ones((2, 2, 4), np.uint8), np.ones((2, 2, 4), np.uint8), unobserved=np.ones((2, 2), bool))
    assert m.compute() == r  # a refused update adds nothing
    with pytest.raises(BadArgumentError, match="floor_layers 2, found 0"):
        m.merge(SSCMetrics(20))


# ----- the range of raw class ids, counts and attributes ---------------------------------------------------
@pytest.mark.parametrize("bad", [256, -1, 511, 1000])
def test_targets_outside_0_to_255_are_refused_not_wrapped(bad):
    """int64 targets of 256 or -1 must not wrap to 0 (a scored empty voxel) or 255 (ignored)."""
    conf = SSCConfusion()
    with pytest.raises(BadArgumentError, match=rf"target: expected classes 0..19 or 255, found \[{bad}\]"):
        conf.update(np.array([0, 1], dtype=np.int64), np.array([bad, 1], dtype=np.int64))
    assert conf.matrix.sum() == 0


@pytest.mark.parametrize("bad", [256, 261, -1, -255])
def test_scored_predictions_outside_0_to_255_are_refused_not_wrapped(bad):
    conf = SSCConfusion()
    with pytest.raises(BadArgumentError, match=rf"pred: expected classes 0..19, found \[{bad}\]"):
        conf.update(np.array([bad, 1], dtype=np.int64), np.array([0, 1], dtype=np.int64))
    assert conf.matrix.sum() == 0
    # where the voxel is not scored (ignore target or invalid), any prediction value goes
    conf.update(np.array([bad, 1, bad], dtype=np.int64), np.array([255, 1, 3], dtype=np.int64),
                invalid=np.array([0, 0, 1]))
    assert conf.matrix.sum() == 1 and conf.matrix[1, 1] == 1


def test_target_255_as_a_wide_dtype_is_the_ignore_label():
    conf = SSCConfusion()
    conf.update(np.array([3, 1, 2], dtype=np.int64), np.array([255, 1, 255], dtype=np.int64))
    assert conf.matrix.sum() == 1 and conf.matrix[1, 1] == 1
    with pytest.raises(BadArgumentError, match=r"target: expected classes 0..19 or 255, found \[20\]"):
        conf.update(np.array([0, 0], dtype=np.int64), np.array([255, 20], dtype=np.int64))


def test_from_matrix_refuses_fractional_counts_and_takes_integral_floats():
    with pytest.raises(BadArgumentError, match="non-integers"):
        SSCConfusion.from_matrix(np.array([[1.5, 0.0], [0.0, 2.0]]))
    conf = SSCConfusion.from_matrix(np.array([[1.0, 0.0], [3.0, 2.0]]))
    assert conf.matrix.dtype == np.int64 and conf.matrix.tolist() == [[1, 0], [3, 2]]


def test_ssc_metrics_exposes_its_class_count():
    from agrnav.metrics import SSCMetrics

    m = SSCMetrics(num_classes=7, floor_layers=1)
    assert m.num_classes == 7 and m.floor_layers == 1 and m.all.num_classes == 7


class _DeviceTensor:
    """Stands in for a tensor on an accelerator: no __array__, only detach().cpu().numpy() reaches the values."""

    def __init__(self, a):
        self._a = np.asarray(a)
        self.shape = self._a.shape

    def detach(self):
        return self

    def cpu(self):
        return _HostTensor(self._a)


class _HostTensor:
    def __init__(self, a):
        self._a = a

    def numpy(self):
        return self._a


def test_device_tensors_are_read_through_detach_cpu_numpy():
    conf = SSCConfusion()
    conf.update(_DeviceTensor([[1, 2], [0, 0]]), _DeviceTensor([[1, 2], [255, 1]]),
                invalid=_DeviceTensor([[False, True], [False, False]]))
    m = conf.matrix
    assert m[1, 1] == 1 and m[0, 1] == 1 and m.sum() == 2


def test_out_of_range_targets_where_not_scored_are_accepted():
    """An invalid voxel is not scored, so its target may hold anything (here 300 and -5 as int64)."""
    conf = SSCConfusion()
    conf.update(np.array([1, 2, 0], dtype=np.int64), np.array([300, 2, -5], dtype=np.int64),
                invalid=np.array([1, 0, 1], dtype=np.uint8))
    assert conf.matrix.sum() == 1 and conf.matrix[2, 2] == 1


@pytest.mark.parametrize("shape", [(3, 2), (3, 1), (4,), (2, 2, 2)])
def test_from_matrix_refuses_a_matrix_that_is_not_square(shape):
    with pytest.raises(BadArgumentError, match="square"):
        SSCConfusion.from_matrix(np.ones(shape, dtype=np.int64))


def test_defaults_of_from_matrix_and_ssc_metrics():
    from agrnav.metrics import ssc_metrics

    conf = SSCConfusion.from_matrix(np.eye(3, dtype=np.int64))
    assert conf.frames == 0 and conf.compute()["frames"] == 0
    r = ssc_metrics(np.eye(3, dtype=np.int64), np.eye(3, dtype=np.int64), np.zeros((2, 2), dtype=np.int64))
    assert r["floor_layers"] == 0 and r["frames"] == 0


def test_merge_returns_the_accumulator_for_chaining():
    from agrnav.metrics import SSCMetrics

    a, b = SSCMetrics(5, floor_layers=1), SSCMetrics(5, floor_layers=1)
    b.update(np.ones((2, 2, 3), np.uint8), np.ones((2, 2, 3), np.uint8))
    assert a.merge(b) is a and a.compute()["voxels"] == 12
    c, d = SSCConfusion(5), SSCConfusion(5)
    assert c.merge(d) is c
