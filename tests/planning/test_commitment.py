"""Receding-horizon commitment: the search's cost of a sampled trajectory (kinodynamic.trajectory_cost)
against the search's own cost and closed forms, and the rule that keeps or replaces the trajectory
being followed (Planner.keeps_current)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.planning.heuristics import air_time_ahead, time_effort_heuristic
from agrnav.planning.kinodynamic import SearchConfig, SearchStatus, search, trajectory_cost
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.planner import Planner, PlannerConfig, limits_bad

GRID = GridSpec((-5.0, -5.0, 0.0), 0.1, (100, 100, 30))
FREE = np.zeros(GRID.shape, dtype=bool)
GOAL = np.array([4.0, 0.0, 0.0])
DT = 0.05


def _line(p0, p1, speed, dt=DT):
    """Constant-velocity samples p0 -> p1 (the end included), dt apart."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = float(np.linalg.norm(p1 - p0))
    n = int(round(d / speed / dt))
    t = np.arange(n + 1) * dt
    u = (p1 - p0) / d
    p = p0 + np.multiply.outer(t, u * speed)
    return p, np.broadcast_to(u * speed, p.shape).copy(), np.zeros_like(p)


PLAIN = SearchConfig(air_heuristic="none")


def _cost(traj, cfg=PLAIN, soft=None, occ=FREE):
    return trajectory_cost(*traj, DT, GOAL, occ, GRID.origin_m, GRID.voxel_m, cfg, soft)


def _h(p, v, rho=10.0):
    return time_effort_heuristic(np.asarray(p, float), np.asarray(v, float), GOAL, np.zeros(3), rho)[0]


def test_a_ground_line_costs_the_time_rate_plus_the_heuristic_of_its_end():
    traj = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)  # 2 s on the ground, no acceleration
    assert _cost(traj) == pytest.approx(10.0 * 2.0 + _h(traj[0][-1], traj[1][-1]), rel=1e-12)


def test_air_time_pays_the_air_rate_and_the_landing_bound_when_asked():
    cfg = SearchConfig(air_heuristic="landing")
    traj = _line([-4.0, 0.0, 1.0], [-1.0, 0.0, 1.0], 1.5)  # 2 s at 1 m
    ratio = cfg.air_power_ratio
    land = (ratio - 1.0) * cfg.rho * air_time_ahead(1.0, 0.0, 0.0, cfg.max_acc_mps2)
    assert land > 0
    assert _cost(traj, cfg) == pytest.approx(10.0 * ratio * 2.0 + _h(traj[0][-1], traj[1][-1]) + land, rel=1e-12)
    # the parent's frontier cost: all time at the ground rate, 10 z + 10 on an airborne end
    parent = SearchConfig(air_heuristic="none", parent_frontier_penalty=True)
    assert _cost(traj, parent) == pytest.approx(10.0 * 2.0 + _h(traj[0][-1], traj[1][-1]) + 10.0 * 1.0 + 10.0,
                                                rel=1e-12)


def test_effort_and_soft_cost_are_integrated_per_interval():
    p, v, a = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)
    a[:, 1] = 0.5  # |a|^2 = 0.25 on every interval (the samples need not be consistent for the sum)
    soft = np.full(GRID.shape, 3.0, dtype=np.float32)
    base = 10.0 * 2.0 + _h(p[-1], v[-1])
    assert _cost((p, v, a), soft=soft) == pytest.approx(base + (0.25 + 3.0) * 2.0, rel=1e-12)


def test_a_searched_ground_path_costs_what_the_search_charged_plus_its_end_heuristic():
    cfg = SearchConfig(air_heuristic="none", allow_flight=False, horizon_m=3.0, time_budget_s=10.0)
    res = search([-4.0, 0.0, 0.0], [0.0, 0.0, 0.0], GOAL, FREE, GRID.origin_m, GRID.voxel_m, cfg)
    assert res.status == SearchStatus.REACHED_HORIZON
    # tau = 0.6 s is 12 samples of 0.05 s: the Riemann sum of the piecewise-constant effort is exact
    _t, p, v, a = res.sample(DT)
    assert (len(p) - 1) * DT == pytest.approx(res.duration_s)
    assert _cost((p, v, a), cfg) == pytest.approx(res.cost + _h(p[-1], v[-1]), rel=1e-9)


