import math
from types import SimpleNamespace

import numpy as np
import pytest
from standins import EchoPredictor, FailingPlanner, HopPlanner, RaisingPlanner, StraightPlanner

from agrnav.errors import BadArgumentError
from agrnav.sim.episode import EpisodeConfig, occupancy_config, run_episode
from agrnav.sim.methods import Method
from agrnav.world.primitives import Box, GroundPatch
from agrnav.world.world import World

FAST = EpisodeConfig(timeout_s=20.0)


def _world(prims=(), start=(-8.0, 0.0, 0.0), goal=(8.0, 0.0, 0.0)):
    floor = GroundPatch((-10, -10), (10, 10), 9)
    return World("crafted", 0, (-10, -10, 0), (10, 10, 5), (floor, *prims), start, goal)


def _stable(m):
    return {k: v for k, v in m.items() if not k.startswith("wall_")}


def test_empty_room_straight_drive_succeeds_on_the_ground_with_exact_energy():
    r = run_episode(_world(), Method("s", StraightPlanner(2.0)), FAST, record_trace=True)
    m = r.metrics
    assert m["outcome"] == "success"
    assert m["air_time_s"] == 0.0 and m["takeoffs"] == 0 and m["max_height_m"] == 0.0
    # 16 m at 2 m/s, stopping once within 0.5 m of the goal: 15.5 m, 7.75 s at the ground power
    assert m["time_s"] == pytest.approx(7.75) and m["path_length_m"] == pytest.approx(15.5)
    assert m["energy_j"] == pytest.approx(197.52 * 7.75) and m["avg_power_w"] == pytest.approx(197.52)
    assert m["replans"] >= 4  # the 5 m horizon forces replans, plus the 1 s period
    tr = r.trace
    assert tr["p_m"].shape == (len(tr["t_s"]), 3) and (tr["mode"] == 0).all()
    assert tr["known_xy"].any()


def test_driving_into_a_wall_is_a_collision_against_the_world():
    wall = Box((0.0, -10, 0), (0.2, 10, 1.0), 13)
    m = run_episode(_world([wall]), Method("s", StraightPlanner(2.0)), FAST).metrics
    assert m["outcome"] == "collision"
    # the body (radius 0.3) touches the wall's face x = 0 when the robot reaches x = -0.3
    assert m["time_s"] == pytest.approx((8.0 - 0.3) / 2.0, abs=0.051)


def test_flying_over_the_wall_counts_take_off_and_air_energy():
    wall = Box((0.0, -10, 0), (0.2, 10, 1.0), 13)
    m = run_episode(_world([wall]), Method("h", HopPlanner(2.0)), FAST).metrics
    assert m["outcome"] == "success" and m["takeoffs"] == 1
    assert m["air_time_s"] > 0 and m["fly_time_s"] > 0
    assert m["energy_j"] == pytest.approx(197.52 * m["ground_time_s"] + 532.07 * m["hover_time_s"]
                                          + 987.61 * m["fly_time_s"])
    assert m["avg_power_w"] > 197.52


def test_planner_failure_and_crash_end_the_episode_without_raising():
    m = run_episode(_world(), Method("f", FailingPlanner()), FAST).metrics
    assert m["outcome"] == "planner_failure" and m["plan_failures"] == FAST.max_plan_failures
    m = run_episode(_world(), Method("r", RaisingPlanner()), FAST).metrics
    assert m["outcome"] == "crash" and "boom" in m["error"]


def test_timeout():
    m = run_episode(_world(), Method("s", StraightPlanner(0.5)), EpisodeConfig(timeout_s=2.0)).metrics
    assert m["outcome"] == "timeout" and m["time_s"] == pytest.approx(2.0)


def test_episode_is_deterministic_and_perception_runs_at_its_rate():
    w = _world([Box((2.0, -1, 0), (3.0, 1, 0.8), 1)], start=(-8.0, 3.0, 0.0), goal=(8.0, 3.0, 0.0))
    cfg = EpisodeConfig(timeout_s=20.0, perception_period_s=0.5)
    pred = EchoPredictor()
    a = run_episode(w, Method("e", StraightPlanner(2.0), predictor=pred, update_rule="query"), cfg).metrics
    b = run_episode(w, Method("e", StraightPlanner(2.0), predictor=EchoPredictor(), update_rule="query"), cfg).metrics
    assert _stable(a) == _stable(b)
    assert a["outcome"] == "success"
    # one call 0.05 s (the latency) before each 0.5 s tick: steps 9, 19, ... of 0.05 s
    steps = int(round(a["time_s"] / 0.05))
    assert a["perception_calls"] == pred.calls == steps // 10 > 0


