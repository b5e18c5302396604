"""One closed-loop navigation episode: sense, predict, update the map, plan, track, meter energy.

AGRNav paper, section V (simulation protocol of Table 1) and the system of its Fig. 2: depth
frames are fused into an occupancy map, a network completes the occluded scene in a robot-centred
window, the prediction enters the map through the method's update rule, the ESDF is refreshed
locally, and the hierarchical planner replans every second (the parents' rate,
docs/facts.md) and whenever the
current trajectory meets a newly known obstacle. The robot tracks the trajectory; its body is
checked against the ground-truth world, never the map.

One step of `dt_s` (sim time), in order:
1. camera (every `camera_period_s`): a depth frame from the camera `camera_height_m` above the
   robot, looking along its heading, fused into the log-odds map; rays with no return carve free
   space up to the range. The sim renders 5 Hz, not the parents' 30 Hz, to stay fast; each frame
   carries 30 Hz-worth of log-odds evidence (`evidence_rate_hz`, see `occupancy_config`) so an
   obstacle still needs the parents' 0.2 s to appear.
2. perception (methods with a network, every `perception_period_s`): the 64 x 64 x 16 window at
   0.2 m around the robot (agrnav.sim.perception_step) from the observed map (or the last frame),
   through the network. Latency: a prediction started at t from the map as it was at t becomes
   usable at t + latency, `latency_mode="configured"` (default, deterministic) using
   `perception_latency_s` = 0.05 s (the paper's 20 FPS), `"measured"` the network's wall clock
   here (realistic, not reproducible bit for bit). It is scheduled `latency` before each periodic
   replan, so that replan sees it; until then the planner sees the previous prediction. With
   `first_prediction_before_plan` one more call runs on the first frame and the robot stands until it is
   usable, so the first plan is made with a prediction. Usable predictions are written by the method's
   update rule (query or merge, identical layers).
3. check: after new map data, the rest of the current trajectory is tested against the occupied
   voxels (observed, plus predicted) grown by `inflation_m`; a hit triggers a replan.
4. replan (periodic every `replan_period_s` on the sim clock, or triggered by 3, or when the
   trajectory ran out): ESDF and inflation refreshed in the box around the robot, the planner
   called from the trajectory's reference state. For a method with a network, a failure on the
   map with predictions is followed by a plan on the observed map alone (`prediction_fallback`;
   `fallback_keep_m` > 0 also keeps the predictions that close to the robot): predictions are
   guesses about unseen space, and phantom ones must not wall the robot in; such a trajectory is
   checked against that map until a replan with predictions succeeds.
   Failure keeps the old trajectory while it is
   still clear, else the robot stops (hovers if airborne); attempts repeat every `plan_retry_s`;
   `max_plan_failures` in a row with nothing to follow end the episode as `planner_failure`. A
   planner that raises ends it as `crash`. Planning takes no sim time (its wall clock is
   reported), as in the parents' simulator where the replan runs between two control ticks.
5. track and meter: the robot follows the reference (agrnav.sim.robot), its body swept against
   the world (collision ends the episode), energy = power of the mode (agrnav.sim.energy) x dt.
Success: within `goal_tolerance_m` of the goal; `timeout` after `timeout_s` of sim time.

Everything runs on the sim clock and draws no random numbers, so a world and a method give the
same metrics on every run and every worker count (configured latency, planners on node budgets);
stage wall-clock times are reported as `wall_<stage>_s` but never feed back.

The code follows the steps: one function per stage (`_sense`, `_perceive`, `_needs_replan`, `_replan`,
`_track`) over one `EpisodeState` (agrnav.sim.episode_state, with the row it reports), called in that
order by `run_episode`; the settings are in
agrnav.sim.episode_config, the maps the planner reads in agrnav.sim.planning_maps.
"""

from __future__ import annotations

import math
import time
import traceback
from pathlib import Path

import numpy as np

from agrnav.planning.planner import PlanStatus
from agrnav.sim.energy import Mode
from agrnav.sim.episode_config import EpisodeConfig, map_grid, occupancy_config
from agrnav.sim.episode_state import (
    STAGES,
    EpisodeResult,
    EpisodeState,
    Following,
    MapTrace,
    PerceptionSample,
    episode_metrics,
    episode_trace,
    ticks,
)
from agrnav.sim.planning_maps import (
    PlanningMaps,
    PredictionState,
    fallback_occupancy,
    fallback_planning_map,
    planning_map,
    prediction_expiry_frames,
    with_local_box,
)