def test_an_end_that_cannot_reach_the_goal_costs_infinity():
    walled = FREE.copy()
    walled[60:62, :, :] = True  # a wall to the ceiling across the map, between the end and the goal
    traj = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)
    assert math.isinf(_cost(traj, SearchConfig(air_heuristic="crossing"), occ=walled))


def test_bad_samples_are_named():
    p, v, a = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)
    with pytest.raises(BadArgumentError, match="one length"):
        trajectory_cost(p, v[:-1], a, DT, GOAL, FREE, GRID.origin_m, GRID.voxel_m)
    with pytest.raises(BadArgumentError, match="dt_s"):
        trajectory_cost(p, v, a, 0.0, GOAL, FREE, GRID.origin_m, GRID.voxel_m)


PMAP = PlanningMap.from_occupancy(GRID, FREE, 0.4)


def _planner(margin=0.1, min_rest=1.5):
    return Planner(PlannerConfig(commit_margin=margin, commit_min_rest_s=min_rest))


def test_commitment_is_off_without_a_margin_and_keeps_an_equal_plan_with_one():
    rest = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)
    assert not _planner(None).keeps_current(rest, rest, DT, GOAL, PMAP)
    assert _planner().keeps_current(rest, rest, DT, GOAL, PMAP)


def test_a_clearly_cheaper_plan_or_a_short_rest_is_taken():
    away = _line([-4.0, 0.0, 0.0], [-4.0, 3.0, 0.0], 1.5)  # 2 s sideways
    toward = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)  # 2 s towards the goal
    assert not _planner().keeps_current(away, toward, DT, GOAL, PMAP)
    assert _planner().keeps_current(toward, away, DT, GOAL, PMAP)
    short = _line([-4.0, 0.0, 0.0], [-2.5, 0.0, 0.0], 1.5)  # 1 s left < 1.5 s
    assert not _planner().keeps_current(short, short, DT, GOAL, PMAP)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 0.5), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_the_rule_is_the_margin_on_the_trip_cost(margin, y_rest, y_new):
    rest = _line([-4.0, 0.0, 0.0], [-1.0, y_rest, 0.0], 1.5)
    new = _line([-4.0, 0.0, 0.0], [-1.0, y_new, 0.0], 1.5)
    j_rest, j_new = _cost(rest), _cost(new)
    assert _planner(margin, 0.0).keeps_current(rest, new, DT, GOAL, PMAP) == (j_new >= (1.0 - margin) * j_rest)


@pytest.mark.parametrize("kw, match", [({"commit_margin": 1.0}, "commit_margin"),
                                       ({"commit_margin": -0.1}, "commit_margin"),
                                       ({"commit_margin": True}, "commit_margin"),
                                       ({"commit_min_rest_s": float("nan")}, "commit_min_rest_s")])
def test_bad_commitment_settings_are_named(kw, match):
    assert match in limits_bad(PlannerConfig(**kw))



def test_a_rest_that_is_not_free_on_the_new_map_is_never_kept():
    rest = _line([-4.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.5)
    new = _line([-4.0, 0.0, 0.0], [-4.0, 3.0, 0.0], 1.5)  # dearer: kept on a free map
    assert _planner().keeps_current(rest, new, DT, GOAL, PMAP)
    occ = FREE.copy()
    occ[37:40, 45:55, :5] = True  # a low block on the rest's way (x in [-1.3, -1.0] m), learnt since
    blocked = PlanningMap.from_occupancy(GRID, occ, 0.4)
    assert not _planner().keeps_current(rest, new, DT, GOAL, blocked)