def test_evidence_scaling_keeps_the_parents_time_to_occupied():
    from agrnav.mapping.occupancy import logit

    o30 = EpisodeConfig().occupancy
    o5 = occupancy_config(EpisodeConfig(camera_period_s=0.2, evidence_rate_hz=30.0))
    assert logit(o5.p_hit) == pytest.approx(6 * logit(o30.p_hit))
    assert logit(o5.p_miss) == pytest.approx(6 * logit(o30.p_miss))
    assert occupancy_config(EpisodeConfig(evidence_rate_hz=0.0)).p_hit == o30.p_hit


def test_incremental_planning_maps_equal_a_global_recompute():
    from agrnav.grid import GridSpec
    from agrnav.mapping.esdf import signed_distance
    from agrnav.mapping.inflation import inflate
    from agrnav.sim.planning_maps import PlanningMaps as _PlanningMaps

    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (40, 36, 12))
    cfg = EpisodeConfig(inflation_m=0.4, esdf_max_distance_m=1.0)
    maps = _PlanningMaps(grid, cfg)
    rng = np.random.default_rng(4)
    occ = np.zeros(grid.shape, bool)
    for _ in range(4):
        lo = rng.integers(0, [30, 26, 6])
        occ = occ.copy()
        occ[lo[0]:lo[0] + 8, lo[1]:lo[1] + 8, lo[2]:lo[2] + 5] ^= rng.random((8, 8, 5)) < 0.2
        maps.refresh(occ)
        assert np.array_equal(maps.inflated, inflate(occ, 0.1, 0.4, cfg.body_rise_m, cfg.map_walls))
        assert np.allclose(maps.esdf.distance, signed_distance(occ, 0.1, 1.0), atol=1e-6)
        # the gather test against the raw grid agrees with the dilated map at random points
        pts = rng.uniform([0, 0, 0], [4.0, 3.6, 1.2], size=(200, 3))
        for p in pts[:40]:
            assert maps.blocked(p[None], occ) == maps.blocked(p[None])


def test_local_refresh_leaves_far_changes_pending():
    from agrnav.grid import GridSpec
    from agrnav.sim.planning_maps import PlanningMaps as _PlanningMaps

    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (200, 20, 10))
    maps = _PlanningMaps(grid, EpisodeConfig(local_box_half_m=2.0))
    occ = np.zeros(grid.shape, bool)
    occ[10, 10, 2] = True   # near the robot
    occ[180, 10, 2] = True  # 17 m away
    maps.refresh(occ, center_m=(1.0, 1.0, 0.0))
    assert maps.inflated[10, 10, 2] and not maps.inflated[180, 10, 2]
    maps.refresh(occ, center_m=(17.5, 1.0, 0.0))
    assert maps.inflated[180, 10, 2]


def test_a_robot_that_stops_moving_ends_as_a_stalled_timeout():
    cfg = EpisodeConfig(timeout_s=60.0, stall_time_s=2.0, stall_dist_m=0.5)
    m = run_episode(_world(), Method("s", StraightPlanner(0.02)), cfg).metrics
    assert m["outcome"] == "timeout" and m["error"].startswith("stalled")
    assert m["time_s"] == pytest.approx(2.0)


def test_a_newly_seen_obstacle_on_the_trajectory_stops_the_robot_before_it():
    from standins import CarefulStraightPlanner

    # a tall box 9 m ahead: invisible from the start (the camera sees 5 m), seen on the way
    box = Box((1.0, -1.0, 0.0), (1.6, 1.0, 2.5), 13)
    m = run_episode(_world([box]), Method("c", CarefulStraightPlanner(2.0, horizon_m=20.0)), FAST,
                    record_trace=True)
    assert m.metrics["outcome"] == "planner_failure"
    assert m.metrics["blocked_replans"] >= 1 and m.metrics["replans"] >= 1
    x_end = m.trace["p_m"][-1, 0]
    # it stopped once the box came into the camera's 5 m range, well before touching it: 4-5.5 m before its face
    face_x = box.min_m[0]
    assert face_x - 5.5 < x_end < face_x - 4.0


