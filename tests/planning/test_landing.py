"""Touch-down and landing behaviour of the kinodynamic planner in the receding-horizon loop.

A state just below the mode threshold (z < 0.1 m) that is still sinking (the B-spline's
touch-down tail) must be replanned as a ground start; taken as airborne, the search's rule that
an airborne primitive ends above 0.1 m forces a new take-off after every landing.
"""

import numpy as np
import pytest

from agrnav.config import replace
from agrnav.grid import GridSpec
from agrnav.paper import PARENT_HORIZON_M
from agrnav.planning import PlanningMap
from agrnav.planning.planner import Planner, PlannerConfig, PlanStatus
from agrnav.planning.receding import receding_horizon
from agrnav.planning.state import State
from agrnav.sim.energy import trip_energy
from agrnav.sim.methods import make_method

INFLATION_M = 0.4  # the simulator's default (body radius + one voxel)


def _room(wall: bool) -> PlanningMap:
    g = GridSpec.from_bounds((-10.0, -10.0, 0.0), (10.0, 10.0, 3.0), 0.1)
    occ = np.zeros(g.shape, dtype=bool)
    if wall:
        i = np.nonzero(np.abs(g.axis_centers_m(0) + 2.0) < 0.1)[0]
        k = np.nonzero(g.axis_centers_m(2) < 1.0)[0]
        occ[i[:, None, None], np.arange(g.shape[1])[None, :, None], k[None, None, :]] = True
    return PlanningMap.from_occupancy(g, occ, INFLATION_M)


@pytest.fixture(scope="module")
def open_room():
    return _room(False)


@pytest.fixture(scope="module")
def wall_room():
    return _room(True)


@pytest.mark.parametrize("vz", [-0.3, -0.05, -0.002])
def test_sinking_state_below_the_mode_threshold_is_replanned_on_the_ground(open_room, vz):
    planner = make_method("agrnav_nopred").planner
    res = planner.plan(State(np.array([-8.0, 0.0, 0.05]), np.array([1.0, 0.0, vz])), np.array([-4.0, 0.0, 0.0]),
                       open_room)
    assert res.status == PlanStatus.OK
    traj = res.trajectory
    p = traj.sample(np.linspace(0.0, traj.duration_s, 400))[0]
    # On the old rule (|vz| < 1e-3 for ground) this re-took off (z up to 0.19 m) or hovered at 5 cm.
    assert np.all(np.abs(p[:, 2]) <= 1e-9)


def test_climbing_state_below_the_mode_threshold_stays_airborne(open_room):
    planner = make_method("agrnav_nopred").planner
    res = planner.plan(State(np.array([-8.0, 0.0, 0.05]), np.array([1.0, 0.0, 0.8])), np.array([-4.0, 0.0, 0.0]),
                       open_room)
    assert res.status == PlanStatus.OK
    p = res.trajectory.sample(np.linspace(0.0, res.trajectory.duration_s, 400))[0]
    assert p[:, 2].max() >= 0.1  # a take-off in progress is not snapped to the floor


def test_wall_room_receding_horizon_one_takeoff_one_landing_then_drives(wall_room):
    """With the landing-aware heuristic (the planner's default 'crossing'), at the 10 m horizon and the parents'
    100,000 nodes. The simulator's 'none' has no landing term: at 30,000 nodes it came down at x = 2.5 only
    because its 10 m search ran out of nodes and the 5 m retry ended sooner; with 100,000 it flies 6.2 s and lands
    at x = 7.7 (docs/decisions.md, "Node budget of the parents")."""
    planner = _crossing_planner()
    run = receding_horizon(planner, State(np.array([-8.0, 0.0, 0.0])), np.array([8.0, 0.0, 0.0]), wall_room)
    assert run["reached"]
    p = run["p_m"]
    air = p[:, 2] >= 0.1
    changes = np.diff(air.astype(int))
    assert (changes == 1).sum() == 1 and (changes == -1).sum() == 1
    first_air = int(np.argmax(air))
    last_air = len(air) - 1 - int(np.argmax(air[::-1]))
    assert p[first_air, 0] < -2.5 and p[last_air, 0] > -1.5  # the flight spans the (inflated) wall
    # Down before the goal, and it stays down: the last samples are on the floor.
    assert p[last_air, 0] < 8.0 - 1.0
    assert np.all(np.abs(p[-5:, 2]) <= 0.01)


