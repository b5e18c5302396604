"""Semantic speed compensation: the whole class table, the vehicle limit, segment caps and bad inputs."""

import math

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.planning.speed_compensation import (
    DEFAULT_CLASS_GAINS,
    NOMINAL_GROUND_SPEED_MPS,
    OTHER_GROUND,
    PARKING,
    ROAD,
    SIDEWALK,
    TERRAIN,
    UNKNOWN,
    VEGETATION,
    SpeedCompensationConfig,
    ground_speed_cap,
    nominal_ground_speed,
    segment_max_speed,
)


def test_class_ids_and_default_gains_are_the_documented_table():
    assert (ROAD, PARKING, SIDEWALK, OTHER_GROUND, VEGETATION, TERRAIN, UNKNOWN) == (9, 10, 11, 12, 15, 17, 255)
    assert DEFAULT_CLASS_GAINS == {9: 1.7, 10: 1.45, 11: 1.3, 12: 1.3}
    assert NOMINAL_GROUND_SPEED_MPS == 2.5
    cfg = SpeedCompensationConfig()
    assert cfg.nominal_mps == 2.5 and cfg.class_gains == DEFAULT_CLASS_GAINS
    # the default nominal speed shows where the vehicle limit is higher
    assert nominal_ground_speed(4.0) == 2.5
    assert nominal_ground_speed(2.0) == 2.0


@pytest.mark.parametrize("limit", [2.5, 10.0])
def test_every_class_id_of_the_table(limit):
    """All 256 ids from a nominal 1.5 m/s: the four passable classes gain, every other id drives at nominal."""
    cfg = SpeedCompensationConfig(nominal_mps=1.5)
    want = np.full(256, 1.5)
    want[9], want[10], want[11], want[12] = 1.5 * 1.7, 1.5 * 1.45, 1.5 * 1.3, 1.5 * 1.3
    want = np.minimum(want, limit)
    lut = cfg.lut(limit)
    assert lut.shape == (256,)
    np.testing.assert_allclose(lut, want, rtol=1e-15)
    cap = ground_speed_cap(np.arange(256, dtype=np.uint8).reshape(16, 16), limit, cfg)
    np.testing.assert_allclose(cap.reshape(-1), want, rtol=1e-15)
    for c in (0, TERRAIN, VEGETATION, UNKNOWN, 1, 13, 254):
        assert lut[c] == 1.5
    assert lut[ROAD] == (2.5 if limit == 2.5 else pytest.approx(2.55))


def test_own_gains_and_a_wide_class_dtype():
    cfg = SpeedCompensationConfig(nominal_mps=1.0, class_gains={0: 1.2, 255: 2.0, 17: 1.0})
    gc = np.array([[0, 255], [17, 9]], dtype=np.int64)
    cap = ground_speed_cap(gc, 3.0, cfg)
    assert cap.tolist() == [[1.2, 2.0], [1.0, 1.0]]  # road has no gain in this table
    assert cap.dtype == np.float64 and cap.shape == (2, 2)


def test_segment_cap_is_the_slowest_cell_under_the_samples():
    # 0.5 m cells from (-1, -1): cell (i, j) covers x in [-1 + 0.5 i, -0.5 + 0.5 i)
    g = GridSpec((-1.0, -1.0, 0.0), 0.5, (4, 4, 1))
    gc = np.full((4, 4), ROAD, dtype=np.uint8)
    gc[2, 1] = SIDEWALK
    gc[3, 3] = TERRAIN
    cfg = SpeedCompensationConfig(nominal_mps=1.0)
    assert segment_max_speed(gc, g, [[-0.9, -0.9]], 5.0, cfg) == pytest.approx(1.7)  # one sample
    assert segment_max_speed(gc, g, [[-0.9, -0.9], [0.1, -0.4]], 5.0, cfg) == pytest.approx(1.3)
    assert segment_max_speed(gc, g, [[0.1, 0.1], [0.9, 0.9]], 5.0, cfg) == pytest.approx(1.0)
    # samples past the grid take the nearest edge cell
    assert segment_max_speed(gc, g, [[5.0, 5.0]], 5.0, cfg) == pytest.approx(1.0)
    assert segment_max_speed(gc, g, [[-5.0, -5.0]], 5.0, cfg) == pytest.approx(1.7)
    # no samples or no semantics: the nominal speed within the limit
    assert segment_max_speed(gc, g, np.zeros((0, 2)), 5.0, cfg) == 1.0
    assert segment_max_speed(None, g, [[0.1, 0.1]], 0.8, cfg) == 0.8
    # the vehicle limit bounds the cap
    assert segment_max_speed(gc, g, [[-0.9, -0.9]], 1.5, cfg) == 1.5


@pytest.mark.parametrize("limit", [0.0, -1.0, math.nan, math.inf, "2.5", None])
def test_a_bad_vehicle_limit_is_refused_everywhere(limit):
    gc = np.zeros((2, 2), dtype=np.uint8)
    g = GridSpec((0.0, 0.0, 0.0), 1.0, (2, 2, 1))
    for call in (lambda: ground_speed_cap(gc, limit), lambda: nominal_ground_speed(limit),
                 lambda: segment_max_speed(gc, g, [[0.5, 0.5]], limit)):
        with pytest.raises(BadArgumentError, match="vehicle_max_mps"):
            call()


def test_a_class_grid_that_is_not_2d_is_refused():
    with pytest.raises(BadArgumentError, match="ground_class"):
        ground_speed_cap(np.zeros((2, 2, 2), dtype=np.uint8), 2.5)


@pytest.mark.parametrize("gains", [{256: 1.2}, {-1: 1.2}, {9: 0.99}, {9: math.nan}, {9: math.inf}, {9: "2"}])
def test_bad_class_gains_are_refused(gains):
    with pytest.raises(BadArgumentError, match="class_gains"):
        SpeedCompensationConfig(class_gains=gains)


@pytest.mark.parametrize("nominal", [0.0, -1.0, math.nan, math.inf, "1.5"])
def test_bad_nominal_speed_is_refused(nominal):
    with pytest.raises(BadArgumentError, match="nominal_mps"):
        SpeedCompensationConfig(nominal_mps=nominal)


def test_edge_classes_and_gains_are_accepted():
    cfg = SpeedCompensationConfig(nominal_mps=1.0, class_gains={0: 1.0, 255: 1.5})
    assert cfg.lut(9.0)[[0, 255]].tolist() == [1.0, 1.5]
