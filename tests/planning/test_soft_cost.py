"""Soft costs in the kinodynamic search (PlanningMap.soft_cost; predictions as a cost instead of a wall):
the integral over a shot against its analytic value, paths that avoid a costly block when a detour is
cheaper and cross it when it is the only way, and bad grids refused."""

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.planning import search_kernel as kernel
from agrnav.planning.kinodynamic import SearchConfig, SearchStatus, search
from agrnav.planning.map_view import PlanningMap

GRID = GridSpec((-5.0, -5.0, 0.0), 0.1, (100, 100, 30))
CFG = SearchConfig(time_budget_s=10.0, horizon_m=50.0)
START, GOAL = np.array([-4.0, 0.0, 0.0]), np.array([4.0, 0.0, 0.0])


def _path_points(res, step_s=0.01):
    pts = []
    for e in res.edges:
        s = np.arange(0.0, e.duration_s + 1e-12, step_s)
        pts.append(e.sample(s)[0])
    return np.concatenate(pts)


def _in(mask, pts):
    ijk = GRID.world_to_index(pts)
    return mask[tuple(ijk.T)]


SHOT = kernel.cubic_coeffs(np.array([-3.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0]),
                           np.zeros(3), 6.0)


def _shot(soft, n_check=40):
    occ = np.zeros(GRID.shape, dtype=np.bool_)
    return kernel._check_shot(SHOT, 6.0, occ, np.asarray(GRID.origin_m), 10.0, 2.5, 2.0, n_check, 0.1, 100.0, 0.3,
                              np.zeros((1, 1)), False, soft, True)


def test_a_shot_pays_the_soft_rate_times_its_duration():
    ok, frac, pen = _shot(np.full(GRID.shape, 7.0, dtype=np.float32))
    assert ok and frac == 0.0
    assert pen == pytest.approx(7.0 * 6.0, rel=1e-9)
    # a slab over x >= 0 costs the time the shot spends there (x(t) = 0 solved), to a sample or two
    half = np.zeros(GRID.shape, dtype=np.float32)
    half[50:, :, :] = 7.0
    roots = np.roots(SHOT[0, ::-1])
    t0 = min(r.real for r in roots if abs(r.imag) < 1e-9 and 0 < r.real < 6)
    ok, _frac, pen = _shot(half, n_check=400)
    assert ok and pen == pytest.approx(7.0 * (6.0 - t0), abs=7.0 * 6.0 / 400 * 2)


def test_zero_soft_cost_is_no_soft_cost():
    pm = PlanningMap.from_occupancy(GRID, np.zeros(GRID.shape, bool), 0.4)
    a = search(START, np.zeros(3), GOAL, pm.occupied_inflated, GRID.origin, GRID.voxel_m, CFG)
    b = search(START, np.zeros(3), GOAL, pm.occupied_inflated, GRID.origin, GRID.voxel_m, CFG,
               soft_cost=np.zeros(GRID.shape, np.float32))
    assert a.status == b.status == SearchStatus.REACHED_GOAL
    assert a.cost == b.cost and len(a.edges) == len(b.edges)
    np.testing.assert_array_equal(_path_points(a), _path_points(b))


def test_a_costly_block_is_avoided_when_a_detour_is_cheaper_and_crossed_when_it_closes_the_way():
    occ = np.zeros(GRID.shape, bool)
    pm = PlanningMap.from_occupancy(GRID, occ, 0.4)
    flat = search(START, np.zeros(3), GOAL, pm.occupied_inflated, GRID.origin, GRID.voxel_m,
                  SearchConfig(time_budget_s=10.0, horizon_m=50.0, allow_flight=False))
    block = np.zeros(GRID.shape, np.float32)
    block[45:55, 35:65, :] = 500.0  # 1 m x 3 m on the straight line, every height
    assert _in(block > 0, _path_points(flat)).any()  # the plain path crosses it
    cfg = SearchConfig(time_budget_s=10.0, horizon_m=50.0, allow_flight=False)
    around = search(START, np.zeros(3), GOAL, pm.occupied_inflated, GRID.origin, GRID.voxel_m, cfg, soft_cost=block)
    assert around.status == SearchStatus.REACHED_GOAL
    assert not _in(block > 0, _path_points(around)).any()
    assert around.cost > flat.cost
    # walls on both sides of the block: crossing it is the only way, and the search still finds it
    walled = occ.copy()
    walled[45:55, :35, :] = True
    walled[45:55, 65:, :] = True
    pw = PlanningMap.from_occupancy(GRID, walled, 0.0)
    through = search(START, np.zeros(3), GOAL, pw.occupied_inflated, GRID.origin, GRID.voxel_m, cfg, soft_cost=block)
    assert through.status == SearchStatus.REACHED_GOAL
    assert _in(block > 0, _path_points(through)).any()
    hard = search(START, np.zeros(3), GOAL, pw.occupied_inflated | (block > 0), GRID.origin, GRID.voxel_m, cfg)
    assert hard.status == SearchStatus.NO_PATH


@pytest.mark.parametrize("bad", [np.zeros((3, 3, 3)), np.full(GRID.shape, -1.0), np.full(GRID.shape, np.nan)])
def test_bad_soft_cost_grids_are_refused(bad):
    occ = np.zeros(GRID.shape, bool)
    with pytest.raises(BadArgumentError, match="soft_cost"):
        search(START, np.zeros(3), GOAL, occ, GRID.origin, GRID.voxel_m, CFG, soft_cost=bad)
    if bad.shape == GRID.shape:
        pm = PlanningMap.from_occupancy(GRID, occ, 0.4)
        with pytest.raises(BadArgumentError, match="PlanningMap.soft_cost"):
            PlanningMap(GRID, pm.occupied_inflated, pm.esdf, None, bad)
