"""Label maps: checked against the SemanticKITTI definition written out independently here."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.datasets import labels as L
from agrnav.errors import BadArgumentError

# The benchmark's raw ids with their names, grouped by learning class (docs/facts.md section 3).
EXPECTED_GROUPS = {
    0: [0, 1, 52, 99], 1: [10, 252], 2: [11], 3: [15], 4: [18, 258], 5: [13, 16, 20, 256, 257, 259],
    6: [30, 254], 7: [31, 253], 8: [32, 255], 9: [40, 60], 10: [44], 11: [48], 12: [49], 13: [50],
    14: [51], 15: [70], 16: [71], 17: [72], 18: [80], 19: [81],
}


def test_learning_map_matches_definition():
    expected = {raw: cls for cls, raws in EXPECTED_GROUPS.items() for raw in raws}
    assert L.LEARNING_MAP == expected
    assert len(L.LEARNING_MAP) == 34


def test_inverse_map_is_a_right_inverse():
    assert sorted(L.LEARNING_MAP_INV) == list(range(20))
    for cls, raw in L.LEARNING_MAP_INV.items():
        assert L.LEARNING_MAP[raw] == cls
    # The inverse picks the static (not "moving-") id of each class.
    assert L.LEARNING_MAP_INV[1] == 10 and L.LEARNING_MAP_INV[5] == 20 and L.LEARNING_MAP_INV[9] == 40


def test_class_names():
    assert len(L.CLASS_NAMES) == 20 == L.NUM_CLASSES
    assert L.CLASS_NAMES[0] == "empty" and L.CLASS_NAMES[9] == "road" and L.CLASS_NAMES[19] == "traffic-sign"
    assert L.CLASS_NAMES[13] == "building" and L.CLASS_NAMES[15] == "vegetation"


def test_completion_lut_every_entry():
    lut = L.completion_lut()
    assert lut.shape == (65536,) and lut.dtype == np.uint8
    for raw in range(65536):
        cls = L.LEARNING_MAP.get(raw)
        if raw == 0:
            want = 0
        elif cls is None or cls == 0:
            want = 255
        else:
            want = cls
        assert lut[raw] == want, raw


def test_luts_are_read_only():
    with pytest.raises(ValueError):
        L.completion_lut()[0] = 7
    with pytest.raises(ValueError):
        L.learning_lut()[0] = 7
    with pytest.raises(ValueError):
        L.CLASS_FREQUENCIES[0] = 1.0


def test_learning_lut_keeps_unscored_zero_classes():
    lut = L.learning_lut()
    assert lut[1] == 0 and lut[52] == 0 and lut[99] == 0 and lut[0] == 0
    assert lut[2] == 255 and lut[65535] == 255


@settings(deadline=None)  # the first example may load the compiled look-up kernel
@given(st.lists(st.integers(0, 19), min_size=1, max_size=50))
def test_learning_raw_round_trip(classes):
    c = np.array(classes, dtype=np.uint8)
    raw = L.learning_to_raw(c)
    assert raw.dtype == np.uint16
    np.testing.assert_array_equal(L.raw_to_learning(raw), c)
    # Completion keeps class 0 only because LEARNING_MAP_INV[0] is raw 0.
    np.testing.assert_array_equal(L.raw_to_completion(raw), c)


def test_unknown_raw_ids():
    raw = np.array([[0, 2, 10], [65535, 2, 99]], dtype=np.uint16)
    np.testing.assert_array_equal(L.unknown_raw_ids(raw), [2, 65535])
    np.testing.assert_array_equal(L.raw_to_completion(raw), [[0, 255, 1], [255, 255, 255]])
    with pytest.raises(BadArgumentError, match=r"unknown ids \[2, 65535\]"):
        L.raw_to_completion(raw, strict=True)
    with pytest.raises(BadArgumentError, match="unknown ids"):
        L.raw_to_learning(raw)
    np.testing.assert_array_equal(L.raw_to_learning(raw, strict=False), [[0, 255, 1], [255, 255, 0]])


def test_bad_values_rejected():
    with pytest.raises(BadArgumentError, match=r"found \[20, 255\]"):
        L.learning_to_raw(np.array([3, 20, 255]))
    with pytest.raises(BadArgumentError, match="dtype float"):
        L.learning_to_raw(np.array([1.0]))
    with pytest.raises(BadArgumentError, match="65535"):
        L.raw_to_completion(np.array([70000]))
    with pytest.raises(BadArgumentError, match="dtype"):
        L.raw_to_completion(np.array([1.5]))


def test_inputs_not_mutated():
    raw = np.array([0, 1, 10, 5], dtype=np.uint16)
    before = raw.copy()
    L.raw_to_completion(raw)
    L.raw_to_learning(raw, strict=False)
    np.testing.assert_array_equal(raw, before)


def test_class_frequencies_and_weights():
    f = L.CLASS_FREQUENCIES
    assert f.shape == (20,)
    assert f[0] == pytest.approx(5.41773033e9) and f[15] == pytest.approx(1.58442623e8)
    assert f[19] == pytest.approx(3.34146e5)
    w = L.class_weights()
    np.testing.assert_allclose(w, 1.0 / np.log(f + 0.001))
    # Rarer classes weigh more; empty space (by far the most frequent) weighs least.
    assert np.argmin(w) == 0 and np.argmax(w) == np.argmin(f)
    assert w[0] == pytest.approx(1 / np.log(5.41773033e9 + 0.001))
    with pytest.raises(BadArgumentError, match="0.999"):
        L.class_weights([10.0, 0.5])


def test_compiled_lookup_equals_numpy_indexing():
    every = np.arange(65536, dtype=np.uint16).reshape(256, 16, 16)
    np.testing.assert_array_equal(L.raw_to_completion(every), L.completion_lut()[every.astype(np.intp)])
    np.testing.assert_array_equal(L.raw_to_learning(every, strict=False), L.learning_lut()[every.astype(np.intp)])
    ro = every[:, ::-1].copy()
    ro.setflags(write=False)  # read-only and (below) non-contiguous inputs take the same path
    np.testing.assert_array_equal(L.raw_to_completion(ro), L.completion_lut()[ro.astype(np.intp)])
    view = every[:, ::2]
    np.testing.assert_array_equal(L.raw_to_completion(view), L.completion_lut()[view.astype(np.intp)])
    np.testing.assert_array_equal(L.raw_to_completion(every.astype(np.int32)), L.raw_to_completion(every))
    want = np.array([r for r in range(65536) if r not in L.LEARNING_MAP])
    np.testing.assert_array_equal(L.unknown_raw_ids(every), want)
    np.testing.assert_array_equal(L.unknown_raw_ids(np.array([-3, 70000, 10, 2])), [-3, 2, 70000])
