"""Kinodynamic search: the heuristic against numeric optimal control and brute force, and the search on
crafted maps (ground-only, one hop over a wall, ground detour preferred, failure statuses)."""

import itertools

import numpy as np
import pytest
from crafted_maps import ROOM, empty_room, wall_room
from scipy.optimize import minimize_scalar

from agrnav.planning.heuristics import min_effort, time_effort_heuristic
from agrnav.planning.kinodynamic import SearchConfig, SearchStatus, cubic_coeffs, search

RHO = 10.0


def _numeric_min_effort(p0, v0, p1, v1, T, n=400):
    """Min sum u_k^2 dt of a zero-order-hold double integrator reaching (p1, v1) at T (min-norm solve)."""
    dt = T / n
    k = np.arange(n)
    # p(T) = p0 + v0 T + sum u_k dt (T - (k + 0.5) dt); v(T) = v0 + sum u_k dt.
    a = np.stack([dt * (T - (k + 0.5) * dt), np.full(n, dt)])
    total = 0.0
    for d in range(3):
        b = np.array([p1[d] - p0[d] - v0[d] * T, v1[d] - v0[d]])
        u = a.T @ np.linalg.solve(a @ a.T, b)
        total += np.sum(u * u) * dt
    return total


def _random_states(seed, n):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3) * (i % 2))
            for i in range(n)]


def test_min_effort_formula_matches_numeric_optimal_control():
    for p0, v0, p1, v1 in _random_states(0, 10):
        for T in (0.7, 1.9, 4.0):
            assert min_effort(p0, v0, p1, v1, T) == pytest.approx(_numeric_min_effort(p0, v0, p1, v1, T), rel=1e-3)


def test_cubic_coefficients_meet_the_boundary_and_the_effort():
    for p0, v0, p1, v1 in _random_states(1, 10):
        T = 1.7
        c = cubic_coeffs(p0, v0, p1, v1, T)
        pT = c[:, 0] + T * (c[:, 1] + T * (c[:, 2] + T * c[:, 3]))
        vT = c[:, 1] + T * (2 * c[:, 2] + 3 * T * c[:, 3])
        assert np.allclose(pT, p1) and np.allclose(vT, v1)
        s = np.linspace(0, T, 20001)
        acc = 2 * c[:, 2][None] + 6 * s[:, None] * c[:, 3][None]
        assert np.trapezoid(np.sum(acc ** 2, axis=1), s) == pytest.approx(min_effort(p0, v0, p1, v1, T), rel=1e-6)


def test_heuristic_is_the_global_minimum_over_arrival_time():
    for p0, v0, p1, v1 in _random_states(2, 40):
        j, t = time_effort_heuristic(p0, v0, p1, v1, RHO)
        cost = lambda T, p0=p0, v0=v0, p1=p1, v1=v1: RHO * T + min_effort(p0, v0, p1, v1, T)
        grid = np.geomspace(1e-2, 50, 4000)
        vals = np.array([cost(T) for T in grid])
        i = int(np.argmin(vals))
        ref = minimize_scalar(cost, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                              method="bounded", options={"xatol": 1e-10})
        assert j == pytest.approx(min(ref.fun, vals.min()), rel=1e-7, abs=1e-9)
        assert cost(t) == pytest.approx(j, rel=1e-9)


def test_heuristic_special_cases():
    z = np.zeros(3)
    assert time_effort_heuristic(z, z, z, z, RHO) == (0.0, 0.0)
    v = np.array([1.0, 0, 0])
    j, t = time_effort_heuristic(z, v, z, z, RHO)  # same place, must stop and come back
    assert np.isfinite(j) and j > 0 and t > 0


def _primitive_end(p, v, u, tau):
    return p + v * tau + 0.5 * u * tau * tau, v + u * tau


def test_heuristic_is_consistent_over_every_primitive():
    """h(n) <= c(n, n') + h(n') for all 125 primitives: the search never needs to reopen nodes."""
    goal = np.array([4.0, -1.0, 0.0])
    levels = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    rng = np.random.default_rng(3)
    z = np.zeros(3)
    for _ in range(30):
        p, v = rng.uniform(-3, 3, 3), rng.uniform(-2.5, 2.5, 3)
        h0, _ = time_effort_heuristic(p, v, goal, z, RHO)
        for u in itertools.product(levels, repeat=3):
            u = np.array(u)
            p1, v1 = _primitive_end(p, v, u, 0.6)
            h1, _ = time_effort_heuristic(p1, v1, goal, z, RHO)
            assert h0 <= (u @ u + RHO) * 0.6 + h1 + 1e-9


def test_heuristic_admissible_against_brute_force_two_primitives_plus_shot():
    """Every 2-primitive sequence (in x-y) closed by the exact shot costs at least h(start)."""
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([2.5, 1.0, 0.0])
    z = np.zeros(3)
    h_start, _ = time_effort_heuristic(start, z, goal, z, RHO)
    levels = [-2.0, -1.0, 0.0, 1.0, 2.0]
    best = np.inf
    for u1 in itertools.product(levels, levels, [0.0]):
        p1, v1 = _primitive_end(start, z, np.array(u1), 0.6)
        c1 = (np.dot(u1, u1) + RHO) * 0.6
        for u2 in itertools.product(levels, levels, [0.0]):
            p2, v2 = _primitive_end(p1, v1, np.array(u2), 0.6)
            c2 = c1 + (np.dot(u2, u2) + RHO) * 0.6
            shot, _ = time_effort_heuristic(p2, v2, goal, z, RHO)
            best = min(best, c2 + shot)
    assert h_start <= best + 1e-9
    assert best < 1.5 * h_start  # and it is a tight bound, not a trivial one