def _crossing_planner(air_heuristic="crossing", **search):
    base = PlannerConfig()
    return make_method("agrnav_nopred", planner_config=replace(base, search=replace(base.search,
                                                                            air_heuristic=air_heuristic,
                                                                            **search))).planner


def test_wall_room_flight_is_close_to_the_least_air_time_over_the_wall(wall_room):
    """The air-time heuristic (heuristics.air_time_ahead): the flight over the 1 m wall (1.4 m inflated)
    lasts at most 1.3 x the bang-bang bound 4 sqrt(h / a) of climbing to h and back. Without it the
    search stayed airborne ~9 m past the wall (6.0 s in the air on this map; at 2.4 m/s even the
    shortest flight covers several metres past it).
    At the 10 m horizon and the parents' 100,000 nodes (3.5 s); with 30,000 the first search behind the wall ran
    out of nodes and the greedy retry's flight was 4.4 s, above this bound."""
    planner = _crossing_planner()
    amax = planner.cfg.search.max_acc_mps2
    run = receding_horizon(planner, State(np.array([-8.0, 0.0, 0.0])), np.array([8.0, 0.0, 0.0]), wall_room)
    assert run["reached"]
    t, p = run["t_s"], run["p_m"]
    air = p[:, 2] >= 0.1
    air_s = float(np.sum(np.diff(t)[air[1:]]))
    top = 1.0 + INFLATION_M
    assert p[:, 2].max() >= top - 0.1  # it did clear the inflated wall
    assert 4.0 * np.sqrt((top - 0.2) / amax) <= air_s <= 1.3 * 4.0 * np.sqrt(top / amax)


def test_without_the_air_time_heuristic_the_flight_is_longer(wall_room):
    # At the 10 m horizon and 100,000 nodes: 3.5 s against 6.2 s for 'none' (with 30,000 nodes 'crossing' ran out of
    # nodes behind the wall and its greedy retry flew 4.4 s against 4.05 s; docs/decisions.md, "Node budget of the
    # parents").
    run_off = receding_horizon(_crossing_planner("none"), State(np.array([-8.0, 0.0, 0.0])),
                               np.array([8.0, 0.0, 0.0]), wall_room)
    run_on = receding_horizon(_crossing_planner(), State(np.array([-8.0, 0.0, 0.0])),
                              np.array([8.0, 0.0, 0.0]), wall_room)
    assert run_off["reached"] and run_on["reached"]
    e_off, e_on = trip_energy(run_off["t_s"], run_off["p_m"]), trip_energy(run_on["t_s"], run_on["p_m"])
    assert e_on["air_time_s"] < e_off["air_time_s"] and e_on["energy_j"] < e_off["energy_j"]


def test_a_search_that_runs_out_of_nodes_behind_a_full_width_wall_retries_at_the_shorter_horizon(wall_room):
    """At 10 m the search and its greedy retry exhaust their node budget on the known wall room (the flight
    over the wall lies inside the horizon and must be found whole); the planner then plans 5 m ahead."""
    base = make_method("agrnav_nopred").planner.cfg
    assert base.search.horizon_m > base.fallback_horizon_m == PARENT_HORIZON_M
    start, goal = State(np.array([-8.0, 0.0, 0.0])), np.array([8.0, 0.0, 0.0])
    without = Planner(replace(base, fallback_horizon_m=None)).plan(start, goal, wall_room)
    assert without.status == PlanStatus.NO_PATH and "node budget" in without.message
    res = Planner(base).plan(start, goal, wall_room)
    assert res.status == PlanStatus.OK and "(horizon 5 m)" in res.message
    end = res.trajectory.sample([res.trajectory.duration_s])[0][0]
    assert 4.0 <= np.linalg.norm(end - start.p_m) <= 7.0  # the short horizon's end


