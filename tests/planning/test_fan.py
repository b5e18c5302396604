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


# ----- regressions of the closed-loop benchmark (corridor: A* sealed; room: plans that never moved) -----

CORRIDOR = GridSpec((-1.5, -5.0, 0.0), 0.1, (30, 100, 30))


@pytest.fixture(scope="module")
def corridor_map():
    """3 m corridor (walls 0.2 m), a 1 m high barrier across it, then a tall block leaving a 0.9 m gap."""
    occ = np.zeros(CORRIDOR.shape, dtype=bool)
    occ[:2] = True
    occ[-2:] = True
    occ[:, 30:35, :10] = True  # y -2.0 .. -1.5, z 0 .. 1 m, wall to wall: fly over it
    occ[11:, 60:66, :] = True  # y 1.0 .. 1.6, x -0.4 .. wall, full height: pass on the -x side
    return PlanningMap.from_occupancy(CORRIDOR, occ, 0.4)


def test_astar_crosses_the_corridor_over_the_low_row_and_through_the_gap(corridor_map):
    # With a margin on top of the inflation and 0.2 m pooling the gap (0.1 m free after the 0.4 m
    # inflation) was sealed: every corridor trial failed with "goal not connected".
    start, goal = np.array([0.0, -4.0, 0.0]), np.array([0.0, 4.0, 0.0])
    path = FanPlanner().global_path(start, goal, corridor_map)
    assert path.shape[0] > 2
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    assert corridor_map.is_free(path[1:-1]).all()
    # neighbouring cells (a ground point sits at z = 0, its cell centre at 0.05 m)
    assert np.linalg.norm(np.diff(path[1:-1], axis=0), axis=1).max() <= np.sqrt(0.02 + 0.15 ** 2) + 1e-9
    over = (path[:, 1] > -2.0) & (path[:, 1] < -1.5)  # over the barrier: above its top + the inflation
    assert over.any() and path[over, 2].min() > 1.0 + 0.4 - 0.1
    gap = (path[:, 1] > 1.0) & (path[:, 1] < 1.6)  # beside the block: in the gap
    assert gap.any() and np.all(path[gap, 0] < -0.7)
    assert np.all(path[path[:, 1] > 2.5, 2] == 0.0)  # lands again after the block


def test_fan_plan_crosses_the_crafted_corridor_collision_free(corridor_map):
    start, goal = np.array([0.0, -4.0, 0.0]), np.array([0.0, 4.0, 0.0])
    p = start
    for _ in range(6):  # receding horizon: each plan stops after horizon_m
        res = FanPlanner().plan(State(p), goal, corridor_map, time_budget_s=60.0)
        assert res.status == PlanStatus.OK, res.message
        tr = res.trajectory
        pts = tr.sample(np.linspace(0.0, tr.duration_s, 1000))[0]
        assert corridor_map.is_free(pts).all()
        p_end = pts[-1]
        assert np.linalg.norm(p_end - goal) < np.linalg.norm(p - goal) - 0.5, res.message  # progress each plan
        p = p_end.copy()
        if np.linalg.norm(p - goal) <= 0.3:
            break
    assert np.linalg.norm(p - goal) <= 0.3


def test_rollout_from_rest_offers_no_standing_still():
    free = PlanningMap.from_occupancy(ROOM, np.zeros(ROOM.shape, dtype=bool), 0.1)
    p = np.array([0.0, 0.0, 0.0])
    cands = FanPlanner()._rollout(p, np.zeros(3), True, free)
    # ground: az = 0 or a (a/2 ends below the take-off height and is dropped); all but u = 0
    assert len(cands) == 5 * 5 * 2 - 1
    assert all(np.linalg.norm(c[1] - p) > 1e-9 or np.linalg.norm(c[2]) > 1e-9 for c in cands)
    moving = FanPlanner()._rollout(p, np.array([1.0, 0.0, 0.0]), True, free)
    assert len(moving) == 5 * 5 * 2  # coasting on is a motion


@pytest.mark.parametrize("x0", [-6.0, -5.8, -6.5])
def test_fan_plan_from_rest_at_a_wall_face_makes_progress(wall_map, x0):
    # Before: "step limit" plans of 24 s that ended where they started (standing still won the
    # score at the wall face, the target lay hidden past the wall), or NO_PATH from the sealed A*.
    goal = np.array([-3.5, 0.0, 0.0])
    res = FanPlanner().plan(State([x0, 0, 0]), goal, wall_map, time_budget_s=60.0)
    assert res.status == PlanStatus.OK, res.message
    tr = res.trajectory
    t = np.linspace(0.0, tr.duration_s, 2000)
    p, v, a = tr.sample(t)
    assert wall_map.is_free(p).all()
    assert np.abs(v).max() <= 2.5 + 1e-6 and np.abs(a).max() <= 2.0 + 1e-6
    assert np.linalg.norm(p[-1] - goal) <= 0.3, res.message
    assert p[:, 2].max() > 1.0  # over the wall