# ----- the search on crafted maps --------------------------------------------------------------

def _run(occ, start, goal, **kw):
    kw.setdefault("horizon_m", 30.0)
    cfg = SearchConfig(time_budget_s=5.0, **kw)
    return search(start, np.zeros(3), goal, occ, ROOM.origin, ROOM.voxel_m, cfg)


def _check_path(res, occ, cfg=None):
    cfg = cfg or SearchConfig()
    t, p, v, a = res.sample(0.01)
    ijk = ROOM.world_to_index(p)
    assert ROOM.contains_index(ijk).all() and (p[:, 2] >= -1e-9).all()
    assert not occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]].any()
    assert np.abs(v).max() <= cfg.max_vel_mps + 1e-6
    assert np.abs(a).max() <= cfg.max_acc_mps2 + 1e-6
    return t, p, v, a


def _takeoffs_landings(z):
    air = z >= 0.1
    return int(np.sum(~air[:-1] & air[1:])), int(np.sum(air[:-1] & ~air[1:]))


def test_open_floor_gives_a_pure_ground_path_to_the_goal():
    occ = empty_room()
    res = _run(occ, [-8, 0, 0], [-4.5, 1.5, 0])
    assert res.status == SearchStatus.REACHED_GOAL
    _t, p, _v, _a = _check_path(res, occ)
    assert np.all(p[:, 2] == 0.0)
    assert np.linalg.norm(p[-1] - [-4.5, 1.5, 0]) <= 0.2 + 1e-9


def test_wall_across_the_room_gives_one_takeoff_and_one_landing():
    occ = wall_room(height_m=1.0, x_m=-5.0)
    res = _run(occ, [-8, 0, 0], [-3.0, 0, 0])
    assert res.status == SearchStatus.REACHED_GOAL
    _t, p, _v, _a = _check_path(res, occ)
    assert _takeoffs_landings(p[:, 2]) == (1, 1)
    assert p[:, 2].max() > 1.0 and p[-1, 2] == pytest.approx(0.0, abs=1e-9)


def test_ground_detour_is_taken_when_cheaper_in_energy_than_flying():
    occ = wall_room(height_m=1.0, x_m=-5.0, gap_y=(1.0, 2.0))
    res = _run(occ, [-8, 0, 0], [-2.5, 0, 0])
    assert res.status == SearchStatus.REACHED_GOAL
    _t, p, _v, _a = _check_path(res, occ)
    assert np.all(p[:, 2] == 0.0)


def test_unreachable_goal_is_a_status_within_bounds():
    occ = empty_room()
    gi = ROOM.world_to_index([-5.0, 0.0, 0.0])
    occ[gi[0] - 6:gi[0] + 7, gi[1] - 6:gi[1] + 7, :] = True
    occ[gi[0] - 5:gi[0] + 6, gi[1] - 5:gi[1] + 6, :] = False  # a sealed box around the goal
    res = search([-8, 0, 0], np.zeros(3), [-5, 0, 0], occ, ROOM.origin, 0.1,
                 SearchConfig(max_nodes=5000, time_budget_s=5.0))
    assert res.status in (SearchStatus.NO_PATH, SearchStatus.BUDGET) and not res.edges
    assert res.nodes_stored <= 5000


def test_zero_time_budget_times_out_at_once():
    res = search([-8, 0, 0], np.zeros(3), [-4, 0, 0], empty_room(), ROOM.origin, 0.1, time_budget_s=0.0)
    assert res.status == SearchStatus.TIMEOUT and res.nodes_expanded == 0


def test_goal_beyond_the_horizon_stops_at_the_frontier():
    res = _run(empty_room(), [-8, 0, 0], [8, 0, 0], horizon_m=5.0)
    assert res.status == SearchStatus.REACHED_HORIZON
    end = res.end_state[0]
    assert np.linalg.norm(end - [-8, 0, 0]) >= 5.0 and end[0] > -8 + 4.0


def test_parent_frontier_penalty_flies_where_the_energy_cost_drives():
    """With the door 3 m aside, the energy-aware cost drives through it; the parent's frontier-only
    penalty does not accumulate air time, so it is at least as willing to fly."""
    occ = wall_room(height_m=1.0, x_m=-5.0, gap_y=(2.5, 3.5))
    res_e = _run(occ, [-8, 0, 0], [-2.5, 0, 0])
    res_p = _run(occ, [-8, 0, 0], [-2.5, 0, 0], parent_frontier_penalty=True)
    assert res_e.ok and res_p.ok
    air_e = np.mean(res_e.sample(0.01)[1][:, 2] >= 0.1)
    air_p = np.mean(res_p.sample(0.01)[1][:, 2] >= 0.1)
    assert air_e == 0.0 and air_p >= air_e
