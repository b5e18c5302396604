"""Route guidance: the per-column cost to go (heuristics.route_cost_to_go) against closed forms and a
brute-force Dijkstra written from its definition, and the search it guides (SearchConfig.route_guidance)."""

import heapq
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.config import replace
from agrnav.grid import GridSpec
from agrnav.planning.heuristics import route_cost_to_go, time_effort_heuristic
from agrnav.planning.kinodynamic import SearchConfig, SearchStatus, search, trajectory_cost

VOX = 0.1
G, A, C = 4.0, 20.0, 50.0  # per-metre rates (ground, air) and the climb term's factor


def _octile(di, dj):
    di, dj = abs(di), abs(dj)
    return VOX * (max(di, dj) + (math.sqrt(2.0) - 1.0) * min(di, dj))


def _brute(occ, gi, gj, ground, air, climb):
    """The definition, step by step: a forward step a -> b between open neighbouring columns costs
    length * (rate_a + rate_b) / 2 + max(0, climb_b - climb_a); costs to go by Dijkstra from every start."""
    nx, ny, nz = occ.shape
    need = np.full((nx, ny), np.inf)
    for i in range(nx):
        for j in range(ny):
            free = np.flatnonzero(~occ[i, j])
            if free.size:
                need[i, j] = free[0] * VOX
    rate = lambda c: ground if need[c] == 0 else air  # noqa: E731
    lift = lambda c: 0.0 if need[c] == 0 else climb * math.sqrt(need[c])  # noqa: E731
    out = np.full((nx, ny), np.inf)
    if not np.isfinite(need[gi, gj]):
        return out
    # costs to go: Dijkstra from the goal over reversed steps
    out[gi, gj] = 0.0
    heap = [(0.0, gi, gj)]
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > out[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di, dj) == (0, 0) or not (0 <= a < nx and 0 <= b < ny) or not np.isfinite(need[a, b]):
                    continue
                w = VOX * math.hypot(di, dj) * 0.5 * (rate((a, b)) + rate((i, j))) + max(0.0, lift((i, j))
                                                                                         - lift((a, b)))
                if d + w < out[a, b] - 1e-12:
                    out[a, b] = d + w
                    heapq.heappush(heap, (d + w, a, b))
    return out


def test_an_empty_floor_costs_the_ground_rate_times_the_octile_distance():
    occ = np.zeros((30, 20, 5), dtype=bool)
    out = route_cost_to_go(occ, 0, VOX, 25, 5, G, A, C)
    i, j = np.meshgrid(np.arange(30), np.arange(20), indexing="ij")
    expect = G * np.vectorize(_octile)(i - 25, j - 5)
    np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-12)


def test_a_full_width_barrier_pays_its_width_in_the_air_and_the_climb_to_its_height_once():
    occ = np.zeros((30, 5, 20), dtype=bool)
    occ[10:13, :, :7] = True  # three columns thick, free from 0.7 m up
    out = route_cost_to_go(occ, 0, VOX, 29, 2, G, A, C)
    # straight along x from column 0: 16 ground steps after the barrier, 3 in the air, the two steps in
    # and out of it at the mean rate, and sqrt(0.7) of climb once
    steps_ground, steps_air, steps_mixed = 29 - 13, 2, 2
    expect = VOX * (G * (steps_ground + 9) + A * steps_air + 0.5 * (G + A) * steps_mixed) + C * math.sqrt(0.7)
    assert out[0, 2] == pytest.approx(expect, rel=1e-12)
    assert out[0, 2] > out[20, 2]