__all__ = ["OUTCOMES", "STAGES", "EpisodeConfig", "EpisodeResult", "PerceptionSample", "map_grid", "occupancy_config",
           "plan_once", "run_episode"]

#: Outcomes of an episode (the runner adds `error` and `trial_timeout`).
OUTCOMES = ("success", "collision", "planner_failure", "timeout", "crash")
#: The status name of a usable plan (planners may bring their own enum; its member names count).
_OK = PlanStatus.OK.name


def plan_once(planner, start, goal_m, pmap) -> tuple[object, str, str | None]:
    """(result, status name, None), or (None, "CRASH", message naming the error and where it was raised)
    when the planner raises: a raising planner ends the episode as 'crash', it never escapes."""
    try:
        res = planner.plan(start, goal_m, pmap)
    except Exception as e:  # noqa: BLE001 - any planner error is the episode's outcome, not ours
        where = traceback.extract_tb(e.__traceback__)[-1]
        return None, "CRASH", f"{type(e).__name__}: {e!r} at {Path(where.filename).name}:{where.lineno} ({where.name})"
    return res, getattr(res.status, "name", str(res.status)), None



def _start(world, method, cfg: EpisodeConfig, record_trace: bool, recorder=None) -> EpisodeState:
    from agrnav.mapping.occupancy import OccupancyMap
    from agrnav.sim.energy import EnergyModel, Mode
    from agrnav.sim.robot import RobotState
    from agrnav.world.camera import CameraConfig, DepthCamera

    cfg = with_local_box(cfg, method.planner)  # the refreshed box follows the planner's horizon
    grid = map_grid(world, cfg)
    # No prediction within the search's inflation (+ one voxel) of the robot: the robot stands there
    # collision-free, and a predicted voxel that close would put its own start inside the inflated
    # map and freeze it (START_OCCUPIED) on a guess the robot's presence already contradicts.
    prediction = (PredictionState(grid, method.update_rule, cfg.inflation_m + grid.voxel_m, cfg.observed_free_wins)
                  if method.predictor is not None else None)
    dt = cfg.dt_s
    stall_every = ticks(1.0, dt)
    ep = EpisodeState(
        world=world, method=method, cfg=cfg, grid=grid, omap=OccupancyMap(grid, occupancy_config(cfg)),
        camera=DepthCamera(CameraConfig(stride_px=cfg.camera_stride_px)), meter=EnergyModel(cfg.energy),
        maps=PlanningMaps(grid, cfg), prediction=prediction, goal=np.asarray(world.goal_m, dtype=float),
        robot=RobotState(np.asarray(world.start_m, dtype=float), np.zeros(3)), yaw=float(world.start_yaw_rad),
        record_trace=record_trace, recorder=recorder, cam_every=ticks(cfg.camera_period_s, dt),
        perc_every=ticks(cfg.perception_period_s, dt), replan_every=ticks(cfg.replan_period_s, dt),
        retry_every=ticks(cfg.plan_retry_s, dt), max_steps=int(math.ceil(cfg.timeout_s / dt)),
        stall_every=stall_every, stall_n=max(1, int(round(cfg.stall_time_s / (stall_every * dt)))),
        lat_steps=int(math.ceil(cfg.perception_latency_s / dt - 1e-9)), prev_mode=int(Mode.GROUND),
        maps_trace=MapTrace(grid) if record_trace else None)
    ep.history.append(ep.robot.position_m.copy())
    if getattr(method.predictor, "needs_world", False):  # the ground-truth oracles (agrnav.sim.oracle)
        method.predictor.bind_world(world)
        if method.predictor.whole_world:
            prediction.know_world(method.predictor)
            # known everywhere, so refreshed everywhere: the search's air-time bound reads the whole map
            ep.maps.refresh(prediction.combined(ep.omap), None,
                            ep.omap.blocked() if ep.maps.observed is not None else None)
    return ep


