"""The plan demo end to end on a small crafted world: files written, samples consistent, energy accounted."""

import json

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.planning.demo import energy_of, make_planner, receding_horizon
from agrnav.planning.kinodynamic import FLY_POWER_W, GROUND_POWER_W
from agrnav.planning.state import State


def test_energy_of_ground_and_air_samples():
    t = np.linspace(0, 2, 201)
    p = np.stack([t, 0 * t, np.where(t > 1, 1.0, 0.0)], axis=1)
    e = energy_of(t, p)
    assert e["time_s"] == pytest.approx(2.0)
    assert e["energy_j"] == pytest.approx(GROUND_POWER_W * 1.0 + FLY_POWER_W * 1.0, rel=0.02)
    assert energy_of(np.zeros(1), np.zeros((1, 3)))["energy_j"] == 0.0


def test_unknown_method_is_an_error():
    with pytest.raises(BadArgumentError):
        make_planner("astar")


@pytest.mark.parametrize("method", ["agrnav", "zhang", "fan"])
def test_receding_horizon_reaches_a_goal_on_an_open_floor(method):
    from agrnav.grid import GridSpec
    from agrnav.planning.map_view import PlanningMap
    grid = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 30))
    pmap = PlanningMap.from_occupancy(grid, np.zeros(grid.shape, dtype=bool), 0.1)
    # A generous budget: the test checks the loop, not speed (the machine is shared).
    run = receding_horizon(make_planner(method, time_budget_s=20.0), State([-8, 0, 0]), np.array([0.0, 1.0, 0.0]), pmap)
    assert run["reached"], run["plans"]
    assert np.all(np.diff(run["t_s"]) > 0)
    assert np.linalg.norm(run["p_m"][-1] - [0, 1, 0]) <= 0.5
    assert len(run["plans"]) >= 2  # 8 m with a 5 m horizon needs a replan


@pytest.mark.slow
def test_plan_world_writes_png_and_json(tmp_path):
    from agrnav.planning.demo import plan_world
    s = plan_world("square_room", 0, "zhang", False, tmp_path)
    doc = json.loads((tmp_path / "plan.json").read_text())
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    assert len(doc["samples"]["t_s"]) == len(doc["samples"]["p_m"]) and s["method"] == "zhang"
