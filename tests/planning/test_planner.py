"""The planner facade on crafted maps: ground-only floor, one hop over a wall, collision-free and within
limits, ground segments on the floor and within the curvature limit, and every bad input a status."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.planner import Planner, PlannerConfig, PlanStatus
from agrnav.planning.speed_compensation import ground_speed_cap, segment_max_speed
from agrnav.planning.state import State

ROOM = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 50))
BUDGET = 5.0  # generous: the tests check behaviour, not speed (benchmarks/bench_planning.py does)


def _pmap(occ, ground_class=None):
    return PlanningMap.from_occupancy(ROOM, occ, 0.1, ground_class=ground_class)


@pytest.fixture(scope="module")
def open_map():
    return _pmap(np.zeros(ROOM.shape, dtype=bool))


@pytest.fixture(scope="module")
def wall_map():
    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[45:50, :, :10] = True  # 1 m high wall across the room, x in [-5.5, -5.0)
    return _pmap(occ)


@pytest.fixture(scope="module")
def pillar_map():
    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[33:40, 95:105, :12] = True  # a pillar in the way at x ~ -6.5
    return _pmap(occ)


def _samples(traj, step=0.005):
    t = np.linspace(0, traj.duration_s, max(2, int(traj.duration_s / step)))
    return t, *traj.sample(t)


def _check(res, pmap, goal):
    assert res.status == PlanStatus.OK, res.message
    traj = res.trajectory
    _t, p, v, a = _samples(traj)
    assert pmap.is_free(p).all()
    assert np.abs(v).max() <= 2.5 + 1e-6 and np.abs(a).max() <= 2.0 + 1e-6
    assert np.linalg.norm(p[-1] - goal) < 0.25
    return p, v


def test_open_floor_gives_a_pure_ground_path(open_map):
    goal = np.array([-4.0, 1.5, 0.0])
    res = Planner().plan(State([-8, 0, 0]), goal, open_map, time_budget_s=BUDGET)
    p, _v = _check(res, open_map, goal)
    assert np.all(p[:, 2] == 0.0)
    assert res.trajectory.air_intervals() == []
    assert set(res.timings_s) == {"search", "optimize", "total"}


def test_wall_gives_exactly_one_takeoff_and_one_landing(wall_map):
    goal = np.array([-3.5, 0.0, 0.0])
    res = Planner().plan(State([-8, 0, 0]), goal, wall_map, time_budget_s=BUDGET)
    p, _v = _check(res, wall_map, goal)
    segs = res.trajectory.segments()
    assert [g for _, _, g in segs] == [True, False, True]
    assert p[:, 2].max() > 1.0


def test_ground_segments_lie_on_the_floor_and_within_the_curvature_limit(pillar_map):
    goal = np.array([-4.0, 0.0, 0.0])
    res = Planner().plan(State([-8, 0, 0]), goal, pillar_map, time_budget_s=BUDGET)
    p, v = _check(res, pillar_map, goal)
    assert np.all(p[:, 2] == 0.0)  # driving around the pillar is far cheaper than flying over it
    # the curve itself: |v x a| / |v|^3 where the robot moves
    t, _p, vv, aa = _samples(res.trajectory)
    sp = np.linalg.norm(vv[:, :2], axis=1)
    fast = sp > 0.5
    kc = np.abs(vv[fast, 0] * aa[fast, 1] - vv[fast, 1] * aa[fast, 0]) / sp[fast] ** 3
    assert kc.max() <= 0.5 * 1.1, kc.max()


def test_replanning_continues_from_the_trajectory_state(open_map):
    pl = Planner()
    goal = np.array([-3.0, 0.0, 0.0])
    first = pl.plan(State([-8, 0, 0]), goal, open_map, time_budget_s=BUDGET)
    t_now = 1.0
    again = pl.replan(first.trajectory, t_now, goal, open_map, time_budget_s=BUDGET)
    assert again.status == PlanStatus.OK
    p_then, v_then, _ = first.trajectory.sample([t_now])
    p_new, v_new, _ = again.trajectory.sample([0.0])
    assert np.allclose(p_new, p_then, atol=0.02)
    assert np.linalg.norm(v_new - v_then) <= 0.5 * np.linalg.norm(v_then) + 0.05


def test_goal_beyond_the_horizon_plans_to_the_frontier(open_map):
    planner = Planner()
    res = planner.plan(State([-8, 0, 0]), [8, 0, 0], open_map, time_budget_s=BUDGET)
    assert res.status == PlanStatus.OK
    end = res.trajectory.sample([res.trajectory.duration_s])[0][0]
    horizon = planner.cfg.search.horizon_m
    assert horizon < 16.0  # the goal lies beyond it
    assert horizon - 1.0 <= np.linalg.norm(end - [-8, 0, 0]) <= horizon + 2.0


@pytest.mark.parametrize("start,goal,status", [
    (State([np.nan, 0, 0]), [0, 0, 0], PlanStatus.BAD_INPUT),
    (State([-8, 0, 0], [np.inf, 0, 0]), [0, 0, 0], PlanStatus.BAD_INPUT),
    (State([-8, 0, 0]), [np.nan, 0, 0], PlanStatus.BAD_INPUT),
    (State([-8, 0, 0]), [1, 2], PlanStatus.BAD_INPUT),
    (State([-80, 0, 0]), [0, 0, 0], PlanStatus.OUT_OF_BOUNDS),
    (State([-8, 0, 0]), [0, 10.0, 0], PlanStatus.OUT_OF_BOUNDS),  # upper bound excluded
    (State([-8, 0, 0]), [0, 0, 9.0], PlanStatus.OUT_OF_BOUNDS),
])
def test_bad_inputs_are_statuses(open_map, start, goal, status):
    res = Planner().plan(start, goal, open_map, time_budget_s=BUDGET)
    assert res.status == status and res.trajectory is None and res.message


@pytest.mark.parametrize("field,value", [("max_vel_mps", 0.0), ("max_acc_mps2", -1.0), ("max_vel_mps", math.nan)])
def test_non_positive_limits_are_bad_input(open_map, field, value):
    from agrnav.planning.kinodynamic import SearchConfig
    cfg = PlannerConfig(search=SearchConfig(**{field: value}))
    res = Planner(cfg).plan(State([-8, 0, 0]), [-6, 0, 0], open_map)
    assert res.status == PlanStatus.BAD_INPUT and field in res.message


def test_zero_time_budget_is_a_prompt_timeout(open_map):
    res = Planner().plan(State([-8, 0, 0]), [-6, 0, 0], open_map, time_budget_s=0.0)
    assert res.status == PlanStatus.TIMEOUT and res.timings_s["total"] < 0.5


def test_start_equal_goal_is_a_trivial_ok(open_map):
    res = Planner().plan(State([-8, 0, 0]), [-8, 0, 0], open_map)
    assert res.status == PlanStatus.OK
    p, v, _a = res.trajectory.sample(np.linspace(0, res.trajectory.duration_s, 5))
    assert np.allclose(p, [-8, 0, 0]) and np.allclose(v, 0)


@pytest.mark.parametrize("d", [1e-5, 0.05, 0.102])
def test_goal_very_close_gives_a_short_ok_path(open_map, d):
    res = Planner().plan(State([-8, 0, 0]), [-8 + d, 0, 0], open_map, time_budget_s=BUDGET)
    assert res.status == PlanStatus.OK
    end = res.trajectory.sample([res.trajectory.duration_s])[0][0]
    assert np.linalg.norm(end - [-8 + d, 0, 0]) <= 0.2 + 1e-9


def test_start_in_obstacle_and_goal_in_obstacle(pillar_map):
    inside = [-6.35, 0.0, 0.0]
    res = Planner().plan(State(inside), [-3, 0, 0], pillar_map)
    assert res.status == PlanStatus.START_OCCUPIED
    res = Planner(PlannerConfig(snap_goal=False)).plan(State([-8, 0, 0]), inside, pillar_map)
    assert res.status == PlanStatus.GOAL_OCCUPIED
    res = Planner().plan(State([-8, 0, 0]), inside, pillar_map, time_budget_s=BUDGET)
    assert res.status == PlanStatus.OK and res.snapped_goal is not None
    assert pillar_map.is_free(res.snapped_goal) and np.linalg.norm(res.snapped_goal[:2] - inside[:2]) <= 1.0


def test_all_occupied_map_and_sealed_goal(open_map):
    full = _pmap(np.ones(ROOM.shape, dtype=bool))
    assert Planner().plan(State([-8, 0, 0]), [-3, 0, 0], full).status == PlanStatus.START_OCCUPIED
    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[44:57, 94:107, :] = True
    occ[46:55, 96:105, :] = False  # a sealed room around (-5, 0)
    from agrnav.planning.kinodynamic import SearchConfig
    cfg = PlannerConfig(search=SearchConfig(max_nodes=4000))
    res = Planner(cfg).plan(State([-8, 0, 0]), [-5.0, 0.05, 0], _pmap(occ), time_budget_s=BUDGET)
    assert res.status == PlanStatus.NO_PATH and res.trajectory is None


def _budgeted(cfg: PlannerConfig) -> PlannerConfig:
    """Node and evaluation budgets instead of wall clock (as in the simulator): equal inputs, equal plans."""
    from agrnav.config import replace

    return replace(cfg, time_budget_s=600.0, search=replace(cfg.search, time_budget_s=600.0),
                   optimizer=replace(cfg.optimizer, time_budget_s=0.0))


def test_speed_compensation_table_and_caps():
    from agrnav.planning.speed_compensation import DEFAULT_CLASS_GAINS, SpeedCompensationConfig

    gc = np.array([[9, 17], [255, 11]], dtype=np.uint8)
    cfg = SpeedCompensationConfig(nominal_mps=1.5)
    cap = ground_speed_cap(gc, 2.5, cfg)
    # road at the vehicle limit (1.5 x 1.7 capped), sidewalk 1.5 x 1.3, terrain and unknown at nominal
    assert cap[0, 0] == 2.5 and cap[1, 1] == pytest.approx(1.95) and cap[0, 1] == 1.5 and cap[1, 0] == 1.5
    g = GridSpec((0, 0, 0), 1.0, (2, 2, 1))
    assert segment_max_speed(gc, g, [[0.5, 0.5], [1.5, 1.5]], 2.5, cfg) == pytest.approx(1.95)
    assert segment_max_speed(gc, g, [[0.5, 0.5], [0.5, 1.5]], 2.5, cfg) == pytest.approx(1.5)
    assert segment_max_speed(None, g, [[0.5, 0.5]], 2.5, cfg) == 1.5  # no semantics: nominal
    assert ground_speed_cap(gc, 1.0, cfg).max() == 1.0  # the vehicle limit bounds everything
    # the default: nominal at the vehicle limit, so no class changes anything
    assert np.all(ground_speed_cap(gc, 2.5) == 2.5)
    assert DEFAULT_CLASS_GAINS == {9: 1.7, 10: 1.45, 11: 1.3, 12: 1.3}
    with pytest.raises(BadArgumentError, match="class_gains"):
        SpeedCompensationConfig(class_gains={17: 0.9})  # a class may never slow below nominal
    with pytest.raises(BadArgumentError, match="nominal_mps"):
        SpeedCompensationConfig(nominal_mps=0.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 255), min_size=1, max_size=30), st.floats(0.5, 3.0), st.floats(0.3, 3.0))
def test_speed_compensation_never_below_nominal(classes, nominal, limit):
    from agrnav.planning.speed_compensation import SpeedCompensationConfig

    cfg = SpeedCompensationConfig(nominal_mps=nominal, class_gains={9: 1.7, 11: 1.3, 17: 1.0})
    gc = np.array(classes, dtype=np.uint8).reshape(1, -1)
    cap = ground_speed_cap(gc, limit, cfg)
    assert np.all(cap >= min(nominal, limit) - 1e-12) and np.all(cap <= limit + 1e-12)


def test_robot_without_semantics_drives_at_nominal_and_road_lets_it_go_faster(open_map):
    from agrnav.planning.speed_compensation import SpeedCompensationConfig

    road = np.full(ROOM.shape[:2], 9, dtype=np.uint8)
    fast = _pmap(np.zeros(ROOM.shape, dtype=bool), ground_class=road)
    goal = np.array([-2.0, 0.0, 0.0])
    planner = Planner(_budgeted(PlannerConfig(speed=SpeedCompensationConfig(nominal_mps=1.5))))
    plain = planner.plan(State([-8, 0, 0]), goal, open_map)
    on_road = planner.plan(State([-8, 0, 0]), goal, fast)
    assert plain.ok and on_road.ok
    _t, _p, v, _a = _samples(plain.trajectory)
    assert np.abs(v[:, :2]).max() <= 1.5 + 1e-6
    _t, _p, v, _a = _samples(on_road.trajectory)
    assert np.abs(v[:, :2]).max() > 1.5 + 0.2
    assert on_road.trajectory.duration_s < plain.trajectory.duration_s


def test_terrain_is_never_slower_than_no_semantics(open_map):
    terrain = np.full(ROOM.shape[:2], 17, dtype=np.uint8)
    on_terrain = _pmap(np.zeros(ROOM.shape, dtype=bool), ground_class=terrain)
    goal = np.array([-4.0, 0.0, 0.0])
    from agrnav.planning.speed_compensation import SpeedCompensationConfig

    planner = Planner(_budgeted(PlannerConfig(speed=SpeedCompensationConfig(nominal_mps=1.5))))
    plain = planner.plan(State([-8, 0, 0]), goal, open_map)
    res = planner.plan(State([-8, 0, 0]), goal, on_terrain)
    assert plain.ok and res.ok
    assert res.trajectory.duration_s == pytest.approx(plain.trajectory.duration_s, rel=1e-6)


@pytest.mark.parametrize("goal", ["8,0,0", {"x": 8.0}, [1.0, [2.0, 3.0]], None, [1.0, 2.0]])
def test_a_goal_that_is_not_three_numbers_is_a_bad_input_status(open_map, goal):
    res = Planner().plan(State([-8, 0, 0]), goal, open_map, time_budget_s=BUDGET)
    assert res.status == PlanStatus.BAD_INPUT and res.trajectory is None and "goal_m" in res.message


@pytest.mark.parametrize("rejected,expect", [(0, "optimised B-spline"), (1, "fitted B-spline (the optimised one "
                                                                          "was rejected)"),
                                             (2, "searched path (the B-splines collided")])
def test_back_end_falls_back_from_the_optimised_spline_to_the_fitted_one_to_the_searched_path(
        open_map, monkeypatch, rejected, expect):
    """The back end's chain, forced: the first `rejected` candidates fail the final check, and the
    next one in the order (optimised -> fitted -> searched path) is what the plan returns."""
    import agrnav.planning.planner as planner_mod

    real = planner_mod.trajectory_is_free
    calls = {"n": 0}

    def check(traj, pmap, step_s):
        calls["n"] += 1
        return calls["n"] > rejected and real(traj, pmap, step_s)

    monkeypatch.setattr(planner_mod, "trajectory_is_free", check)
    res = Planner(_budgeted(PlannerConfig())).plan(State([-8, 0, 0]), [-3.0, 0.0, 0.0], open_map)
    assert res.ok and expect in res.message
    p = res.trajectory.sample(np.array([0.0, res.trajectory.duration_s]))[0]
    np.testing.assert_allclose(p[0], [-8, 0, 0], atol=1e-6)
    assert np.linalg.norm(p[-1] - [-3.0, 0.0, 0.0]) < 0.5


def test_a_start_inside_the_inflation_but_outside_the_obstacle_escapes():
    from agrnav.planning.planner import escape_map

    grid = GridSpec((-5.0, -5.0, 0.0), 0.1, (100, 100, 30))
    occ = np.zeros(grid.shape, dtype=bool)
    occ[52:56, 40:60, :12] = True  # a wall at x in [0.2, 0.6)
    pmap = PlanningMap.from_occupancy(grid, occ, 0.4)
    start = State([0.0, 0.0, 0.0])  # 0.2 m from the wall: inside its 0.4 m inflation, physically free
    assert not pmap.is_free(start.p_m)
    off = Planner(PlannerConfig(start_escape_m=0.0, time_budget_s=10.0)).plan(start, [-3.0, 0.0, 0.0], pmap)
    assert off.status == PlanStatus.START_OCCUPIED
    res = Planner(PlannerConfig(time_budget_s=10.0)).plan(start, [-3.0, 0.0, 0.0], pmap)
    assert res.ok and "inflation lifted" in res.message
    # only the start's neighbourhood is lifted: past 0.5 m from the start the trajectory keeps the full margin
    p = res.trajectory.sample(np.linspace(0.0, res.trajectory.duration_s, 400))[0]
    far = np.linalg.norm(p - start.p_m, axis=1) > 0.5
    assert far.any() and pmap.is_free(p[far]).all()
    lifted = escape_map(pmap, start.p_m, 0.5)
    assert lifted.occupied_inflated[occ].all()  # obstacles themselves are never lifted
    assert not (lifted.occupied_inflated & ~pmap.occupied_inflated).any()  # nothing is added
    gone = np.argwhere(pmap.occupied_inflated & ~lifted.occupied_inflated)
    assert len(gone) > 0 and (np.linalg.norm(grid.index_to_world(gone) - start.p_m, axis=1) <= 0.5 + 1e-9).all()
    # a start inside an obstacle cannot escape
    assert escape_map(pmap, np.array([0.35, 0.0, 0.05]), 0.5) is None