@pytest.mark.parametrize("rule", ["query", "merge"])
def test_observed_free_space_beats_any_prediction(rule):
    from agrnav.mapping.occupancy import OccupancyMap
    from agrnav.sim.episode import map_grid
    from agrnav.sim.perception_step import window_grid
    from agrnav.sim.planning_maps import PredictionState as _PredictionState
    from agrnav.world.camera import CameraConfig, CameraPose, DepthCamera

    w = _world([Box((2.0, -1, 0), (3.0, 1, 1.0), 1)])
    cfg = EpisodeConfig()
    grid = map_grid(w, cfg)
    omap = OccupancyMap(grid, occupancy_config(cfg))
    cam = DepthCamera(CameraConfig(stride_px=8))
    for yaw in (0.0, np.pi):  # free space seen looking +x, then a frame looking the other way
        cap = cam.capture(w, CameraPose((-1.0, 0.0, 0.3), yaw, 0.0))
        omap.integrate(cap.points_m, cap.origin_m, cap.classes)
    win = window_grid(grid, (-1.0, 0.0), 0.2, (64, 64, 16), -0.2)
    everything = np.ones(win.shape, bool)
    for wins in (True, False):
        ps = _PredictionState(grid, rule, 0.5, observed_free_wins=wins)
        ps.apply(SimpleNamespace(window=win, occupied=everything, classes=np.full(win.shape, 9, np.uint8)),
                 omap, np.array([-1.0, 0.0, 0.0]))
        occ = ps.combined(omap)
        free = omap.free_observed()
        assert free.any() and occ.any()
        assert (not (occ & free).any()) == wins
        assert (occ >= omap.occupied()).all()  # observed obstacles stay


def test_phantom_predictions_fall_back_to_the_observed_map():
    from standins import CarefulStraightPlanner, PhantomPredictor

    def run(fallback):
        method = Method("p", CarefulStraightPlanner(2.0, horizon_m=20.0), predictor=PhantomPredictor(),
                        update_rule="query")
        # fallback_keep_m = 0: the observed map alone (this predictor also fills the space next to the robot)
        return run_episode(_world(), method, EpisodeConfig(timeout_s=20.0, prediction_fallback=fallback,
                                                           fallback_keep_m=0.0), record_trace=True)

    # the paper's rule: once the first prediction is in (t = 1 s), the predicted wall of unseen space
    # admits no trajectory and the robot stops, 14 m short of the goal
    strict = run(False)
    assert strict.metrics["outcome"] == "planner_failure" and strict.metrics["fallback_plans"] == 0
    assert strict.trace["p_m"][-1, 0] < -5.0
    # with the fallback it drives the empty room on what it observed; the trajectory it follows is
    # checked against the observed map, so the phantoms ahead do not stop it at every step
    m = run(True)
    assert m.metrics["outcome"] == "success", m.metrics["error"]
    assert m.metrics["fallback_plans"] >= 1 and m.metrics["blocked_replans"] == 0
    assert len(m.trace["fallback_t_s"]) == m.metrics["fallback_plans"]
    assert "fallback_OK" in m.metrics["plan_statuses"]
    assert m.metrics["air_time_s"] == 0.0


def test_no_fallback_when_the_predicted_map_admits_a_path():
    from standins import CarefulStraightPlanner

    method = Method("e", CarefulStraightPlanner(2.0, horizon_m=20.0), predictor=EchoPredictor(),
                    update_rule="query")
    m = run_episode(_world(), method, FAST, record_trace=True)
    assert m.metrics["outcome"] == "success" and m.metrics["fallback_plans"] == 0
    assert len(m.trace["fallback_t_s"]) == 0


def test_a_planner_that_raises_on_the_fallback_call_is_a_crash():
    class FailsThenRaises(FailingPlanner):
        calls = 0

        def plan(self, start, goal_m, pmap, time_budget_s=None):
            self.calls += 1
            if self.calls == 2:  # the fallback call on the observed map
                raise RuntimeError("fallback boom")
            return super().plan(start, goal_m, pmap, time_budget_s)

    planner = FailsThenRaises()
    m = run_episode(_world(), Method("x", planner, predictor=EchoPredictor(), update_rule="query"), FAST).metrics
    assert m["outcome"] == "crash" and "fallback boom" in m["error"] and "test_episode.py" in m["error"]
    assert planner.calls == 2 and m["plan_statuses"] == "NO_PATH:1"


