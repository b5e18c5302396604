"""Query-based and merge prediction updates: identical layers, and each update rule on its own."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.grid import GridSpec
from agrnav.mapping.occupancy import OccupancyMap
from agrnav.mapping.prediction_update import (
    PredictionLayer,
    PredictionUpdateConfig,
    combined_ground_class,
    combined_occupancy,
    merge_update,
    query_update,
)

MAP = GridSpec((-1.0, -0.8, 0.0), 0.1, (30, 26, 12))


def random_map(rng, grid=MAP) -> OccupancyMap:
    """An OccupancyMap in an arbitrary state (occupied, free this frame, free earlier, unknown)."""
    m = OccupancyMap(grid)
    cfg = m.cfg
    n = grid.shape
    m._frame = 5
    m._known[...] = rng.random(n) < 0.6
    m._log_odds[...] = np.where(m._known, rng.uniform(cfg.l_min, cfg.l_max, n), cfg.l_prior).astype(np.float32)
    m._free_stamp[...] = np.where(m._known & (rng.random(n) < 0.5), rng.integers(1, 6, n), 0)
    return m


def assert_same(a: PredictionLayer, b: PredictionLayer):
    np.testing.assert_array_equal(a.occupied, b.occupied)
    np.testing.assert_array_equal(a.classes, b.classes)
    np.testing.assert_array_equal(a.ground_class, b.ground_class)
    np.testing.assert_array_equal(a.stamp[a.occupied], b.stamp[b.occupied])
    assert a.num_predicted == b.num_predicted
    np.testing.assert_array_equal(a._col_count, a.occupied.sum(axis=2))
    np.testing.assert_array_equal(b._col_count, b.occupied.sum(axis=2))


window = st.builds(
    lambda v, ox, oy, oz, sx, sy, sz: GridSpec((ox, oy, oz), v, (sx, sy, sz)),
    st.sampled_from([0.1, 0.2, 0.15, 0.3, 0.07]),
    st.floats(-2.0, 1.5), st.floats(-2.0, 1.5), st.floats(-0.5, 1.0),
    st.integers(1, 14), st.integers(1, 14), st.integers(1, 8))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), windows=st.lists(window, min_size=1, max_size=3),
       respect=st.booleans(), radius=st.sampled_from([0.0, 0.25, 0.6]), with_cls=st.booleans())
def test_query_equals_merge(seed, windows, respect, radius, with_cls):
    rng = np.random.default_rng(seed)
    m = random_map(rng) if seed % 5 else OccupancyMap(MAP)  # also a map that saw no frame yet
    cfg = PredictionUpdateConfig(respect_observed_free=respect, robot_radius_m=radius,
                                 ground_z_m=float(rng.uniform(-0.3, 0.5)))
    la, lb, lc = PredictionLayer(MAP), PredictionLayer(MAP), PredictionLayer(MAP)
    for n, w in enumerate(windows):
        occ = rng.random(w.shape) < 0.4
        cls = rng.integers(0, 20, w.shape).astype(np.uint8) if with_cls else None
        robot = rng.uniform(MAP.origin, MAP.max_m)
        ra = query_update(m, la, w, occ, cls, robot, cfg)
        rb = merge_update(m, lb, w, occ, cls, robot, cfg)
        assert ra == rb
        assert_same(la, lb)
        (merge_update if n % 2 else query_update)(m, lc, w, occ, cls, robot, cfg)  # the two mixed
        assert_same(la, lc)
        np.testing.assert_array_equal(combined_occupancy(m, la), combined_occupancy(m, lb))
        m._frame += 1  # the next window comes a frame later


@settings(max_examples=40, deadline=None)
@given(w=window, seed=st.integers(0, 2**31 - 1))
def test_map_voxel_takes_window_voxel_of_its_centre(w, seed):
    m = OccupancyMap(MAP)  # all unknown: every voxel may take a prediction
    rng = np.random.default_rng(seed)
    occ = rng.random(w.shape) < 0.5
    cls = rng.integers(1, 20, w.shape).astype(np.uint8)
    layer = PredictionLayer(MAP)
    cfg = PredictionUpdateConfig(robot_radius_m=0.0)
    query_update(m, layer, w, occ, cls, np.array([50.0, 50.0, 50.0]), cfg)
    widx = w.world_to_index(MAP.centers_m())  # oracle: GridSpec on every centre
    inside = w.contains_index(widx)
    exp_occ = np.zeros(MAP.shape, bool)
    exp_cls = np.full(MAP.shape, 255, np.uint8)
    wi = widx[inside]
    exp_occ[inside] = occ[wi[:, 0], wi[:, 1], wi[:, 2]]
    exp_cls[inside & exp_occ] = cls[tuple(widx[inside & exp_occ].T)]
    np.testing.assert_array_equal(layer.occupied, exp_occ)
    np.testing.assert_array_equal(layer.classes, exp_cls)


def test_aligned_window_fills_2x2x2_blocks():
    m = OccupancyMap(MAP)
    w = GridSpec((-1.0, -0.8, 0.0), 0.2, (3, 3, 2))
    occ = np.zeros(w.shape, bool)
    occ[1, 2, 1] = True
    layer = PredictionLayer(MAP)
    rep = query_update(m, layer, w, occ, None, np.array([9.0, 9.0, 9.0]))
    assert rep.n_set == 8 and rep.n_window_occupied == 1
    assert layer.occupied[2:4, 4:6, 2:4].all() and layer.occupied.sum() == 8
    assert np.all(layer.classes == 255)  # no semantics given: occupied, class unknown


def test_prediction_replaced_inside_window_only():
    m = OccupancyMap(MAP)
    far = np.array([50.0, 50.0, 50.0])
    layer = PredictionLayer(MAP)
    big = GridSpec(MAP.origin_m, 0.1, MAP.shape)
    query_update(m, layer, big, np.ones(MAP.shape, bool), None, far)
    assert layer.occupied.all()
    small = GridSpec((0.0, 0.0, 0.0), 0.2, (3, 3, 3))
    rep = query_update(m, layer, small, np.zeros(small.shape, bool), None, far)
    box = tuple(slice(a, a + 6) for a in (10, 8, 0))
    assert not layer.occupied[box].any()
    assert rep.n_replaced == 216 and layer.occupied.sum() == MAP.num_voxels - 216


def test_observed_occupied_and_observed_free_and_robot_are_respected():
    m = OccupancyMap(MAP)
    eye = np.array([-0.95, 0.45, 0.55])
    wall = np.array([[1.05, 0.45, 0.55]])
    for _ in range(6):
        m.integrate(wall, eye)  # the wall voxel becomes occupied; the ray's voxels are free this frame
    occ_ijk = tuple(MAP.world_to_index(wall[0]))
    free_ijk = tuple(MAP.world_to_index([0.05, 0.45, 0.55]))
    assert m.occupied()[occ_ijk] and m.free_observed_last_frame()[free_ijk]
    w = GridSpec(MAP.origin_m, 0.1, MAP.shape)
    robot = np.array([-0.5, -0.5, 0.3])
    cfg = PredictionUpdateConfig(robot_radius_m=0.25)
    layer = PredictionLayer(MAP)
    query_update(m, layer, w, np.ones(w.shape, bool), None, robot, cfg)
    assert not layer.occupied[occ_ijk]  # observed occupied does not query...
    assert combined_occupancy(m, layer)[occ_ijk]  # ...and is occupied anyway
    assert not layer.occupied[free_ijk]
    d = np.linalg.norm(MAP.centers_m() - robot, axis=-1)
    assert not layer.occupied[d <= 0.25].any()
    assert layer.occupied[(d > 0.25) & ~m.known()].all()
    lenient = PredictionLayer(MAP)
    query_update(m, lenient, w, np.ones(w.shape, bool), None, robot,
                 PredictionUpdateConfig(respect_observed_free=False, robot_radius_m=0.25))
    assert lenient.occupied[free_ijk] and not lenient.occupied[occ_ijk]


def test_later_observation_wins():
    m = OccupancyMap(MAP)
    eye = np.array([-0.95, 0.45, 0.55])
    target = np.array([[1.05, 0.45, 0.55]])
    m.integrate(target, eye)
    layer = PredictionLayer(MAP)
    w = GridSpec(MAP.origin_m, 0.1, MAP.shape)
    pred = np.zeros(w.shape, bool)
    probe = tuple(MAP.world_to_index([1.45, 0.45, 0.55]))  # unknown now, behind the target
    pred[probe] = True
    query_update(m, layer, w, pred, None, np.array([9.0, 9.0, 9.0]))
    assert combined_occupancy(m, layer)[probe]
    m.integrate(np.array([[1.95, 0.45, 0.55]]), eye)  # a later ray passes through the probe
    assert layer.occupied[probe]  # the layer keeps its prediction, apart from the map...
    assert not combined_occupancy(m, layer)[probe]  # ...but the later observation wins
    # A newer prediction written after that observation counts again.
    query_update(m, layer, w, pred, None, np.array([9.0, 9.0, 9.0]),
                 PredictionUpdateConfig(respect_observed_free=False))
    assert combined_occupancy(m, layer)[probe]


def test_nan_prediction_raises_and_changes_nothing():
    rng = np.random.default_rng(8)
    m = random_map(rng)
    w = GridSpec((-0.5, -0.5, 0.0), 0.2, (6, 6, 4))
    layer = PredictionLayer(MAP)
    query_update(m, layer, w, rng.random(w.shape) < 0.5, None, np.zeros(3))
    before = (layer.occupied.copy(), layer.classes.copy(), layer.ground_class.copy(), m.log_odds.copy())
    for bad in (np.nan, np.inf, -np.inf):
        p = rng.random(w.shape)
        p[2, 3, 1] = bad
        for fn in (query_update, merge_update):
            with pytest.raises(BadArgumentError, match="pred_occ: expected finite"):
                fn(m, layer, w, p, None, np.zeros(3))
            cls = np.zeros(w.shape)
            cls[0, 0, 0] = bad
            with pytest.raises(BadArgumentError, match="pred_cls"):
                fn(m, layer, w, np.zeros(w.shape, bool), cls, np.zeros(3))
            with pytest.raises(BadArgumentError, match="robot_pos_m"):
                fn(m, layer, w, np.zeros(w.shape, bool), None, np.array([0.0, bad, 0.0]))
    after = (layer.occupied, layer.classes, layer.ground_class, m.log_odds)
    for a, b in zip(before, after):
        np.testing.assert_array_equal(a, b)


def test_float_probabilities_thresholded():
    m = OccupancyMap(MAP)
    w = GridSpec(MAP.origin_m, 0.1, MAP.shape)
    p = np.full(w.shape, 0.2)
    p[5, 5, 5] = 0.7
    layer = PredictionLayer(MAP)
    query_update(m, layer, w, p, None, np.array([9.0, 9.0, 9.0]))
    assert layer.occupied.sum() == 1 and layer.occupied[5, 5, 5]


def test_bad_arguments():
    m = OccupancyMap(MAP)
    w = GridSpec((0, 0, 0), 0.2, (4, 4, 4))
    layer = PredictionLayer(MAP)
    with pytest.raises(BadArgumentError, match="pred_occ: expected the window's shape"):
        query_update(m, layer, w, np.zeros((4, 4, 3), bool), None, np.zeros(3))
    with pytest.raises(BadArgumentError, match="pred_cls: expected the window's shape"):
        query_update(m, layer, w, np.zeros((4, 4, 4), bool), np.zeros((4, 4), np.uint8), np.zeros(3))
    with pytest.raises(BadArgumentError, match="pred_cls: expected classes in 0..255"):
        query_update(m, layer, w, np.zeros((4, 4, 4), bool), np.full((4, 4, 4), 300), np.zeros(3))
    with pytest.raises(BadArgumentError, match="robot_pos_m"):
        query_update(m, layer, w, np.zeros((4, 4, 4), bool), None, None)
    with pytest.raises(BadArgumentError, match="layer.grid"):
        query_update(m, PredictionLayer(GridSpec((0, 0, 0), 0.1, (3, 3, 3))), w, np.zeros((4, 4, 4), bool),
                     None, np.zeros(3))
    with pytest.raises(BadConfigError):
        PredictionUpdateConfig(robot_radius_m=-1.0)


def test_ground_class_from_window_floor_layer():
    m = OccupancyMap(MAP)
    # The simulator's window shape in small: layer 0 spans -0.2..0 m, below the map.
    w = GridSpec((-1.0, -0.8, -0.2), 0.2, (4, 4, 3))
    occ = np.zeros(w.shape, bool)
    cls = np.zeros(w.shape, np.uint8)
    occ[:, :, 0] = True
    cls[:, :, 0] = 9  # road
    cls[1, 2, 0] = 17  # terrain
    occ[3, 3, 0] = False
    layer = PredictionLayer(MAP)
    query_update(m, layer, w, occ, cls, np.array([9.0, 9.0, 9.0]))
    g = layer.ground_class
    assert g[2, 4] == g[3, 5] == 17 and g[0, 0] == 9 and g[6, 6] == 255 and g[7, 7] == 255
    assert g[8, 0] == 255  # outside the window's columns
    assert not layer.occupied.any()  # the floor layer lies below the map
    obs = OccupancyMap(MAP)
    obs.integrate(np.array([[-0.95, -0.75, 0.0]]), np.array([-0.5, -0.5, 1.0]), classes=np.array([11]))
    cg = combined_ground_class(obs, layer)
    assert cg[0, 0] == 11 and cg[2, 4] == 17  # the observation wins where it exists


def test_combined_applies_unknown_policy():
    from agrnav.mapping.occupancy import OccupancyConfig
    m = OccupancyMap(MAP, OccupancyConfig(unknown_is_free=False))
    assert combined_occupancy(m, PredictionLayer(MAP)).all()


def test_expire_drops_only_predictions_older_than_the_frame():
    from agrnav.grid import GridSpec
    from agrnav.mapping.prediction_update import NO_CLASS, PredictionLayer

    g = GridSpec((0.0, 0.0, 0.0), 0.1, (6, 5, 4))
    layer = PredictionLayer(g)
    rng = np.random.default_rng(3)
    occ = rng.random(g.shape) < 0.4
    layer.write_all(occ, np.full(g.shape, 9, np.uint8), np.full(g.shape[:2], 7, np.uint8), frame=3)
    newer = occ & (rng.random(g.shape) < 0.5)
    layer._stamp[newer] = 8  # as if a later call had renewed these
    assert layer.expire(3) == 0  # nothing is older than frame 3
    n = layer.expire(5)
    assert n == int((occ & ~newer).sum())
    assert np.array_equal(layer.occupied, newer)
    assert (layer.classes[~newer] == NO_CLASS).all() and (layer.classes[newer] == 9).all()
    assert np.array_equal(layer._col_count, newer.sum(axis=2))  # the per-column counts stay exact
    assert (layer.ground_class == 7).all()


def test_expiry_setting_is_checked():
    from agrnav.errors import BadArgumentError
    from agrnav.sim.episode_config import EpisodeConfig

    for bad in (0.0, -1.0, float("inf"), True):
        with pytest.raises(BadArgumentError, match="prediction_expiry_s"):
            EpisodeConfig(prediction_expiry_s=bad)
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(BadArgumentError, match="prediction_min_confidence"):
            EpisodeConfig(prediction_min_confidence=bad)
    assert EpisodeConfig(prediction_expiry_s=2.0, prediction_min_confidence=0.7).prediction_expiry_s == 2.0
