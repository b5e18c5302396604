"""The air-time part of the kinodynamic heuristic: least time to rest (against a linear-programming
oracle), the crossing heights (against a threshold flood fill), and admissibility on real searches."""

import math

import numpy as np
import pytest
from crafted_maps import ROOM, empty_room
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.optimize import linprog

from agrnav.planning.heuristics import (
    air_time_ahead,
    crossing_heights,
    ground_reach,
    min_time_to_rest,
    time_effort_heuristic,
)
from agrnav.planning.kinodynamic import SearchConfig, search


def _reachable_at_rest(x, v, amax, t_total, n=400):
    """Is (0, 0) reachable from (x, v) in t_total with |u| <= amax? LP over n piecewise-constant controls."""
    dt = t_total / n
    tk = (np.arange(n) + 0.5) * dt
    # x(T) = x + v T + sum u_k dt (T - t_k);  v(T) = v + sum u_k dt
    a_eq = np.vstack([dt * (t_total - tk), np.full(n, dt)])
    b_eq = np.array([-x - v * t_total, -v])
    res = linprog(np.zeros(n), A_eq=a_eq, b_eq=b_eq, bounds=[(-amax, amax)] * n, method="highs")
    return res.status == 0


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-3.0, 3.0), v=st.floats(-2.5, 2.5), amax=st.floats(0.5, 3.0))
def test_min_time_to_rest_is_the_least_time_the_lp_allows(x, v, amax):
    t = min_time_to_rest(x, v, amax)
    if t < 1e-3:
        assert abs(x) < 1e-6 and abs(v) < 1e-3
        return
    assert _reachable_at_rest(x, v, amax, 1.03 * t)
    assert not _reachable_at_rest(x, v, amax, 0.97 * t)


@pytest.mark.parametrize("x,v,expected", [
    (1.0, 0.0, 2.0 * math.sqrt(1.0 / 2.0)),  # from rest: accelerate half way, brake half way
    (0.0, 1.0, (1.0 + math.sqrt(2.0)) / 2.0),  # moving away from 0 at the origin: stop, then come back
    (-0.25, 1.0, 0.5),  # on the switching curve: one braking arc
])
def test_min_time_to_rest_closed_forms(x, v, expected):
    assert min_time_to_rest(x, v, 2.0) == pytest.approx(expected, rel=1e-12)


def test_air_time_ahead_goes_over_the_barrier_first():
    a = 2.0
    assert air_time_ahead(0.0, 0.0, 1.5, a) == pytest.approx(4.0 * math.sqrt(1.5 / a))  # up to 1.5 m and down
    assert air_time_ahead(2.0, -0.5, 1.5, a) == pytest.approx(min_time_to_rest(2.0, -0.5, a))  # above it already
    # Below the barrier: more than going straight down, and at least the descent from the barrier.
    assert air_time_ahead(0.5, 0.0, 1.5, a) > min_time_to_rest(0.5, 0.0, a)
    assert air_time_ahead(0.5, 0.0, 1.5, a) >= 2.0 * math.sqrt(1.5 / a)


def _crossing_oracle(occ, k0, voxel, gi, gj):
    """For each threshold h of the columns' lowest free heights, the cells 8-connected to the goal
    through columns needing <= h; the least such h per cell."""
    nx, ny, nz = occ.shape
    need = np.full((nx, ny), np.inf)
    for i in range(nx):
        for j in range(ny):
            free = np.nonzero(~occ[i, j, k0:])[0]
            if free.size:
                need[i, j] = free[0] * voxel
    out = np.full((nx, ny), np.inf)
    for h in np.unique(need[np.isfinite(need)]):
        lab, _ = ndimage.label(need <= h, structure=np.ones((3, 3), dtype=bool))
        if lab[gi, gj]:
            out[(lab == lab[gi, gj]) & np.isinf(out)] = h
    return out


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), k0=st.integers(0, 2), density=st.floats(0.1, 0.7))
def test_crossing_heights_equal_the_flood_fill_oracle(seed, k0, density):
    rng = np.random.default_rng(seed)
    occ = np.zeros((9, 7, 6), dtype=bool)
    tops = rng.integers(0, 7, size=(9, 7)) * (rng.random((9, 7)) < density)
    for k in range(6):
        occ[:, :, k] = k < tops  # columns filled from the floor; 6 = blocked to the top
    occ[:, :, :k0] = rng.random((9, 7, k0)) < 0.5  # below the ground layer: ignored
    gi, gj = rng.integers(0, 9), rng.integers(0, 7)
    got = crossing_heights(occ, k0, 0.1, gi, gj)
    np.testing.assert_allclose(got, _crossing_oracle(occ, k0, 0.1, gi, gj), atol=1e-12)