def test_fallback_occupancy_keeps_exactly_the_predictions_near_the_robot():
    from agrnav.grid import GridSpec
    from agrnav.sim.planning_maps import fallback_occupancy as _fallback_occupancy

    grid = GridSpec((-2.0, -3.0, 0.0), 0.1, (40, 50, 6))
    rng = np.random.default_rng(0)
    observed = rng.random(grid.shape) < 0.05
    predicted = observed | (rng.random(grid.shape) < 0.3)
    robot = np.array([-0.37, -1.12, 0.2])
    for keep in (0.0, 0.35, 1.5, 10.0):
        out = _fallback_occupancy(grid, observed.copy(), predicted, robot, keep)
        # brute force: every voxel centre, its x-y distance to the robot
        ijk = np.stack(np.meshgrid(*[np.arange(n) for n in grid.shape], indexing="ij"), axis=-1)
        centres = np.asarray(grid.origin_m) + (ijk + 0.5) * grid.voxel_m
        near = np.hypot(centres[..., 0] - robot[0], centres[..., 1] - robot[1]) <= keep
        np.testing.assert_array_equal(out, observed | (predicted & near))


@pytest.mark.parametrize("kw", [{"fallback_keep_m": -0.1}, {"fallback_keep_m": float("nan")}, {"dt_s": 0.0},
                                {"inflation_m": -1.0}, {"max_plan_failures": 0}])
def test_bad_episode_settings_are_named(kw):
    with pytest.raises(BadArgumentError, match=next(iter(kw))):
        EpisodeConfig(**kw)


def test_a_recorder_sees_every_perception_call_and_changes_nothing():
    from agrnav.sim.methods import make_method
    from agrnav.world.generators import make_world

    world, cfg = make_world("corridor", 0), EpisodeConfig(timeout_s=5.0)
    samples = []
    with_rec = run_episode(world, make_method("zhang"), cfg, recorder=samples.append).metrics
    without = run_episode(world, make_method("zhang"), cfg).metrics
    drop = {k for k in with_rec if k.startswith("wall_")}
    assert {k: v for k, v in with_rec.items() if k not in drop} == {k: v for k, v in without.items() if k not in drop}
    # zhang has no network: the recorder is still called on the perception schedule, and nothing is scored
    ticks = [round(s.t_s / cfg.dt_s) for s in samples]
    lat = int(np.ceil(cfg.perception_latency_s / cfg.dt_s - 1e-9))
    every = int(round(cfg.perception_period_s / cfg.dt_s))
    assert len(ticks) >= 4 and all((t + lat) % every == 0 for t in ticks)
    assert all(s.prediction is None for s in samples)
    assert without["perception_calls"] == 0 and without["unobs_tp"] == without["unobs_fp"] == 0
    assert without["unobs_precision"] is None and without["unobs_recall"] is None


def test_phantom_predictions_as_a_cost_never_close_the_way():
    """EpisodeConfig.prediction_cost_per_s: a predictor that fills the whole window stops the real planner
    under the paper's rule (no fallback); as a cost it steers but closes nothing, so the robot crosses the
    empty room with no fallback plan, and every plan saw the phantoms as a positive soft cost."""
    from standins import PhantomPredictor

    from agrnav.sim.methods import make_method

    class Recording:
        def __init__(self, inner):
            self.inner, self.soft_max = inner, []

        def plan(self, start, goal, pmap, time_budget_s=None):
            self.soft_max.append(0.0 if pmap.soft_cost is None else float(pmap.soft_cost.max()))
            return self.inner.plan(start, goal, pmap, time_budget_s)

    def run(**kw):
        planner = Recording(make_method("agrnav_nopred").planner)
        method = Method("p", planner, predictor=PhantomPredictor(), update_rule="query")
        return run_episode(_world(), method, EpisodeConfig(timeout_s=25.0, prediction_fallback=False, **kw)), planner

    strict, _ = run()
    assert strict.metrics["outcome"] == "planner_failure"
    soft, planner = run(prediction_cost_per_s=20.0)
    assert soft.metrics["outcome"] == "success", soft.metrics["error"]
    assert soft.metrics["fallback_plans"] == 0
    assert max(planner.soft_max) == pytest.approx(20.0)