def test_a_closed_goal_is_unreachable_from_everywhere_and_no_flight_closes_the_flown_columns():
    occ = np.zeros((10, 10, 4), dtype=bool)
    occ[5, 5, :] = True
    assert np.all(np.isinf(route_cost_to_go(occ, 0, VOX, 5, 5, G, A, C)))
    occ = np.zeros((12, 6, 8), dtype=bool)
    occ[6, :, :3] = True  # a full-width low barrier
    flown = route_cost_to_go(occ, 0, VOX, 11, 3, G, A, C)
    walled = route_cost_to_go(occ, 0, VOX, 11, 3, G, math.inf, 0.0)
    assert np.isfinite(flown[0, 3]) and np.isinf(walled[0, 3]) and walled[11, 0] == pytest.approx(G * 3 * VOX)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(0.0, 0.6))
def test_route_cost_to_go_matches_a_brute_force_dijkstra_of_its_definition(seed, fill):
    rng = np.random.default_rng(seed)
    occ = np.zeros((9, 8, 6), dtype=bool)
    heights = rng.integers(1, 7, size=(9, 8))  # columns blocked up to this many voxels (6: to the top)
    blocked = rng.random((9, 8)) < fill
    for i, j in zip(*np.nonzero(blocked)):
        occ[i, j, :heights[i, j]] = True
    gi, gj = int(rng.integers(0, 9)), int(rng.integers(0, 8))
    got = route_cost_to_go(occ, 0, VOX, gi, gj, G, A, C)
    want = _brute(occ, gi, gj, G, A, C)
    np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-9, atol=1e-9)


# ----- the guided search -------------------------------------------------------------------------------
GRID = GridSpec((-6.0, -6.0, 0.0), 0.1, (120, 120, 30))


def _cul_de_sac():
    """A U open towards the start, its back wall between the start and the goal and too tall to fly over
    (to the grid's top): the straight line leads into the U, a drive around it is the way."""
    occ = np.zeros(GRID.shape, dtype=bool)
    ij = lambda x: int(round((x + 6.0) / 0.1))  # noqa: E731
    occ[ij(1.0):ij(1.4), ij(-2.5):ij(2.5), :] = True     # back wall, x 1.0 .. 1.4
    occ[ij(-2.5):ij(1.4), ij(-2.5):ij(-2.1), :] = True   # side walls
    occ[ij(-2.5):ij(1.4), ij(2.1):ij(2.5), :] = True
    return occ


def test_route_guidance_steers_the_horizon_search_around_a_cul_de_sac_the_straight_line_leads_into():
    occ = _cul_de_sac()
    start, goal = np.array([-4.0, 0.0, 0.0]), np.array([5.0, 0.0, 0.0])
    plain = SearchConfig(air_heuristic="none", allow_flight=False, horizon_m=5.0)  # the goal 9 m away: beyond it
    guided = SearchConfig(air_heuristic="none", allow_flight=False, horizon_m=5.0, route_guidance=True)
    ends = {}
    for name, cfg in (("plain", plain), ("guided", guided)):
        res = search(start, np.zeros(3), goal, occ, GRID.origin_m, GRID.voxel_m, cfg, time_budget_s=30.0)
        assert res.status == SearchStatus.REACHED_HORIZON
        ends[name] = res.end_state[0]
    route = route_cost_to_go(occ, 0, 0.1, 110, 60, plain.rho / plain.max_vel_mps, math.inf, 0.0)
    at = lambda p: route[int((p[0] + 6.0) / 0.1), int((p[1] + 6.0) / 0.1)]  # noqa: E731
    # the plain search ends inside the U (straight towards the goal), the guided one beside it
    assert abs(ends["plain"][1]) < 2.1 and ends["plain"][0] > -2.5
    assert abs(ends["guided"][1]) > 2.5
    assert at(ends["guided"]) < at(ends["plain"]) - 5.0


