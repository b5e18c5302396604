"""The one inflation rule: brute-force ball oracle, and the map, the planner's view and the
simulator's planning maps agree voxel for voxel on the inflated set."""

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.mapping.inflation import ball_offsets, inflate


def brute_inflate(mask, r_vox):
    out = np.zeros_like(mask)
    occ = np.argwhere(mask)
    for idx in np.argwhere(np.ones_like(mask)):
        if len(occ) and (((occ - idx) ** 2).sum(1) <= r_vox * r_vox + 1e-9).any():
            out[tuple(idx)] = True
    return out


@pytest.mark.parametrize("r_vox", [0.0, 0.5, 1.0, 1.5, 2.0, 3.5, 4.0])
def test_inflate_matches_ball_brute_force(r_vox):
    rng = np.random.default_rng(int(r_vox * 10))
    mask = rng.random((9, 8, 7)) < 0.03
    np.testing.assert_array_equal(inflate(mask, 0.1, r_vox * 0.1), brute_inflate(mask, r_vox))


def test_ball_sizes_at_the_radii_in_use():
    # 0.35 m at 0.1 m: centres within 3.5 voxels (the rounded-up 4-voxel ball would hold 257)
    assert len(ball_offsets(0.35, 0.1)) == 179
    assert len(ball_offsets(0.4, 0.1)) == 257
    assert len(ball_offsets(0.0, 0.1)) == 1
    with pytest.raises(BadArgumentError, match="radius_m"):
        ball_offsets(-0.1, 0.1)
    with pytest.raises(BadArgumentError, match="voxel_m"):
        inflate(np.zeros((2, 2, 2), bool), 0.0, 0.3)


@pytest.mark.parametrize("radius_m", [0.3, 0.35, 0.4])
def test_map_planner_and_episode_agree_on_the_inflated_set(radius_m):
    from agrnav.mapping.occupancy import OccupancyConfig, OccupancyMap
    from agrnav.planning.map_view import PlanningMap
    from agrnav.sim.episode_config import EpisodeConfig
    from agrnav.sim.planning_maps import PlanningMaps

    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (30, 28, 14))
    omap = OccupancyMap(grid, OccupancyConfig(inflation_m=radius_m))
    rng = np.random.default_rng(7)
    for _ in range(8):  # a few hits, each seen often enough to be occupied
        p = rng.uniform([0.5, 0.5, 0.3], [2.5, 2.3, 1.1])
        for _ in range(8):
            omap.integrate(p[None], np.array([p[0], 0.05, p[2]]))
    occ = omap.blocked()
    assert occ.any()
    from_map = omap.inflated()
    from_planner = PlanningMap.from_occupancy(grid, occ, radius_m).occupied_inflated
    sim = PlanningMaps(grid, EpisodeConfig(inflation_m=radius_m))
    sim.refresh(occ)
    np.testing.assert_array_equal(from_map, from_planner)
    np.testing.assert_array_equal(from_map, sim.inflated)
    np.testing.assert_array_equal(from_map, brute_inflate(occ, radius_m / 0.1))
    # the simulator's point check (ball of offsets around each point) says the same
    pts = grid.index_to_world(np.argwhere(np.ones(grid.shape, bool))[::37])
    for p in pts:
        ijk = tuple(grid.world_to_index(p[None])[0])
        assert sim.blocked(p[None], occ) == bool(from_map[ijk])
