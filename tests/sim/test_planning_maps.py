"""Predicted voxels with their own (smaller) margin: the incremental planning maps against a
brute-force oracle, and the point check against the maps."""

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.mapping.inflation import inflate
from agrnav.sim.episode_config import EpisodeConfig
from agrnav.sim.planning_maps import PlanningMaps


@pytest.mark.parametrize("clearance", ["capsule", "ball"])
@pytest.mark.parametrize("margin_m", [0.0, 0.2, 0.3])
def test_predicted_voxels_get_their_own_margin(margin_m, clearance):
    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (40, 36, 12))
    cfg = EpisodeConfig(inflation_m=0.4, prediction_inflation_m=margin_m, local_box_half_m=1.5,
                        body_clearance=clearance)
    rise, walls = cfg.body_rise_m, cfg.map_walls
    maps = PlanningMaps(grid, cfg)
    rng = np.random.default_rng(11)
    observed = np.zeros(grid.shape, bool)
    predicted = np.zeros(grid.shape, bool)
    for k in range(6):
        lo = rng.integers(0, [30, 26, 6])
        observed = observed.copy()
        predicted = predicted.copy()
        observed[lo[0]:lo[0] + 6, lo[1]:lo[1] + 6, lo[2]:lo[2] + 4] ^= rng.random((6, 6, 4)) < 0.15
        lo = rng.integers(0, [30, 26, 6])
        predicted[lo[0]:lo[0] + 6, lo[1]:lo[1] + 6, lo[2]:lo[2] + 4] ^= rng.random((6, 6, 4)) < 0.15
        combined = observed | predicted
        maps.refresh(combined, None if k % 2 == 0 else (2.0, 1.8, 0.0), observed)
        if k % 2 == 1:
            maps.refresh(combined, None, observed)  # settle changes outside the local box
        want = inflate(observed, 0.1, 0.4, rise, walls) | inflate(combined, 0.1, margin_m, rise)
        np.testing.assert_array_equal(maps.inflated, want)
        for p in rng.uniform([0, 0, 0], [4.0, 3.6, 1.2], size=(40, 3)):
            ijk = tuple(grid.world_to_index(p[None])[0])
            assert maps.blocked(p[None], combined, observed) == bool(want[ijk])
    # a predicted voxel alone blocks less than an observed one at the same place
    only_pred = np.zeros(grid.shape, bool)
    only_pred[20, 18, 5] = True
    fresh = PlanningMaps(grid, cfg)
    fresh.refresh(only_pred, None, np.zeros(grid.shape, bool))
    full = PlanningMaps(grid, EpisodeConfig(inflation_m=0.4))
    full.refresh(only_pred)
    assert fresh.inflated.sum() < full.inflated.sum()


def test_prediction_margin_above_the_inflation_is_refused():
    with pytest.raises(BadArgumentError, match="prediction_inflation_m"):
        EpisodeConfig(inflation_m=0.4, prediction_inflation_m=0.5)
    with pytest.raises(BadArgumentError, match="prediction_inflation_m"):
        EpisodeConfig(prediction_inflation_m=-0.1)


def test_a_map_that_cannot_fit_in_memory_is_refused_up_front():
    from agrnav.sim.episode_config import MAP_BYTES_PER_VOXEL, map_grid
    from agrnav.world.world import World

    world = World("huge", 0, (-150.0, -150.0, 0.0), (150.0, 150.0, 5.0), (), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    # 300 x 300 x 3 m at 0.1 m = 2.7e8 voxels (about 16 GiB): refused with 8 GiB, taken with 64 GiB
    with pytest.raises(BadArgumentError, match=r"'huge'.*2\.7e\+08 voxels.*map_voxel_m"):
        map_grid(world, EpisodeConfig(), memory_bytes=8 * 2**30)
    assert 2.7e8 * MAP_BYTES_PER_VOXEL < 64 * 2**30
    assert map_grid(world, EpisodeConfig(), memory_bytes=64 * 2**30).shape == (3000, 3000, 30)
    coarse = EpisodeConfig(map_voxel_m=0.5, window_voxel_m=0.5)
    assert map_grid(world, coarse, memory_bytes=8 * 2**30).shape == (600, 600, 6)


def test_apply_with_expiry_drops_predictions_no_later_call_renewed():
    from agrnav.grid import GridSpec
    from agrnav.mapping.occupancy import OccupancyMap
    from agrnav.sim.perception_step import WindowPrediction, window_grid
    from agrnav.sim.planning_maps import PredictionState

    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (120, 40, 20))
    omap = OccupancyMap(grid)
    state = PredictionState(grid, "query", robot_radius_m=0.0)

    def prediction(cx):
        w = window_grid(grid, (cx, 2.0), 0.2, (16, 16, 8), -0.2)
        occ = np.zeros(w.shape, bool)
        occ[8, 8, 3] = True  # one obstacle at the window's centre column
        return WindowPrediction(w, occ, np.where(occ, 5, 0).astype(np.uint8), occ, 0.0, 0.0)

    far = np.array([100.0, 100.0, 0.0])  # keep the robot-radius rule out of the way
    state.apply(prediction(2.0), omap, far)
    for _ in range(3):  # three empty frames: the map's frame counter moves on
        omap.integrate(np.array([[11.5, 3.5, 1.0]]), np.array([11.0, 3.5, 1.0]))
    state.apply(prediction(9.0), omap, far, expire_frames=None)
    assert state.predicted.sum() == 2 * 8  # both obstacles (2 x 2 x 2 map voxels each)
    state.apply(prediction(9.0), omap, far, expire_frames=2)  # the first one is 3 frames old: gone
    assert state.predicted.sum() == 8 and state.predicted[80:100].any() and not state.predicted[:40].any()