# ----- 1. sense --------------------------------------------------------------------------------
def _sense(ep: EpisodeState) -> bool:
    """A depth frame (every camera period), fused into the observed map; True when one was taken."""
    from agrnav.sim.depth_fusion import frame_points
    from agrnav.world.camera import CameraPose

    if ep.step % ep.cam_every != 0:
        return False
    t0 = time.perf_counter()
    cam_pos = ep.robot.position_m + np.array([0.0, 0.0, ep.cfg.camera_height_m])
    rays = ep.camera.cast(ep.world, CameraPose(tuple(cam_pos), ep.yaw, 0.0))
    # Hits pushed into the surfaces they hit, rays without a return carving free space up to the
    # range (agrnav.sim.depth_fusion: the rule `agrnav replay` applies to recorded frames too).
    pts, cls, ep.last_points = frame_points(rays)
    t1 = time.perf_counter()
    ep.omap.integrate(pts, rays.origin_m, cls)
    ep.wall["camera"] += t1 - t0
    ep.wall["fusion"] += time.perf_counter() - t1
    ep.n.camera_frames += 1
    return True


# ----- 2. perceive -----------------------------------------------------------------------------
def _perceive(ep: EpisodeState) -> bool:
    """Start the network on the robot-centred window when due (and hand the call to the recorder),
    score its output on never-observed space against the ground truth, and write every prediction
    whose latency has passed through the method's update rule; True when the map changed."""
    from agrnav.sim.perception_step import episode_window, predict_views, unobserved_scores

    pred, cfg = ep.prediction, ep.cfg
    if getattr(ep.method.predictor, "whole_world", False):
        return False
    # Scheduled `latency` ahead of the replanning clock, so a periodic replan meets a fresh prediction.
    due = (ep.step + ep.lat_steps) % ep.perc_every == 0
    first = ep.step == 0 and pred is not None and cfg.first_prediction_before_plan
    if (pred is not None or ep.recorder is not None) and (due or first):
        t0 = time.perf_counter()
        views, views_at = episode_window(ep.grid, ep.omap, ep.robot.position_m, cfg, ep.last_points, ep.goal)
        window = views.window
        wp = None
        if pred is not None:
            wp = predict_views(ep.method.predictor, views, views_at, ep.grid, cfg, started_s=ep.step * ep.dt)
            ep.n.perception_calls += 1
            lat = wp.wall_s if cfg.latency_mode == "measured" else cfg.perception_latency_s
            ep.pending.append((ep.step + int(math.ceil(lat / ep.dt - 1e-9)), wp))
        ep.wall["perception"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        truth, classes = ep.world.voxelize(window)
        if wp is not None:
            scored = wp.occupied if wp.coarse is None else wp.coarse  # at the network's resolution
            tp, fp, fn = unobserved_scores(scored, truth, views.observed, views.inside, views.floor_layers)
            ep.n.unobs_tp += tp
            ep.n.unobs_fp += fp
            ep.n.unobs_fn += fn
        if ep.recorder is not None:
            def at_voxel(voxel_m: float):
                v = views_at(voxel_m)
                return (v, *ep.world.voxelize(v.window))

            ep.recorder(PerceptionSample(views, truth, classes, ep.step * ep.dt, ep.robot.position_m.copy(),
                                         ep.yaw, wp, at_voxel))
        ep.wall["score"] += time.perf_counter() - t0
    if not (ep.pending and ep.pending[0][0] <= ep.step):
        return False
    t0 = time.perf_counter()
    expire = prediction_expiry_frames(cfg)
    while ep.pending and ep.pending[0][0] <= ep.step:
        pred.apply(ep.pending.pop(0)[1], ep.omap, ep.robot.position_m, expire)
    ep.wall["update"] += time.perf_counter() - t0
    return True


# ----- 3. check --------------------------------------------------------------------------------
def _occupancy_followed(ep: EpisodeState, observed: np.ndarray) -> np.ndarray:
    """The occupancy the current trajectory was planned on, as it is now (`observed` = the map's
    blocked voxels, not modified)."""
    omap, pred, cfg = ep.omap, ep.prediction, ep.cfg
    if pred is None:
        return observed
    if ep.on_fallback:  # what the fallback planned on (the predictions only when some are kept)
        if cfg.fallback_keep_m <= 0:
            return observed
        return fallback_occupancy(ep.grid, observed.copy(), pred.combined(omap, observed), ep.robot.position_m,
                                  cfg.fallback_keep_m)
    return pred.combined(omap, observed)


def _rest_blocked(ep: EpisodeState) -> bool:
    """Whether the rest of the current trajectory meets what is known now (on the map it was planned on)."""
    t0 = time.perf_counter()
    observed = ep.omap.blocked()
    split = ep.prediction is not None and ep.maps.observed is not None  # predictions have their own margin
    hit = ep.maps.blocked(ep.traj.rest(ep.step), _occupancy_followed(ep, observed), observed if split else None)
    ep.wall["check"] += time.perf_counter() - t0
    return hit


def _needs_replan(ep: EpisodeState, changed: bool) -> bool:
    """Periodic replan, no trajectory, its end reached, or its rest meets something we now know; the first plan
    waits for the first prediction (EpisodeConfig.first_prediction_before_plan)."""
    if ep.traj is None and ep.n.replans == 0 and ep.pending and ep.cfg.first_prediction_before_plan:
        return False
    if ep.traj is None or ep.step % ep.replan_every == 0:
        return True
    if ep.traj.finished(ep.step):
        return True
    if not changed:
        return False
    hit_rest = _rest_blocked(ep)
    if hit_rest:
        ep.n.blocked_replans += 1
    return hit_rest


# ----- 4. replan -------------------------------------------------------------------------------
def _plan_on(ep: EpisodeState, start, pmap):
    """One planner call, timed; a raise ends the episode as 'crash' (returns None then)."""
    t0 = time.perf_counter()
    res, status, crash = plan_once(ep.method.planner, start, ep.goal, pmap)
    ep.wall["plan"] += time.perf_counter() - t0
    if crash is not None:
        ep.outcome, ep.error = "crash", crash
        return None
    return res, status


def _fallback_plan(ep: EpisodeState, start, occ: np.ndarray, observed: np.ndarray):
    """The plan on the observed map alone (plus the predictions within fallback_keep_m), or None."""
    # The predictions close every way: they are guesses about unseen space, so plan on what
    # was observed and drive on; seeing the space settles the guess either way.
    t0 = time.perf_counter()
    ep.maps_obs, pmap, t_esdf = fallback_planning_map(ep.maps_obs, ep.grid, ep.cfg, ep.omap, occ, observed,
                                                      ep.robot.position_m, ep.method.speed_compensation)
    ep.wall["esdf"] += t_esdf
    ep.wall["update"] += time.perf_counter() - t0 - t_esdf
    out = _plan_on(ep, start, pmap)
    if out is None:
        return None
    ep.count_status(f"fallback_{out[1]}")
    return out


def _keeps_current(ep: EpisodeState, new: Following, pmap) -> bool:
    """Commitment: the planner (if it has `keeps_current`) prefers the rest of the trajectory being
    followed, still clear of everything known, to the new plan from the same state on `pmap`."""
    keeps = getattr(ep.method.planner, "keeps_current", None)
    cur = ep.traj
    if keeps is None or cur is None or cur.finished(ep.step) or ep.on_fallback:
        return False
    i = cur.index(ep.step)
    return bool(keeps((cur.p[i:], cur.v[i:], cur.a[i:]), (new.p, new.v, new.a), ep.dt, ep.goal, pmap)) \
        and not _rest_blocked(ep)


def _replan(ep: EpisodeState) -> None:
    """Refresh the planning maps around the robot, plan from the reference state (with the
    fallback when the predictions admit nothing), and take the new trajectory or count a failure."""
    from agrnav.planning.state import State

    pred = ep.prediction
    t0 = time.perf_counter()
    pmap, occ, observed, t_esdf = planning_map(ep.maps, ep.omap, pred, ep.method.speed_compensation,
                                               ep.robot.position_m)
    ep.wall["esdf"] += t_esdf
    ep.wall["update"] += time.perf_counter() - t0 - t_esdf
    if ep.traj is not None and not ep.traj.finished(ep.step):
        start = State(*ep.traj.state(ep.step))
    else:
        start = State(ep.robot.position_m, np.zeros(3), np.zeros(3))
    if ep.maps_trace is not None:  # the map this call plans on (record_trace only)
        ep.maps_trace.maps(ep.step * ep.dt, ep.omap, pred, ep.maps.esdf, float(start.p_m[2]))
    out = _plan_on(ep, start, pmap)
    if out is None:
        return
    res, status = out
    ep.count_status(status)
    fallback = False
    if status != _OK and pred is not None and ep.cfg.fallback_active:
        out = _fallback_plan(ep, start, occ, observed)
        if out is None:
            return
        if out[0].trajectory is not None and out[1] == _OK:
            (res, status), fallback = out, True
            ep.n.fallback_plans += 1
    if res.trajectory is not None and status == _OK:
        new = Following(res.trajectory, ep.step, ep.dt)
        if not fallback and _keeps_current(ep, new, pmap):
            ep.n.kept_plans += 1
            ep.fails = 0
            return
        ep.traj = new
        ep.on_fallback = fallback
        ep.fails = 0
        ep.n.replans += 1
        ep.trace["replan"].append(ep.step * ep.dt)
        if ep.maps_trace is not None:
            f = ep.traj
            ep.maps_trace.plan(ep.step * ep.dt, f, ep.meter.mode(f.p[:, 2], np.hypot(f.v[:, 0], f.v[:, 1])), fallback)
        if fallback:
            ep.trace["fallback"].append(ep.step * ep.dt)
        return
    ep.fails += 1
    ep.n.plan_failures += 1
    ep.retry_step = ep.step + ep.retry_every
    # The old trajectory is kept only while it is still clear of what we know (of what was
    # observed, for one planned without the predictions).
    if ep.traj is not None and (ep.traj.finished(ep.step) or (ep.maps_obs if ep.on_fallback else ep.maps).blocked(
            ep.traj.rest(ep.step))):
        ep.traj = None
    if ep.fails >= ep.cfg.max_plan_failures and ep.traj is None:
        ep.outcome, ep.error = "planner_failure", f"{ep.fails} failed replans, last: {status} {res.message}"


# ----- 5. track and meter ----------------------------------------------------------------------
def _track(ep: EpisodeState) -> None:
    """Follow the reference one step (stop where we are without one), sweep the body against the
    world, meter the energy of the mode, and decide the outcome."""
    from agrnav.sim.robot import out_of_bounds, step_collides, track_step

    t0 = time.perf_counter()
    cfg, dt, state, n = ep.cfg, ep.dt, ep.robot, ep.n
    if ep.traj is not None:
        rp, rv, _ = ep.traj.state(ep.step + 1)
        if ep.traj.finished(ep.step + 1):
            rv = np.zeros(3)
    else:  # no trajectory: stop where we are (hover if airborne)
        rp, rv = state.position_m, np.zeros(3)
    new = track_step(state, rp, rv, dt, cfg.robot)
    collided = step_collides(ep.world, state.position_m, new.position_m, cfg.robot) \
        or out_of_bounds(ep.world, new.position_m, cfg.robot)
    mode = Mode(int(ep.meter.mode(new.position_m[2], math.hypot(new.velocity_mps[0], new.velocity_mps[1]))))
    n.energy_j += float(ep.meter.power_w(mode)) * dt
    if mode == Mode.GROUND:
        n.ground_time_s += dt
    elif mode == Mode.HOVER:
        n.hover_time_s += dt
    else:
        n.fly_time_s += dt
    seg = float(np.linalg.norm(new.position_m - state.position_m))
    if mode == Mode.GROUND:
        n.ground_dist_m += seg
    else:
        n.air_dist_m += seg
    if ep.prev_mode == Mode.GROUND and mode != Mode.GROUND:
        n.takeoffs += 1
    _log_flight(ep, new, mode)
    ep.prev_mode = int(mode)
    n.max_height_m = max(n.max_height_m, float(new.position_m[2]))
    if math.hypot(new.velocity_mps[0], new.velocity_mps[1]) > 0.1:
        ep.yaw = math.atan2(new.velocity_mps[1], new.velocity_mps[0])
    ep.robot = new
    ep.step += 1
    ep.wall["track"] += time.perf_counter() - t0
    if ep.record_trace:
        ep.trace["t"].append(ep.step * dt)
        ep.trace["p"].append(new.position_m.copy())
        ep.trace["mode"].append(int(mode))
    if collided:
        ep.outcome = "collision"
    elif np.linalg.norm(new.position_m - ep.goal) <= cfg.goal_tolerance_m:
        ep.outcome = "success"
    elif ep.step >= ep.max_steps:
        ep.outcome = "timeout"
    elif ep.step % ep.stall_every == 0:
        ep.history.append(new.position_m.copy())
        h, k = ep.history, ep.stall_n
        if len(h) > k and np.linalg.norm(h[-1] - h[-1 - k]) < cfg.stall_dist_m:
            ep.outcome, ep.error = "timeout", f"stalled: moved less than {cfg.stall_dist_m} m in {cfg.stall_time_s} s"


#: A landing is prompt when the air time after the flight's last obstacle is at most this many times the least
#: time the vehicle's limits allow to come down (plus one step, the loop's resolution).
PROMPT_LANDING_FACTOR = 1.5


def _log_flight(ep: EpisodeState, new, mode) -> None:
    """The landing metric: while airborne, remember when the flight began and the last moment an obstacle
    of the world stood under the body (its height and vertical speed then); at touch-down (the mode rule
    says ground again) close the flight (_end_flight)."""
    from agrnav.sim.robot import over_obstacle

    t = (ep.step + 1) * ep.dt  # the time of `new` (called before the step counter moves)
    if mode != Mode.GROUND:
        if ep.prev_mode == Mode.GROUND:
            ep.flight_t0 = ep.step * ep.dt
        if over_obstacle(ep.world, new.position_m, ep.cfg.robot):
            ep.last_over = (t, float(new.position_m[2]), float(new.velocity_mps[2]))
    elif ep.prev_mode != Mode.GROUND:
        _end_flight(ep, t)


def _end_flight(ep: EpisodeState, t: float) -> None:
    """Count a flight that ended at `t` on the ground (or at the goal, still in the descent): the air time
    since its last obstacle and the least time to rest on the floor from that state with the vehicle's
    vertical acceleration limit (a bang-bang descent, heuristics.min_time_to_rest); a flight with no
    obstacle under it is counted apart, with its air time."""
    from agrnav.paper import MAX_ACC_MPS2
    from agrnav.planning.heuristics import min_time_to_rest

    n = ep.n
    n.landings += 1
    if ep.last_over is None:
        n.flights_over_nothing += 1
        n.air_over_nothing_s += t - ep.flight_t0
        return
    t0, z0, vz0 = ep.last_over
    after, least = t - t0, float(min_time_to_rest(z0, vz0, MAX_ACC_MPS2))
    n.landing_after_s += after
    n.landing_min_s += least
    if after <= PROMPT_LANDING_FACTOR * least + ep.dt:
        n.prompt_landings += 1
    ep.last_over = None


# ----- the loop --------------------------------------------------------------------------------
def run_episode(world, method, cfg: EpisodeConfig | None = None, seed: int = 0,
                record_trace: bool = False, recorder=None) -> EpisodeResult:
    """Drive `method` from `world.start_m` to `world.goal_m`; see the module docstring.

    `recorder`, if given, is called with a `PerceptionSample` at every perception call, also for
    methods without a network (on the same schedule): the loop's training-data writer
    (agrnav.datasets.loop). It only reads; the episode is the same with or without it.

    `seed` is recorded in the result; the loop itself draws no random numbers (the world and the
    methods are deterministic), so equal inputs give equal results.
    """
    cfg = cfg if cfg is not None else EpisodeConfig()
    t_wall0 = time.perf_counter()
    ep = _start(world, method, cfg, record_trace, recorder)
    while ep.outcome is None:
        changed = _sense(ep)
        changed = _perceive(ep) or changed
        if _needs_replan(ep, changed) and ep.step >= ep.retry_step:
            _replan(ep)
            if ep.outcome is not None:
                break
        _track(ep)
    if ep.outcome == "success" and ep.prev_mode != Mode.GROUND:  # reached the goal in the air: the flight ends here
        _end_flight(ep, ep.step * ep.dt)
    metrics = episode_metrics(ep, seed)
    metrics["wall_total_s"] = time.perf_counter() - t_wall0
    return EpisodeResult(metrics, episode_trace(ep) if record_trace else None)