def test_trajectory_cost_scales_the_heuristic_of_its_end_by_the_routes_detour_factor():
    occ = _cul_de_sac()
    goal = np.array([5.0, 0.0, 0.0])
    p = np.array([[0.45, 0.0, 0.0], [0.5, 0.0, 0.0]])  # at the U's back wall
    v = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    a = np.zeros((2, 3))
    plain = SearchConfig(air_heuristic="none", allow_flight=False)
    guided = SearchConfig(air_heuristic="none", allow_flight=False, route_guidance=True)
    ground = plain.rho / plain.max_vel_mps
    route = route_cost_to_go(occ, 0, 0.1, 110, 60, ground, math.inf, 0.0)
    i = int(round((0.5 + 6.0) / 0.1))
    factor = route[i, 60] / (ground * 0.1 * (110 - i))  # the empty floor's cost: straight along x
    assert factor > 2.0  # out of the U and round it: more than twice the straight line
    g = plain.rho * 0.05
    h = time_effort_heuristic(p[-1], v[-1], goal, np.zeros(3), plain.rho)[0]
    assert trajectory_cost(p, v, a, 0.05, goal, occ, GRID.origin_m, GRID.voxel_m, plain) == pytest.approx(g + h)
    assert trajectory_cost(p, v, a, 0.05, goal, occ, GRID.origin_m, GRID.voxel_m, guided) == \
        pytest.approx(g + h * factor)


def test_a_column_the_route_cannot_reach_keeps_the_straight_line_heuristic():
    # the start sits in a pocket closed to the route (inside a ring); the guided search still plans
    occ = np.zeros(GRID.shape, dtype=bool)
    occ[40:80, 40:80, :] = True
    occ[42:78, 42:78, :] = False  # a closed box of free floor around the start
    start, goal = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.0])  # both inside (x, y in -1.8 .. 1.8)
    cfg = SearchConfig(air_heuristic="none", route_guidance=True)
    res = search(start, np.zeros(3), goal, occ, GRID.origin_m, GRID.voxel_m, cfg, time_budget_s=30.0)
    assert res.status == SearchStatus.REACHED_GOAL
    outside = np.array([5.0, 5.0, 0.0])  # goal outside the ring: the route is inf at the start
    res = search(start, np.zeros(3), outside, occ, GRID.origin_m, GRID.voxel_m, cfg, time_budget_s=30.0)
    assert res.status in (SearchStatus.NO_PATH, SearchStatus.BUDGET)
    assert res.nodes_expanded > 1  # nodes were expanded, not pruned by an inf route


def test_commitment_priced_by_the_route_drops_a_kept_plan_that_leads_into_the_cul_de_sac():
    from agrnav.planning.map_view import PlanningMap
    from agrnav.planning.planner import Planner, PlannerConfig

    occ = _cul_de_sac()
    pmap = PlanningMap.from_occupancy(GRID, occ, 0.4)
    goal, dt = np.array([5.0, 0.0, 0.0]), 0.05

    def line(p1, speed=1.5):
        p0, p1 = np.array([-4.0, 0.0, 0.0]), np.asarray(p1, float)
        n = int(round(np.linalg.norm(p1 - p0) / speed / dt))
        u = (p1 - p0) / np.linalg.norm(p1 - p0)
        p = p0 + np.multiply.outer(np.arange(n + 1) * dt, u * speed)
        return p, np.broadcast_to(u * speed, p.shape).copy(), np.zeros_like(p)

    into, beside = line([0.0, 0.0, 0.0]), line([-3.0, -3.5, 0.0])  # into the U / towards its outside
    assert pmap.is_free(into[0]).all() and pmap.is_free(beside[0]).all()
    search_cfg = SearchConfig(air_heuristic="none")
    costs = {}
    for guided in (False, True):
        cfg = replace(search_cfg, route_guidance=guided)
        costs[guided] = [trajectory_cost(*t, dt, goal, pmap.occupied_inflated, GRID.origin_m, GRID.voxel_m, cfg)
                         for t in (into, beside)]
    # the straight line prices the way into the U cheaper, the route the way beside it
    assert costs[False][0] < 0.9 * costs[False][1] and costs[True][1] < 0.9 * costs[True][0]
    plain = Planner(PlannerConfig(search=search_cfg))
    priced = Planner(PlannerConfig(search=search_cfg, commit_route_guidance=True))
    assert plain.keeps_current(into, beside, dt, goal, pmap)        # keeps following into the U
    assert not priced.keeps_current(into, beside, dt, goal, pmap)   # takes the way round it
    assert priced.keeps_current(beside, into, dt, goal, pmap)
    assert not priced.cfg.search.route_guidance  # the search itself is not guided