@pytest.mark.parametrize("value", [0.0, -5.0, float("inf"), float("nan"), True, "5"])
def test_a_bad_fallback_horizon_is_named(value):
    from agrnav.planning.planner import limits_bad

    msg = limits_bad(PlannerConfig(fallback_horizon_m=value))
    assert msg is not None and "fallback_horizon_m" in msg and repr(value) in msg
    assert limits_bad(PlannerConfig(fallback_horizon_m=None)) is None


def _braking_path_blocked(pmap, p_td, v_td, amax):
    """Whether the straight braking path on the floor from a touch-down (p, v) (v^2 / 2a long, along v) meets
    an inflated obstacle of `pmap`."""
    v = np.array([v_td[0], v_td[1], 0.0])
    speed = float(np.hypot(v[0], v[1]))
    s = np.linspace(0.0, speed ** 2 / (2.0 * amax), 40)
    pts = np.array([p_td[0], p_td[1], 0.05]) + np.outer(s, v / max(speed, 1e-9))
    return not bool(pmap.is_free(pts).all())


@pytest.mark.parametrize("lo, hi", [((1.2, -1.2, 0.0), (2.2, 0.0, 0.5)),   # onto the touch-down of the plain map
                                    ((2.0, -1.5, 0.0), (2.6, 0.3, 0.5))])  # right in front of it
def test_a_predicted_obstacle_moves_the_landing_never_onto_or_right_in_front_of_it(wall_room, lo, hi):
    """The paper's real-world Fig. 6c: foreseeing an unseen obstacle to pick a landing area. A predicted low box
    (0.5 m, with the predictions' own 0.3 m margin) is placed where the planner touches down behind the known 1 m
    wall without it, or just ahead of that spot; with it in the map the robot touches down elsewhere, once, with
    its braking path (v^2 / 2a straight ahead on the floor) clear of the box."""
    from agrnav.mapping.inflation import inflate

    planner = _crossing_planner()
    amax = planner.cfg.search.max_acc_mps2
    start, goal = State(np.array([-8.0, 0.0, 0.0])), np.array([8.0, 0.0, 0.0])

    def touchdowns(run):
        air = run["p_m"][:, 2] >= 0.1
        idx = np.nonzero(np.diff(air.astype(int)) == -1)[0] + 1
        return [(run["p_m"][i], run["v_mps"][i]) for i in idx]

    g = wall_room.grid
    xs, ys, zs = (g.axis_centers_m(a) for a in range(3))
    box = ((xs[:, None, None] >= lo[0]) & (xs[:, None, None] <= hi[0]) & (ys[None, :, None] >= lo[1])
           & (ys[None, :, None] <= hi[1]) & (zs[None, None, :] <= hi[2]))
    predicted = PlanningMap(g, wall_room.occupied_inflated | inflate(box, g.voxel_m, 0.3), wall_room.esdf, None)
    box_only = PlanningMap(g, inflate(box, g.voxel_m, 0.3), wall_room.esdf, None)
    plain = touchdowns(receding_horizon(planner, start, goal, wall_room))
    assert len(plain) == 1
    p0, v0 = plain[0]
    # the box does take the plain map's landing: onto it, or across its braking path
    assert not box_only.is_free(np.array([[p0[0], p0[1], 0.05]]))[0] or _braking_path_blocked(box_only, p0, v0, amax)
    run = receding_horizon(planner, start, goal, predicted)
    assert run["reached"]
    assert predicted.is_free(run["p_m"]).all()
    got = touchdowns(run)
    assert len(got) == 1  # one landing: no touch-down in front of the box and a second hop over it
    p1, v1 = got[0]
    assert not _braking_path_blocked(box_only, p1, v1, amax)