def test_commitment_keeps_one_of_two_equal_ways_instead_of_switching_every_replan():
    from standins import ZigzagPlanner

    runs = {}
    for margin in (None, 0.1):
        r = run_episode(_world(), Method("z", ZigzagPlanner(margin, side_m=2.0)), FAST, record_trace=True)
        runs[margin] = (r.metrics, r.trace["p_m"][:, 1])
    (m0, y0), (m1, y1) = runs[None], runs[0.1]
    assert m0["outcome"] == m1["outcome"] == "success"
    # always the newest plan: the robot weaves from one side to the other
    assert m0["kept_plans"] == 0 and y0.max() > 0.5 and y0.min() < -0.25
    # committed: the plans towards the other side are refused, the robot stays on the first one's side
    assert m1["kept_plans"] >= 2 and y1.min() > -1e-9 and y1.max() > 1.5
    assert m1["path_length_m"] < m0["path_length_m"]


def test_commitment_never_keeps_a_trajectory_that_meets_a_newly_seen_obstacle():
    from standins import StraightThenHopPlanner

    # a low wall 9 m ahead, seen on the way; the first trajectory drives into it, the planner would keep anything
    wall = Box((1.0, -10, 0), (1.4, 10, 1.0), 13)
    m = run_episode(_world([wall]), Method("k", StraightThenHopPlanner(2.0)), FAST).metrics
    assert m["outcome"] == "success" and m["takeoffs"] == 1 and m["blocked_replans"] >= 1


@pytest.mark.parametrize("land_x, prompt", [(2.0, 1), (6.0, 0)])
def test_the_air_time_after_the_last_obstacle_is_timed_against_the_least_descent(land_x, prompt):
    from standins import HopAndLandPlanner

    wall = Box((0.0, -10, 0), (0.2, 10, 1.0), 13)
    m = run_episode(_world([wall]), Method("h", HopAndLandPlanner(land_x)), FAST).metrics
    assert m["outcome"] == "success" and m["landings"] == m["takeoffs"] == 1 and m["flights_over_nothing"] == 0
    # last over the wall when the body (radius 0.3) leaves x = 0.5 at 1.5 m, level; then across to the ramp at
    # land_x - 1 (2 m/s) and down the ramp (1.80 m at 2 m/s) until z < 0.1 m: 14/15 of it
    ramp_s = math.hypot(1.0, 1.5) / 2.0
    want = (land_x - 1.0 - 0.5) / 2.0 + ramp_s * 14.0 / 15.0
    assert want <= m["landing_after_s"] <= want + 2 * FAST.dt_s + 1e-9
    # the least time to rest on the floor from 1.5 m at rest with 2 m/s^2: 2 sqrt(1.5 / 2)
    assert m["landing_min_s"] == pytest.approx(2.0 * math.sqrt(1.5 / 2.0))
    assert m["prompt_landings"] == prompt


def test_a_flight_over_nothing_is_counted_apart():
    from standins import HopAndLandPlanner

    m = run_episode(_world(), Method("h", HopAndLandPlanner(2.0)), FAST).metrics
    assert m["landings"] == m["flights_over_nothing"] == 1
    assert m["landing_after_s"] == m["landing_min_s"] == 0.0 and m["prompt_landings"] == 0
    # its air time: up 1.5 m and across 9 m at 2 m/s, then down the ramp to z < 0.1 m
    want = 1.5 / 2.0 + 9.0 / 2.0 + math.hypot(1.0, 1.5) / 2.0 * 14.0 / 15.0
    assert want - FAST.dt_s - 1e-9 <= m["air_over_nothing_s"] <= want + FAST.dt_s + 1e-9
    assert m["air_over_nothing_s"] == pytest.approx(m["air_time_s"], abs=FAST.dt_s + 1e-9)