def test_local_target_with_the_map_is_in_sight(wall_map):
    fp = FanPlanner()
    p = np.array([-6.0, 0.0, 0.0])
    path = fp.global_path(p, np.array([-3.5, 0.0, 0.0]), wall_map)
    blind = fp.local_target(path, p, 5.0)
    seen = fp.local_target(path, p, 5.0, wall_map)
    line = lambda q: p + np.linspace(0, 1, 200)[:, None] * (q - p)  # noqa: E731
    assert not wall_map.is_free(line(blind)).all()  # the plain target lies behind the wall
    assert wall_map.is_free(line(seen)).all()
    assert np.min(np.linalg.norm(path - seen, axis=1)) < 0.1 + 1e-9  # still on the path
    assert np.linalg.norm(seen - p) > 0.3  # and ahead of the robot


def test_fan_reuses_its_global_path_until_it_is_blocked(wall_map):
    fp = FanPlanner()
    calls = []
    real = fp.global_path

    def counting(*a, **kw):
        calls.append(1)
        return real(*a, **kw)

    fp.global_path = counting
    goal = [-3.5, 0, 0]
    assert fp.plan(State([-8, 0, 0]), goal, wall_map).ok
    assert fp.plan(State([-7.5, 0, 0]), goal, wall_map).ok
    assert len(calls) == 1  # same goal, path still free: no second A*
    assert fp.plan(State([-7.5, 0, 0]), [-3.5, 1.0, 0], wall_map).ok
    assert len(calls) == 2  # a new goal needs a new A*
    occ = wall_map.occupied_inflated.copy()
    path = fp._last_path[1]
    mid = wall_map.grid.world_to_index(path[len(path) // 2][None])[0]
    occ[mid[0] - 2:mid[0] + 3, mid[1] - 2:mid[1] + 3, :] = True  # block the path
    blocked = PlanningMap.from_occupancy(wall_map.grid, occ, 0.0)
    fp.plan(State([-7.5, 0, 0]), [-3.5, 1.0, 0], blocked)
    assert len(calls) == 3
    off = FanPlanner(FanConfig(reuse_global_path=False))
    off.global_path = counting
    off.plan(State([-8, 0, 0]), goal, wall_map)
    off.plan(State([-8, 0, 0]), goal, wall_map)
    assert len(calls) == 5


def _reference_rollout(fp, p, v, on_ground, pmap):
    """One primitive at a time, from the definitions (the oracle for the vectorised _rollout)."""
    from agrnav.planning.kinodynamic import Edge

    cfg, tau = fp.cfg, fp.cfg.step_s
    u = fp._controls[fp._controls[:, 2] >= 0.0] if on_ground else fp._controls
    n_s = max(8, int(np.ceil(tau * np.sqrt(3.0) * cfg.max_vel_mps / (0.5 * pmap.grid.voxel_m))))
    s = np.linspace(0.0, tau, n_s + 1)[1:]
    out = []
    for uk in u:
        pe, ve = p + v * tau + 0.5 * uk * tau * tau, v + uk * tau
        if np.any(np.abs(ve) > cfg.max_vel_mps + 1e-9) or (np.all(ve == 0.0) and np.all(pe == p)):
            continue
        ground_end = on_ground and uk[2] == 0.0
        if ground_end:
            e = Edge(p.copy(), np.array([v[0], v[1], 0.0]), np.array([uk[0], uk[1], 0.0]), tau, 0)
        elif pe[2] < cfg.ground_z_m:
            if on_ground:
                continue
            e = None  # the landing over the shortest feasible 1, 2 or 3 steps
            for mult in (1, 2, 3):
                cand = Edge(p.copy(), v.copy(), np.array([uk[0], uk[1], 0.0]), mult * tau, 1)
                sm = np.linspace(0.0, mult * tau, mult * n_s + 1)[1:]
                pp, vv, aa = cand.sample(sm)
                # z of the Hermite cubic, unclamped: z(0) = p_z, z'(0) = v_z, z(T) = z'(T) = 0
                t_, z0, w0 = mult * tau, p[2], v[2]
                zc = z0 + w0 * sm + (-3 * z0 - 2 * w0 * t_) * (sm / t_) ** 2 + (2 * z0 + w0 * t_) * (sm / t_) ** 3
                if np.abs(aa[:, 2]).max() <= cfg.max_acc_mps2 + 1e-9 and np.abs(vv).max() <= cfg.max_vel_mps + 1e-9 \
                        and zc.min() >= -1e-9 and pmap.is_free(pp).all():
                    e = cand
                    break
            if e is None:
                continue
            ground_end = True
        else:
            e = Edge(p.copy(), v.copy(), uk.copy(), tau, 0)
        pts, vv, _aa = e.sample(s * e.duration_s / tau)
        t_stop = np.abs(vv[-1]).max() / cfg.max_acc_mps2
        brake = pts[-1] + vv[-1][None, :] * (t_stop * np.array([0.25, 0.5]))[:, None]
        if pmap.is_free(np.vstack([pts, brake])).all():
            out.append((e.kind, e.duration_s, pts[-1], vv[-1], ground_end))
    return out


@pytest.mark.parametrize("p,v,on_ground", [
    ([-8.0, 0.0, 0.0], [0.0, 0.0, 0.0], True),      # at rest on the floor
    ([-6.2, 0.3, 0.0], [1.5, -0.5, 0.0], True),     # driving towards the wall
    ([-5.3, 0.0, 1.4], [0.8, 0.2, 0.0], False),     # above the wall: landings and flights
    ([-4.0, 1.0, 0.25], [1.0, 0.0, -0.4], False),   # sinking past it: too fast to land in one step, lands in two
    ([-4.0, 1.0, 0.11], [1.0, 0.0, -0.45], False),  # just above the floor: every primitive is a landing
    ([-7.0, 1.0, 0.12], [0.0, 0.0, 0.0], False),    # hovering at rest just above the mode threshold
])
def test_vectorised_rollout_equals_one_primitive_at_a_time(wall_map, p, v, on_ground):
    fp = FanPlanner()
    p, v = np.array(p), np.array(v)
    got = fp._rollout(p, v, on_ground, wall_map)
    want = _reference_rollout(fp, p, v, on_ground, wall_map)
    assert len(got) == len(want) > 0
    if p[2] < 0.2 and v[2] < -0.4:
        assert all(e.kind == 1 and ground for e, _pe, _ve, _pts, ground in got)
    if p[2] < 0.2 and not on_ground:
        # Before: only one-step landings, which from rest need 6 z / T^2 = 4.5 m/s^2 at z = 0.12 m,
        # so a robot hovering there had none (it skimmed the floor or hovered until it stalled).
        assert any(e.kind == 1 for e, _pe, _ve, _pts, _g in got)
    for (e, pe, ve, _pts, ground), (kind, dur, pe_w, ve_w, ground_w) in zip(got, want):
        assert e.kind == kind and ground == ground_w and e.duration_s == dur
        np.testing.assert_allclose(pe, pe_w, atol=1e-12)
        np.testing.assert_allclose(ve, ve_w, atol=1e-12)


# ----- regressions of the closed-loop stalls (benchmark seed 0, 20 trials; see the fan.py docstring) -----

@pytest.fixture(scope="module")
def free_map():
    return PlanningMap.from_occupancy(ROOM, np.zeros(ROOM.shape, dtype=bool), 0.1)


def test_fan_lands_from_a_hover_just_above_the_mode_threshold(free_map):
    # Corridor seed 11, room seed 13: airborne at rest at z = 0.12 m, one-step landings need
    # 6 z / T^2 = 4.5 m/s^2 and every descending primitive is a landing, so the chain skimmed the
    # floor in flight (the final shot 2 m before the goal was its only way down) or hovered.
    start, goal = np.array([-7.0, 0.0, 0.12]), np.array([-2.0, 0.0, 0.0])
    res = FanPlanner().plan(State(start), goal, free_map, time_budget_s=60.0)
    assert res.status == PlanStatus.OK, res.message
    tr = res.trajectory
    landings = [e for e in tr.pieces.edges if e.kind == 1]
    assert landings and all(abs(e.sample(np.array([e.duration_s]))[2][0, 2]) <= 2.0 + 1e-9 for e in landings)
    t = np.linspace(0.0, tr.duration_s, 4000)
    p, _v, a = tr.sample(t)
    assert np.abs(a).max() <= 2.0 + 1e-6
    halfway = np.argmax(p[:, 0] >= -4.5)
    assert p[halfway, 2] == 0.0  # down on the floor before half the way (before: still at 0.12 m)
    assert np.linalg.norm(p[-1] - goal) <= 0.3


def _diagonal_wall_map():
    """Full-height cells on a diagonal x-y staircase (i, i) with no inflation: 26-connected A* with
    corner cutting slips through where two blocked cells touch at an edge."""
    occ = np.zeros(ROOM.shape, dtype=bool)
    for k in range(80, 121):
        occ[k, k, :] = True
    return PlanningMap.from_occupancy(ROOM, occ, 0.0)


def test_astar_does_not_cut_corners():
    # Room seed 16: a diagonal move past a blocked edge led from the layer above into a passage
    # free only in the ground layer; no primitive could follow it and the robot hovered there.
    pmap = _diagonal_wall_map()
    start, goal = np.array([0.55, -0.45, 0.0]), np.array([-0.45, 0.55, 0.0])  # either side of the staircase
    path = FanPlanner().global_path(start, goal, pmap)
    assert path.shape[0] > 2
    steps = np.diff(path[1:-1], axis=0)
    dense = np.concatenate([path[i] + np.linspace(0, 1, 50, endpoint=False)[:, None] * (path[i + 1] - path[i])
                            for i in range(len(path) - 1)])
    # a tube of 2 cm around the path is free: no segment passes a blocked cell's edge
    offsets = np.array([[dx, dy, 0.0] for dx in (-0.02, 0.0, 0.02) for dy in (-0.02, 0.0, 0.02)])
    assert pmap.is_free((dense[:, None, :] + offsets[None]).reshape(-1, 3)).all()
    assert np.abs(steps).max() <= 0.1 + 1e-9
    # around the end of the staircase (y > 2.05 or x < -2.05 at some point), not through it
    assert (path[:, 1] > 2.0).any() or (path[:, 0] < -2.0).any()


def test_fan_start_on_the_face_of_a_blocked_cell_is_a_valid_start():
    # Room seed 7: the chain reversed exactly on the face x = -0.6 of an inflated cell; the
    # executor's state there rounded into the blocked cell ((x + 10) / 0.1 = 94.00000000000001),
    # and every replan failed with START_OCCUPIED.
    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[94:100, 80:120, :10] = True  # x -0.6 .. 0.0
    pmap = PlanningMap.from_occupancy(ROOM, occ, 0.0)
    on_face = np.array([-0.5999999999999998, 0.0, 0.0])
    assert not pmap.is_free(on_face)  # the map alone puts it in the blocked cell
    res = FanPlanner().plan(State(on_face), [-3.0, 0.0, 0.0], pmap, time_budget_s=60.0)
    assert res.status == PlanStatus.OK, res.message
    p = res.trajectory.sample(np.linspace(0.0, res.trajectory.duration_s, 500))[0]
    assert np.linalg.norm(p[-1] - [-3.0, 0.0, 0.0]) <= 0.3
    assert p[:, 0].max() <= -0.6 + 1e-9  # it leaves the face, never entering the cell
    inside = FanPlanner().plan(State([-0.598, 0.0, 0.0]), [-3.0, 0.0, 0.0], pmap)
    assert inside.status == PlanStatus.START_OCCUPIED  # 2 mm inside is still inside


@pytest.fixture(scope="module")
def channel_map():
    """Two full-height blocks leaving a ground channel one cell wide (x 0.9 .. 1.0) between them."""
    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[90:109, 88:112, :] = True  # x -1.0 .. 0.9, y -1.2 .. 1.2
    occ[110:130, 88:112, :] = True  # x 1.0 .. 3.0
    return PlanningMap.from_occupancy(ROOM, occ, 0.0)


def test_fan_stuck_at_a_passage_the_primitives_cannot_enter_reroutes(channel_map):
    # Room seed 5: the A* path ran down a passage one cell wide; from x = 0.8825 every lattice
    # position at rest is 0.16 m apart in x, none inside [0.9, 1.0), so the greedy chain dithered
    # beside it for 24 s plans ("step limit") until the episode stalled.
    start, goal = np.array([0.8825, 1.278, 0.0]), np.array([0.95, -4.0, 0.0])
    fp = FanPlanner()
    path = fp.global_path(start, goal, channel_map)
    assert (np.abs(path[:, 0] - 0.95) < 1e-9).sum() > 20  # the A* goes down the channel
    res = fp.plan(State(start), goal, channel_map, time_budget_s=60.0)
    assert res.status == PlanStatus.OK, res.message
    assert "re-routed" in res.message
    p = res.trajectory.sample(np.linspace(0.0, res.trajectory.duration_s, 2000))[0]
    assert channel_map.is_free(p).all()
    assert np.linalg.norm(p[-1] - start) > 2.0  # it moves on (before: it ended where it started)
    q = p[-1]
    for _ in range(8):  # and the receding horizon gets there
        if np.linalg.norm(q - goal) <= 0.3:
            break
        res = fp.plan(State(q), goal, channel_map, time_budget_s=60.0)
        assert res.status == PlanStatus.OK, res.message
        q = res.trajectory.sample(np.array([res.trajectory.duration_s]))[0][0]
    assert np.linalg.norm(q - goal) <= 0.3
    off = FanPlanner(FanConfig(stuck_progress_m=0.0)).plan(State(start), goal, channel_map, time_budget_s=60.0)
    end = off.trajectory.sample(np.array([off.trajectory.duration_s]))[0][0]
    assert off.message == "fan: step limit" and np.linalg.norm(end - start) < 0.5  # the stall it replaces


@pytest.mark.parametrize("goal", ["8,0,0", {"x": 8.0}, [1.0, [2.0, 3.0]], None])
def test_fan_answers_a_goal_that_is_not_three_numbers_with_bad_input(goal):
    from agrnav.grid import GridSpec
    from agrnav.planning import PlanningMap
    from agrnav.planning.fan import FanPlanner
    from agrnav.planning.planner import PlanStatus
    from agrnav.planning.state import State

    g = GridSpec.from_bounds((-2.0, -2.0, 0.0), (2.0, 2.0, 2.0), 0.1)
    pmap = PlanningMap.from_occupancy(g, np.zeros(g.shape, bool), 0.4)
    res = FanPlanner().plan(State([0.0, 0.0, 0.0]), goal, pmap)
    assert res.status == PlanStatus.BAD_INPUT and "goal_m" in res.message


def test_the_astar_in_chunks_expands_what_one_search_would(wall_map, monkeypatch):
    import agrnav.planning.fan_grid as fan

    whole = FanPlanner().global_path(np.array([-8.0, 0, 0]), np.array([-3.5, 2.0, 0]), wall_map)
    monkeypatch.setattr(fan, "ASTAR_CHUNK", 7)  # thousands of chunks
    chunked = FanPlanner().global_path(np.array([-8.0, 0, 0]), np.array([-3.5, 2.0, 0]), wall_map)
    assert whole.shape[0] > 10 and np.array_equal(whole, chunked)


def test_fan_honours_its_budget_inside_the_astar(wall_map, monkeypatch):
    import agrnav.planning.fan_grid as fan

    monkeypatch.setattr(fan, "ASTAR_CHUNK", 1)
    expanded = []
    real = fan._astar_chunk

    def counting(*a):
        out = real(*a)
        expanded.append(out[3])
        return out

    monkeypatch.setattr(fan, "_astar_chunk", counting)
    res = FanPlanner().plan(State([-8, 0, 0]), [-3.5, 0, 0], wall_map, time_budget_s=1e-9)
    assert res.status == PlanStatus.TIMEOUT and "grid A*" in res.message
    assert sum(expanded) == 1  # the deadline was seen after the first chunk, not after the whole search


def test_the_final_check_cuts_the_chain_before_a_primitive_that_clips_between_samples():
    from agrnav.planning.kinodynamic import Edge

    occ = np.zeros(ROOM.shape, dtype=bool)
    occ[100, 100, 0] = True  # one voxel: x in [0, 0.1), y in [0, 0.1), z in [0, 0.1)
    pmap = PlanningMap.from_occupancy(ROOM, occ, 0.0)
    fp = FanPlanner()
    clear = Edge(np.array([-3.0, 0.05, 0.05]), np.array([1.0, 0, 0]), np.zeros(3), 2.0, 0)      # ends at x = -1
    through = Edge(np.array([-1.0, 0.05, 0.05]), np.array([2.0, 0, 0]), np.zeros(3), 1.0, 0)    # crosses the voxel
    # sampled every 0.4 m (a coarse rollout), the crossing edge looks free: its samples miss the voxel
    coarse = through.sample(np.linspace(0.0, 1.0, 6))[0]
    assert pmap.is_free(coarse).all()
    assert fp._verified([clear, through], pmap) == 1 and fp._verified([clear], pmap) == 1
    assert fp._verified([through, clear], pmap) == 0


def test_every_fan_trajectory_is_free_at_fine_spacing(wall_map):
    from agrnav.planning.fan_grid import _free

    fp = FanPlanner()
    for start, goal in (([-8, 0, 0], [-3.5, 0, 0]), ([-8, 2, 0], [-3.5, -2.0, 0]), ([-7, -3, 0], [-2.0, 3.0, 0])):
        res = fp.plan(State(start), goal, wall_map, time_budget_s=10.0)
        assert res.ok
        t = np.linspace(0.0, res.trajectory.duration_s, int(res.trajectory.duration_s / 0.002) + 2)
        assert _free(wall_map, res.trajectory.sample(t)[0]).all()
