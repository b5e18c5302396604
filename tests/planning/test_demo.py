"""The plan demo end to end on a small crafted world: files written, samples consistent, energy accounted."""

import json

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.paper import FLY_POWER_W, GROUND_POWER_W, HOVER_POWER_W
from agrnav.planning.receding import receding_horizon
from agrnav.planning.state import State
from agrnav.sim.energy import EnergyModel, trip_energy
from agrnav.sim.methods import make_method


def test_energy_of_ground_and_air_samples():
    t = np.linspace(0, 2, 201)
    p = np.stack([t, 0 * t, np.where(t > 1, 1.0, 0.0)], axis=1)
    e = trip_energy(t, p)
    assert e["time_s"] == pytest.approx(2.0)
    assert e["energy_j"] == pytest.approx(GROUND_POWER_W * 1.0 + FLY_POWER_W * 1.0, rel=0.02)
    assert trip_energy(np.zeros(1), np.zeros((1, 3)))["energy_j"] == 0.0


def test_trip_energy_agrees_with_the_simulators_meter_on_uniform_samples():
    # uniform samples: each segment is metered by its midpoint's mode, as the episode meters each step
    t = np.arange(0.0, 3.0001, 0.05)
    p = np.stack([np.minimum(t, 1.0) * 2.0, 0 * t, np.where(t > 1.5, 1.0, 0.0)], axis=1)  # drive, hover, climb
    e = trip_energy(t, p)
    mid = 0.5 * (p[1:] + p[:-1])
    speed = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1) / 0.05
    m = EnergyModel()
    assert e["energy_j"] == pytest.approx(float(np.sum(m.power_w(m.mode(mid[:, 2], speed)) * 0.05)))
    assert e["energy_j"] > HOVER_POWER_W * 1.4  # the hover second is metered as hover, not as flight


def test_unknown_method_is_an_error():
    with pytest.raises(BadArgumentError):
        make_method("astar")


@pytest.mark.parametrize("method", ["agrnav_nopred", "zhang", "fan"])
def test_receding_horizon_reaches_a_goal_on_an_open_floor(method):
    from agrnav.grid import GridSpec
    from agrnav.planning.map_view import PlanningMap
    grid = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 30))
    pmap = PlanningMap.from_occupancy(grid, np.zeros(grid.shape, dtype=bool), 0.1)
    # the benchmark's planners (node budgets, no wall-clock limit)
    run = receding_horizon(make_method(method).planner, State([-8, 0, 0]), np.array([8.0, 1.0, 0.0]), pmap)
    assert run["reached"], run["plans"]
    assert np.all(np.diff(run["t_s"]) > 0)
    assert np.linalg.norm(run["p_m"][-1] - [8, 1, 0]) <= 0.5
    assert len(run["plans"]) >= 2  # 16 m with a 10 m horizon (zhang and fan: 5 m) needs a replan


@pytest.mark.slow
def test_plan_world_writes_png_and_json(tmp_path):
    from agrnav.bench.plan_demo import plan_world
    s = plan_world("square_room", 0, "zhang", False, tmp_path)
    doc = json.loads((tmp_path / "plan.json").read_text())
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    assert len(doc["samples"]["t_s"]) == len(doc["samples"]["p_m"]) and s["method"] == "zhang"