def test_a_flight_that_reaches_the_goal_in_its_descent_is_closed_there():
    wall = Box((0.0, -10, 0), (0.2, 10, 1.0), 13)
    r = run_episode(_world([wall]), Method("h", HopPlanner(2.0)), FAST, record_trace=True)
    m, t, p = r.metrics, r.trace["t_s"], r.trace["p_m"]
    assert m["outcome"] == "success" and m["landings"] == m["takeoffs"] == 1 and p[-1, 2] > 0.1
    # from the last sample within the body's radius (0.3 m) of the wall's far face (x = 0.2) to the end
    last_over = t[np.nonzero(p[:, 0] < 0.5 - 1e-9)[0][-1]]
    assert m["landing_after_s"] == pytest.approx(t[-1] - last_over)
    assert m["landing_min_s"] == pytest.approx(2.0 * math.sqrt(1.5 / 2.0)) and m["prompt_landings"] == 0


def test_a_led_window_lies_ahead_of_the_robot_in_every_perception_call():
    """EpisodeConfig.window_lead_m: every window the loop hands its network is centred lead metres from the
    robot towards the goal (within half a window voxel of the snap), and the robot stays inside it."""
    from agrnav.sim.methods import make_method
    from agrnav.world.generators import make_world

    world = make_world("square_room", 0)
    cfg = EpisodeConfig(timeout_s=4.0, window_lead_m=5.0)
    samples = []
    run_episode(world, make_method("zhang"), cfg, recorder=samples.append)
    assert len(samples) >= 3
    goal = np.asarray(world.goal_m, dtype=float)
    for s in samples:
        w = s.views.window
        centre = w.origin[:2] + w.size_m[:2] / 2
        p = np.asarray(s.position_m, dtype=float)[:2]
        ahead = (goal[:2] - p) / np.linalg.norm(goal[:2] - p)
        assert np.all(np.abs(centre - (p + 5.0 * ahead)) <= cfg.window_voxel_m / 2 + 1e-9)
        assert np.all(p > w.origin[:2]) and np.all(p < w.origin[:2] + w.size_m[:2])


@pytest.mark.parametrize("lead", [-0.1, 6.5, float("nan"), True])
def test_a_window_lead_beyond_half_the_window_is_refused(lead):
    with pytest.raises(BadArgumentError, match="window_lead_m"):
        EpisodeConfig(window_lead_m=lead)


def test_the_first_plan_waits_for_the_first_prediction():
    """EpisodeConfig.first_prediction_before_plan: the robot stands one latency at the start, and its first plan
    is made on a map that already holds the perfect window's obstacle hidden behind a tall box; without it the
    first plan (t = 0) is made on the first frame alone, and the periodic schedule is otherwise unchanged."""
    from dataclasses import replace

    from agrnav.sim.methods import make_method

    front = Box((-5.0, -1.0, 0.0), (-4.6, 1.0, 2.0), 1)  # tall, right ahead of the start: hides what lies behind
    hidden = Box((-3.0, -0.5, 0.0), (-2.4, 0.5, 1.0), 1)  # inside the first window (6.4 m each side of the start)
    w = _world([front, hidden])
    oracle = make_method("oracle_window")

    class Spy:  # the oracle's own planner, noting at each call whether the hidden box blocks its map
        def __init__(self):
            self.calls = []

        def __getattr__(self, name):
            return getattr(oracle.planner, name)

        def plan(self, start, goal, pmap, time_budget_s=None):
            ijk = pmap.grid.world_to_index(np.array([[-2.7, 0.0, 0.5]]))[0]
            self.calls.append(bool(pmap.occupied_inflated[tuple(ijk)]))
            return oracle.planner.plan(start, goal, pmap, time_budget_s)

    rows = {}
    for flag in (False, True):
        spy = Spy()
        m = replace(oracle, planner=spy)
        cfg = EpisodeConfig(timeout_s=3.0, first_prediction_before_plan=flag)
        r = run_episode(w, m, cfg, record_trace=True)
        rows[flag] = (spy.calls, r.trace["replan_t_s"], r.metrics["perception_calls"])
    (calls_off, t_off, n_off), (calls_on, t_on, n_on) = rows[False], rows[True]
    assert t_off[0] == 0.0 and not calls_off[0]  # planned at once, the hidden box unknown
    assert math.isclose(t_on[0], EpisodeConfig().perception_latency_s) and calls_on[0]
    assert n_on == n_off + 1  # one more call, on the first frame; the periodic ones stay where they were
