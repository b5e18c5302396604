"""Fan et al. baseline: A* aerial cost keeps it on the ground when it can, primitives reach the goal over a
wall without entering the inflated map, and the same statuses as the main planner."""

import numpy as np
import pytest

from agrnav.grid import GridSpec
from agrnav.planning.fan import FanConfig, FanPlanner
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.planner import PlanStatus
from agrnav.planning.state import State

ROOM = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 50))


@pytest.fixture(scope="module")
def wall_map():
    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[45:50, :, :10] = True
    return PlanningMap.from_occupancy(ROOM, occ, 0.1)


def test_astar_drives_when_it_can_and_flies_only_over_the_wall(wall_map):
    fp = FanPlanner()
    path = fp.global_path(np.array([-8.0, 0, 0]), np.array([-3.5, 0, 0]), wall_map)
    assert path.shape[0] > 2 and np.allclose(path[0], [-8, 0, 0]) and np.allclose(path[-1], [-3.5, 0, 0])
    air = path[:, 2] > 0.1
    assert air.any() and not air[0] and not air[-1]
    assert np.sum(np.diff(air.astype(int)) == 1) == 1  # one climb
    ground_side = fp.global_path(np.array([-8.0, 0, 0]), np.array([-6.5, 3, 0]), wall_map)
    assert np.all(ground_side[:, 2] == 0.0)


def test_fan_reaches_the_goal_over_the_wall_collision_free(wall_map):
    res = FanPlanner().plan(State([-8, 0, 0]), [-3.5, 0, 0], wall_map, time_budget_s=10.0)
    assert res.status == PlanStatus.OK, res.message
    tr = res.trajectory
    t = np.linspace(0, tr.duration_s, 2000)
    p, v, a = tr.sample(t)
    assert wall_map.is_free(p).all()
    assert np.abs(v).max() <= 2.5 + 1e-6 and np.abs(a).max() <= 2.0 + 1e-6
    assert np.linalg.norm(p[-1] - [-3.5, 0, 0]) <= 0.3
    assert any(not g for _, _, g in tr.segments())


def test_local_target_is_ahead_along_the_path():
    path = np.array([[0.0, 0, 0], [1, 0, 0], [1, 3, 0], [1, 10, 0]])
    t = FanPlanner.local_target(path, np.array([0.1, 0.0, 0.0]), 5.0)
    assert np.allclose(t, [1, 4, 0])
    assert np.allclose(FanPlanner.local_target(path, np.array([1.0, 9.0, 0.0]), 5.0), [1, 10, 0])


@pytest.mark.parametrize("start,goal,status", [
    (State([np.nan, 0, 0]), [0, 0, 0], PlanStatus.BAD_INPUT),
    (State([-8, 0, 0]), [np.inf, 0, 0], PlanStatus.BAD_INPUT),
    (State([-80, 0, 0]), [0, 0, 0], PlanStatus.OUT_OF_BOUNDS),
    (State([-5.2, 0, 0]), [0, 0, 0], PlanStatus.START_OCCUPIED),
])
def test_fan_bad_inputs_are_statuses(wall_map, start, goal, status):
    res = FanPlanner().plan(start, goal, wall_map)
    assert res.status == status and res.trajectory is None


def test_fan_zero_budget_and_bad_config(wall_map):
    assert FanPlanner().plan(State([-8, 0, 0]), [-7, 0, 0], wall_map, time_budget_s=0).status == PlanStatus.TIMEOUT
    bad = FanPlanner(FanConfig(max_vel_mps=0.0)).plan(State([-8, 0, 0]), [-7, 0, 0], wall_map)
    assert bad.status == PlanStatus.BAD_INPUT