def test_crossing_heights_of_a_wall_and_a_full_height_wall():
    occ = np.zeros((20, 10, 10), dtype=bool)
    occ[8:10, :, :4] = True  # a 0.4 m wall across x = 8..9
    got = crossing_heights(occ, 0, 0.1, 15, 5)
    assert np.all(got[10:] == 0.0) and np.allclose(got[:8], 0.4) and np.allclose(got[8:10], 0.4)
    occ[8:10, :, :] = True  # blocked to the top: the far side cannot be reached
    got = crossing_heights(occ, 0, 0.1, 15, 5)
    assert np.all(np.isinf(got[:10])) and np.all(got[10:] == 0.0)


@pytest.mark.parametrize("z,vz", [(2.0, 0.0), (1.0, 1.0), (3.0, -1.5), (0.5, 0.2)])
def test_search_cost_from_the_air_is_at_least_the_heuristic(z, vz):
    """Admissibility on real searches: the optimal (weight 1) cost from an airborne start to a goal on
    the floor is at least the base heuristic plus the air surcharge of the least descent time."""
    cfg = SearchConfig(heuristic_weight=1.0, horizon_m=100.0, max_nodes=200_000, shot_patience=10_000)
    sp, sv, gp = np.array([-2.0, 0.0, z]), np.array([0.5, 0.0, vz]), np.array([1.0, 0.5, 0.0])
    res = search(sp, sv, gp, empty_room(), ROOM.origin, ROOM.voxel_m, cfg, time_budget_s=60.0)
    assert res.ok
    h0, _ = time_effort_heuristic(sp, sv, gp, np.zeros(3), cfg.rho)
    bound = h0 + (cfg.air_power_ratio - 1.0) * cfg.rho * min_time_to_rest(z, vz, cfg.max_acc_mps2)
    assert res.cost >= bound - 1e-9


def test_unknown_air_heuristic_is_a_clear_error():
    from agrnav.errors import BadArgumentError

    with pytest.raises(BadArgumentError, match="air_heuristic.*'descent'"):
        search(np.zeros(3), np.zeros(3), np.ones(3), empty_room(), ROOM.origin, ROOM.voxel_m,
               SearchConfig(air_heuristic="descent"))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), density=st.floats(0.0, 0.8))
def test_ground_reach_is_the_zero_set_of_the_crossing_heights(seed, density):
    rng = np.random.default_rng(seed)
    occ = rng.random((12, 9, 4)) < density
    gi, gj = int(rng.integers(0, 12)), int(rng.integers(0, 9))
    reach = ground_reach(occ, 1, gi, gj)
    assert set(np.unique(reach)) <= {0.0, 1.0}
    np.testing.assert_array_equal(reach == 0.0, crossing_heights(occ, 1, 0.1, gi, gj) == 0.0)
    lab, _ = ndimage.label(~occ[:, :, 1], structure=np.ones((3, 3), dtype=bool))
    expect = (lab == lab[gi, gj]) & (lab > 0)
    np.testing.assert_array_equal(reach == 0.0, expect)


def test_landing_bound_brings_an_airborne_start_down_within_the_horizon():
    """'landing' charges every airborne node the least time to come down: from 1.5 m up, moving at
    2 m/s in an empty room, the search lands within its horizon; 'none' (no air-time bound) floods the
    air states and spends its node budget without a path. Both are admissible (test above)."""
    sp, sv, gp = np.array([-8.0, 0.0, 1.5]), np.array([2.0, 0.0, 0.0]), np.array([8.0, 0.0, 0.0])
    plain = search(sp, sv, gp, empty_room(), ROOM.origin, ROOM.voxel_m, SearchConfig(air_heuristic="none"),
                   time_budget_s=10.0)
    res = search(sp, sv, gp, empty_room(), ROOM.origin, ROOM.voxel_m, SearchConfig(air_heuristic="landing"),
                 time_budget_s=10.0)
    assert res.ok and res.nodes_expanded < plain.nodes_expanded
    assert not plain.ok
    ts, ps, _v, _a = res.sample(0.05)
    down = np.nonzero(ps[:, 2] < 0.1)[0]
    assert len(down) and ps[-1, 2] == 0.0
    # no faster than the bang-bang descent from 1.5 m at rest-to-rest (2 sqrt(z / a)), and not much slower
    amax = SearchConfig().max_acc_mps2
    assert 2.0 * np.sqrt(1.4 / amax) <= ts[down[0]] <= 2.5 * np.sqrt(1.5 / amax)