@pytest.mark.parametrize("clearance", ["capsule", "ball"])
def test_soft_cost_layer_against_brute_force(clearance):
    """Predictions as a cost: the rate on exactly the voxels within the prediction margin of a predicted
    voxel inside the local box, minus those the observed map blocks; cleared where the box moved away."""
    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (60, 50, 12))
    cfg = EpisodeConfig(inflation_m=0.4, prediction_inflation_m=0.2, local_box_half_m=1.5, body_clearance=clearance,
                        prediction_cost_per_s=25.0)
    maps = PlanningMaps(grid, cfg)
    rng = np.random.default_rng(5)
    observed = np.zeros(grid.shape, bool)
    observed[20:24, 20:30, 0:6] = True
    predicted = (rng.random(grid.shape) < 0.01) & ~observed
    for center in ((2.0, 2.5, 0.0), (4.5, 2.5, 0.0), None):
        maps.refresh(observed, center)
        soft = maps.soft_cost(predicted, center).copy()
        lo, hi = maps.local_box(center)
        inside = np.zeros(grid.shape, bool)
        inside[tuple(slice(a, b) for a, b in zip(lo, hi))] = True
        want = inflate(predicted & inside, 0.1, 0.2, cfg.body_rise_m) & ~maps.inflated
        np.testing.assert_array_equal(soft > 0, want)
        assert set(np.unique(soft)) <= {0.0, 25.0}
        assert want.any() and not (want & maps.inflated).any()


def test_prediction_cost_must_be_positive_and_finite():
    for bad in (0.0, -1.0, float("inf"), True):
        with pytest.raises(BadArgumentError, match="prediction_cost_per_s"):
            EpisodeConfig(prediction_cost_per_s=bad)
    assert not EpisodeConfig(prediction_cost_per_s=10.0).fallback_active
    assert EpisodeConfig().fallback_active


def test_the_refreshed_box_follows_the_planners_horizon():
    """local_box_half_m null = the planner's receding horizon + 1 m: with a 6 m box and our 10 m horizon an
    obstacle 9 m ahead stayed out of the search's map until the robot was within 6 m of it."""
    from dataclasses import replace

    from agrnav.paper import PARENT_HORIZON_M
    from agrnav.planning.planner import Planner, PlannerConfig
    from agrnav.sim.methods import make_method
    from agrnav.sim.planning_maps import LOCAL_BOX_BEYOND_HORIZON_M, with_local_box

    cfg = EpisodeConfig()
    assert cfg.local_box_half_m is None
    for name in ("agrnav_nopred", "zhang", "fan"):
        planner = make_method(name).planner
        assert with_local_box(cfg, planner).local_box_half_m == planner.horizon_m + LOCAL_BOX_BEYOND_HORIZON_M
    assert with_local_box(cfg, make_method("zhang").planner).local_box_half_m == PARENT_HORIZON_M + 1.0
    base = PlannerConfig()
    long = Planner(replace(base, search=replace(base.search, horizon_m=17.0)))
    assert with_local_box(cfg, long).local_box_half_m == 18.0
    assert with_local_box(cfg, object()).local_box_half_m == PARENT_HORIZON_M + 1.0  # a planner without a horizon
    assert with_local_box(EpisodeConfig(local_box_half_m=2.5), long).local_box_half_m == 2.5  # as set
    with pytest.raises(BadArgumentError, match="local_box_half_m"):
        EpisodeConfig(local_box_half_m=0.0)
    # An obstacle 9 m from the robot reaches the inflated map with the 11 m box, not with a 6 m one.
    grid = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 30))
    far = np.zeros(grid.shape, bool)
    far[189, 100, 0:5] = True  # x = 8.95 m, the robot at x = 0
    robot = (0.0, 0.0, 0.0)
    for half, seen in ((6.0, False), (11.0, True)):
        maps = PlanningMaps(grid, with_local_box(EpisodeConfig(local_box_half_m=half), long))
        maps.refresh(far, robot)
        assert bool(maps.inflated[189, 100, 2]) == seen
    maps = PlanningMaps(grid, with_local_box(cfg, make_method("agrnav_nopred").planner))
    maps.refresh(far, robot)
    assert maps.inflated[189, 100, 2]