def test_the_route_memo_answers_as_a_fresh_build_and_a_map_changed_in_place_is_built_again(monkeypatch):
    from agrnav.planning import heuristics
    from agrnav.planning import kinodynamic as kino

    calls = []
    real = heuristics.route_detour_factor
    monkeypatch.setattr(heuristics, "route_detour_factor", lambda *a: calls.append(a) or real(*a))
    occ = _cul_de_sac()
    goal = np.array([5.0, 0.0, 0.0])
    cfg = SearchConfig(air_heuristic="none", route_guidance=True)
    heuristics._ROUTE_MEMO.clear()
    first = kino._route_map(occ, GRID.origin_m, GRID.voxel_m, goal, cfg)
    again = kino._route_map(occ.copy(), GRID.origin_m, GRID.voxel_m, goal, cfg)  # equal bytes, another array
    assert len(calls) == 1 and again is first and not first.flags.writeable
    fresh = real(occ, 0, 0.1, 110, 60, cfg.rho, cfg.max_vel_mps, cfg.max_acc_mps2, cfg.air_power_ratio)
    np.testing.assert_array_equal(first, fresh)
    # a wall closed in place, another goal column, another rate: each is a new key and a new build
    changed = occ.copy()
    changed[:, 58:62, :] = True
    keyed = [(changed, goal, cfg), (occ, np.array([5.0, 1.0, 0.0]), cfg), (occ, goal, replace(cfg, rho=20.0)),
             (occ, goal, replace(cfg, allow_flight=False))]
    for m, gp, c in keyed:
        got = kino._route_map(m, GRID.origin_m, GRID.voxel_m, gp, c)
        k0, gi, gj = kino._goal_column(m, GRID.origin_m, GRID.voxel_m, gp, c)
        want = real(m, k0, 0.1, gi, gj, c.rho, c.max_vel_mps, c.max_acc_mps2,
                    c.air_power_ratio if c.allow_flight else None)
        np.testing.assert_array_equal(got, want)
    assert len(calls) == 1 + len(keyed)
    assert not np.array_equal(kino._route_map(changed, GRID.origin_m, GRID.voxel_m, goal, cfg), first)


def test_a_guided_replan_and_its_commitment_check_build_the_route_once(monkeypatch):
    from agrnav.planning import heuristics
    from agrnav.planning.map_view import PlanningMap
    from agrnav.planning.planner import Planner, PlannerConfig
    from agrnav.planning.state import State

    calls = []
    real = heuristics.route_detour_factor
    monkeypatch.setattr(heuristics, "route_detour_factor", lambda *a: calls.append(a) or real(*a))
    pmap = PlanningMap.from_occupancy(GRID, _cul_de_sac(), 0.4)
    goal = np.array([5.0, 0.0, 0.0])
    scfg = SearchConfig(air_heuristic="none", route_guidance=True)
    planner = Planner(PlannerConfig(search=scfg, commit_route_guidance=True))
    heuristics._ROUTE_MEMO.clear()
    res = planner.plan(State(np.array([-4.0, 0.0, 0.0])), goal, pmap, time_budget_s=30.0)
    assert res.ok
    traj = res.trajectory
    ts = np.arange(0.0, traj.duration_s, 0.05)
    sampled = tuple(np.asarray(x) for x in traj.sample(ts))[:3]
    assert len(calls) == 1
    planner.keeps_current(sampled, sampled, 0.05, goal, pmap)  # the same map and goal: the memo's answer
    assert len(calls) == 1
    heuristics._ROUTE_MEMO.clear()
    planner.keeps_current(sampled, sampled, 0.05, goal, pmap)  # the check does price with the route
    assert len(calls) == 2
