"""One closed-loop navigation episode: sense, predict, update the map, plan, track, meter energy.

AGRNav paper, section V (simulation protocol of Table 1) and the system of its Fig. 2: depth
frames are fused into an occupancy map, a network completes the occluded scene in a robot-centred
window, the prediction enters the map through the method's update rule, the ESDF is refreshed
locally, and the hierarchical planner replans every second (FACTS.md section 4) and whenever the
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
   replan, so that replan sees it; until then the planner sees the previous prediction. Usable
   predictions are written by the method's update rule (query or merge, identical layers).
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
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.mapping.occupancy import OccupancyConfig, logit
from agrnav.sim.energy import EnergyConfig
from agrnav.sim.robot import RobotConfig


@dataclass(frozen=True)
class EpisodeConfig:
    """Rates, tolerances and maps of one episode (sim time in seconds, lengths in metres)."""

    dt_s: float = field(default=0.05, metadata={"help": "simulation step, s"})
    timeout_s: float = field(default=60.0, metadata={"help": "episode ends as 'timeout' after this sim time, s"})
    stall_time_s: float = field(default=10.0, metadata={
        "help": "episode also ends as 'timeout' (stalled) when the robot moved less than stall_dist_m in this "
                "much sim time; it can no longer arrive faster than a timeout would tell, s"})
    stall_dist_m: float = field(default=0.5, metadata={"help": "see stall_time_s, m"})
    goal_tolerance_m: float = field(default=0.5, metadata={"help": "success when within this distance of the goal, m"})
    camera_period_s: float = field(default=0.2, metadata={"help": "depth frame period (5 Hz), sim s"})
    camera_stride_px: int = field(default=8, metadata={
        "help": "pixel stride of the 640x480 depth camera (8 -> 80x60 rays, ~0.1 m apart at 5 m), px"})
    evidence_rate_hz: float = field(default=30.0, metadata={
        "help": "frame rate whose log-odds evidence per second one sim frame carries (parents: 30 Hz); 0 = none"})
    camera_height_m: float = field(default=0.3, metadata={"help": "camera height above the robot position, m"})
    perception_period_s: float = field(default=1.0, metadata={
        "help": "scene-completion period (= the replanning period, so each periodic replan meets a fresh "
                "prediction), sim s"})
    perception_latency_s: float = field(default=0.05, metadata={
        "help": "delay before a prediction is usable (latency_mode=configured), s"})
    perception_input: Literal["map", "last_frame"] = field(default="map", metadata={
        "help": "network input: 'map' (observed occupancy + known floor, as the paper) or 'last_frame' "
                "(the latest frame's points, the synthetic training rule)"})
    latency_mode: Literal["configured", "measured"] = field(default="configured", metadata={
        "help": "'configured' (deterministic) or 'measured' (wall-clock of the network)"})
    replan_period_s: float = field(default=1.0, metadata={"help": "replanning period (parents: 1 s), sim s"})
    map_voxel_m: float = field(default=0.1, metadata={"help": "voxel of the world-sized occupancy map, m"})
    map_height_m: float = field(default=3.0, metadata={
        "help": "height of the map (and of the space the planner may use); the window's top is 3.0 m, m"})
    window_voxel_m: float = field(default=0.2, metadata={"help": "voxel of the perception window, m"})
    window_shape: tuple[int, int, int] = field(default=(64, 64, 16), metadata={
        "help": "perception window in voxels (x, y, z), robot-centred"})
    window_z_min_m: float = field(default=-0.2, metadata={"help": "floor of the perception window (layer 0), m"})
    inflation_m: float = field(default=0.4, metadata={
        "help": "obstacle inflation for the search: body radius + one map voxel, m"})
    esdf_max_distance_m: float = field(default=1.0, metadata={
        "help": "ESDF cap (above the optimiser's 0.4 m clearance), m"})
    local_box_half_m: float = field(default=6.0, metadata={
        "help": "half size (x-y) of the box around the robot where the planner's ESDF and inflation are "
                "refreshed at a replan (planning horizon 5 m + 1 m), m"})
    max_plan_failures: int = field(default=5, metadata={
        "help": "consecutive failed replans with no usable trajectory before 'planner_failure'"})
    plan_retry_s: float = field(default=0.2, metadata={"help": "retry period after a failed replan, sim s"})
    observed_free_wins: bool = field(default=True, metadata={
        "help": "a voxel the map holds as observed free is never blocked by a prediction, however old the "
                "observation (the world is static); False = only observations after the prediction win"})
    prediction_fallback: bool = field(default=True, metadata={
        "help": "methods with a network: when the map with predictions admits no trajectory, plan on the "
                "observed map alone and follow that until a replan with predictions succeeds (README); "
                "False = the paper's rule, predictions are obstacles like observations"})
    fallback_keep_m: float = field(default=0.0, metadata={
        "help": "the fallback plan keeps the predictions within this x-y distance of the robot (space it may enter "
                "before it sees it settled); 0 = the observed map alone (default: 1.5 m lost 26-29 corridor "
                "trials to planner failures and saved no collision, README), m"})
    unknown_is_occupied: bool = field(default=False, metadata={
        "help": "plan with unknown space as occupied (parents: False, unknown is free)"})
    occupancy: OccupancyConfig = field(default_factory=OccupancyConfig, metadata={
        "help": "log-odds map parameters at the parents' 30 Hz (scaled by evidence_rate_hz)"})
    robot: RobotConfig = field(default_factory=RobotConfig, metadata={"help": "vehicle body and tracking"})
    energy: EnergyConfig = field(default_factory=EnergyConfig, metadata={"help": "powers of the modes"})

    def __post_init__(self) -> None:
        positive = ("dt_s", "timeout_s", "goal_tolerance_m", "camera_period_s", "perception_period_s",
                    "replan_period_s", "map_voxel_m", "window_voxel_m", "esdf_max_distance_m", "local_box_half_m",
                    "plan_retry_s", "camera_height_m", "map_height_m", "stall_time_s", "stall_dist_m")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise BadArgumentError(f"EpisodeConfig.{name}: expected a finite number > 0, found {v!r}")
        for name in ("perception_latency_s", "inflation_m", "evidence_rate_hz", "fallback_keep_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise BadArgumentError(f"EpisodeConfig.{name}: expected a finite number >= 0, found {v!r}")
        if self.camera_stride_px < 1:
            raise BadArgumentError(f"EpisodeConfig.camera_stride_px: expected >= 1, found {self.camera_stride_px}")
        if self.max_plan_failures < 1:
            raise BadArgumentError(f"EpisodeConfig.max_plan_failures: expected >= 1, found {self.max_plan_failures}")
        if self.perception_input not in ("map", "last_frame"):
            raise BadArgumentError(f"EpisodeConfig.perception_input: expected 'map' or 'last_frame', "
                                   f"found {self.perception_input!r}")
        if self.latency_mode not in ("configured", "measured"):
            raise BadArgumentError(
                f"EpisodeConfig.latency_mode: expected 'configured' or 'measured', found {self.latency_mode!r}")
        ws = tuple(self.window_shape)
        if len(ws) != 3 or min(ws) < 1:
            raise BadArgumentError(f"EpisodeConfig.window_shape: expected 3 sizes >= 1, found {self.window_shape!r}")
        ratio = self.window_voxel_m / self.map_voxel_m
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise BadArgumentError(f"EpisodeConfig.window_voxel_m: expected a whole multiple of map_voxel_m "
                                   f"({self.map_voxel_m}), found {self.window_voxel_m}")


# ----- the loop -------------------------------------------------------------------------------
#: Outcomes of an episode (the runner adds `error` and `trial_timeout`).
OUTCOMES = ("success", "collision", "planner_failure", "timeout", "crash")
#: Stages whose wall-clock time is reported per episode.
STAGES = ("camera", "fusion", "perception", "update", "esdf", "plan", "check", "track")


@dataclass
class EpisodeResult:
    """`metrics`: the flat dict of one trial's numbers (the benchmark row). `trace`: arrays for plots."""

    metrics: dict
    trace: dict | None = None


def _fallback_occupancy(grid, observed: np.ndarray, with_predictions: np.ndarray, robot_m, keep_m: float
                        ) -> np.ndarray:
    """What the fallback plans on: the observed occupancy, plus the predicted voxels whose centres lie within
    `keep_m` (x-y) of the robot. Far predictions are what can wall the robot in, and it will see that space
    on its way; the near ones it would enter before seeing them settled. Modifies `observed` in place."""
    if keep_m <= 0:
        return observed
    c = grid.world_to_index(np.asarray(robot_m, dtype=float).reshape(1, 3))[0]
    r = int(math.ceil(keep_m / grid.voxel_m))
    lo = np.maximum(c[:2] - r, 0)
    hi = np.minimum(c[:2] + r + 1, np.asarray(grid.shape[:2]))
    if np.any(hi <= lo):
        return observed
    box = (slice(lo[0], hi[0]), slice(lo[1], hi[1]))
    cx = grid.origin[0] + (np.arange(lo[0], hi[0]) + 0.5) * grid.voxel_m - robot_m[0]
    cy = grid.origin[1] + (np.arange(lo[1], hi[1]) + 0.5) * grid.voxel_m - robot_m[1]
    disk = (cx[:, None] ** 2 + cy[None, :] ** 2) <= keep_m ** 2
    observed[box] |= with_predictions[box] & disk[:, :, None]
    return observed


def _plan_once(planner, start, goal_m, pmap) -> tuple[object, str, str | None]:
    """(result, status name, None), or (None, "CRASH", message naming the error and where it was raised)
    when the planner raises: a raising planner ends the episode as 'crash', it never escapes."""
    try:
        res = planner.plan(start, goal_m, pmap)
    except Exception as e:  # noqa: BLE001 - any planner error is the episode's outcome, not ours
        where = traceback.extract_tb(e.__traceback__)[-1]
        return None, "CRASH", f"{type(e).__name__}: {e!r} at {Path(where.filename).name}:{where.lineno} ({where.name})"
    return res, getattr(res.status, "name", str(res.status)), None


def _ball_offsets(radius_m: float, voxel_m: float) -> np.ndarray:
    r = int(math.ceil(radius_m / voxel_m - 1e-9))
    ax = np.arange(-r, r + 1)
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)
    return g[(g * g).sum(axis=1) <= (radius_m / voxel_m) ** 2 + 1e-9]


class _PlanningMaps:
    """Occupancy the planner sees, its inflation and its ESDF, refreshed only where they changed.

    A global dilation and distance transform of the 20 x 20 x 5 m map every second would cost
    more than the rest of the loop, so each refresh finds the bounding box of the voxels that
    changed since the last one and recomputes the ESDF there (EsdfMap.update_box, equal to a
    global recompute), and the inflation from the ESDF in the region it refreshed.
    """

    def __init__(self, grid, cfg: EpisodeConfig) -> None:
        from agrnav.mapping.esdf import EsdfMap

        self.grid = grid
        self.inflation_m = cfg.inflation_m
        self.local_box_half_m = cfg.local_box_half_m
        self.occupied = np.zeros(grid.shape, dtype=bool)
        self.inflated = np.zeros(grid.shape, dtype=bool)
        self.esdf = EsdfMap(grid, self.occupied, cfg.esdf_max_distance_m)
        self.offsets = _ball_offsets(cfg.inflation_m, grid.voxel_m)
        if not cfg.inflation_m + grid.voxel_m < cfg.esdf_max_distance_m:
            raise BadArgumentError(f"EpisodeConfig.esdf_max_distance_m: expected > inflation_m + map_voxel_m "
                                   f"({cfg.inflation_m + grid.voxel_m}), found {cfg.esdf_max_distance_m}")

    def refresh(self, occupied: np.ndarray, center_m=None) -> float:
        """Take the new occupancy (only inside the local box around `center_m`, when given; changes
        outside it wait for a later refresh nearer to them); returns the wall-clock seconds spent."""
        t0 = time.perf_counter()
        shape = np.asarray(self.grid.shape)
        if center_m is None:
            b_lo, b_hi = np.zeros(3, dtype=np.int64), shape.copy()
        else:
            c = self.grid.world_to_index(np.asarray(center_m, dtype=float))
            h = int(math.ceil(self.local_box_half_m / self.grid.voxel_m))
            b_lo = np.array([max(c[0] - h, 0), max(c[1] - h, 0), 0])
            b_hi = np.array([min(c[0] + h + 1, shape[0]), min(c[1] + h + 1, shape[1]), shape[2]])
            if np.any(b_hi <= b_lo):
                return time.perf_counter() - t0
        box = tuple(slice(a, b) for a, b in zip(b_lo, b_hi))
        diff = occupied[box] != self.occupied[box]
        if not diff.any():
            return time.perf_counter() - t0
        ext = np.array([np.flatnonzero(diff.any(axis=tuple(a for a in range(3) if a != ax)))[[0, -1]]
                        for ax in range(3)])
        lo, hi = b_lo + ext[:, 0], b_lo + ext[:, 1] + 1
        self.occupied[box] = occupied[box]
        out_lo, out_hi = self.esdf.update_box(self.occupied, lo, hi)
        region = tuple(slice(a, b) for a, b in zip(out_lo, out_hi))
        # Inflation read off the ESDF: its value is (centre-to-centre distance to the nearest
        # occupied voxel) - voxel / 2, so "within inflation_m of an occupied centre" is a threshold,
        # the same ball as `offsets`; valid because inflation_m < the ESDF cap (checked in __init__).
        d = self.esdf.distance[region].astype(np.float64) + 0.5 * self.grid.voxel_m
        self.inflated[region] = d <= self.inflation_m + 1e-4
        return time.perf_counter() - t0

    def blocked(self, points_m: np.ndarray, occupied: np.ndarray | None = None) -> bool:
        """Whether any point [N, 3] lies within the inflation radius of an occupied voxel.

        With `occupied` given, tests against that grid directly (a ball of voxels around each point,
        no dilation of the map); otherwise against the inflation of the last refresh.
        """
        if len(points_m) == 0:
            return False
        shape = np.asarray(self.grid.shape)
        ijk = self.grid.world_to_index(points_m)
        if occupied is None:
            inside = self.grid.contains_index(ijk)
            return bool(self.inflated[tuple(ijk[inside].T)].any())
        cand = (ijk[:, None, :] + self.offsets[None, :, :]).reshape(-1, 3)
        cand = cand[np.all((cand >= 0) & (cand < shape), axis=1)]
        return bool(occupied[tuple(cand.T)].any())


class _PredictionState:
    """The method's prediction layer, written by its update rule (agrnav.mapping.prediction_update)."""

    def __init__(self, grid, rule: str, robot_radius_m: float, observed_free_wins: bool = True) -> None:
        from agrnav.mapping.prediction_update import PredictionLayer, PredictionUpdateConfig

        self.layer = PredictionLayer(grid)
        self.rule = rule
        self.observed_free_wins = observed_free_wins
        self.cfg = PredictionUpdateConfig(robot_radius_m=robot_radius_m)

    def apply(self, wp, omap, robot_p) -> None:
        from agrnav.mapping.prediction_update import merge_update, query_update

        update = query_update if self.rule == "query" else merge_update
        update(omap, self.layer, wp.window, wp.occupied, wp.classes, robot_pos_m=np.asarray(robot_p, dtype=float),
               cfg=self.cfg)

    def combined(self, omap) -> np.ndarray:
        from agrnav.mapping.prediction_update import combined_occupancy

        occ = combined_occupancy(omap, self.layer)
        if self.observed_free_wins:
            # A network fed only occupied voxels guesses obstacles in space the robot has seen empty;
            # in a static, noise-free world that observation is the truth, whenever it was made.
            occ &= ~omap.free_observed()
        return occ

    def ground_class(self, omap) -> np.ndarray:
        from agrnav.mapping.prediction_update import combined_ground_class

        return combined_ground_class(omap, self.layer)

    @property
    def predicted(self) -> np.ndarray:
        return self.layer.occupied


def map_grid(world, cfg: EpisodeConfig):
    """The navigation map: the world's x-y extent, z from the floor to min(world top, map_height_m)."""
    from agrnav.grid import GridSpec

    hi = np.asarray(world.bounds_max_m, dtype=float).copy()
    hi[2] = min(hi[2], float(world.bounds_min_m[2]) + cfg.map_height_m)
    return GridSpec.from_bounds(world.bounds_min_m, hi, cfg.map_voxel_m)


def occupancy_config(cfg: EpisodeConfig) -> OccupancyConfig:
    """The map's config for one sim frame: hit and miss log-odds scaled by evidence_rate_hz * period.

    The parents fuse a 30 Hz camera, so a new obstacle is occupied after 6 frames = 0.2 s. The sim
    renders fewer frames (default 5 Hz) to stay fast; scaling the per-frame evidence keeps the
    evidence per second, hence the 0.2 s, instead of letting an obstacle take 1.2 s to appear.
    """
    from agrnav.config import replace

    occ = replace(cfg.occupancy, unknown_is_free=not cfg.unknown_is_occupied)
    w = cfg.evidence_rate_hz * cfg.camera_period_s
    if w <= 0 or abs(w - 1.0) < 1e-12:
        return occ
    scale = lambda p: 1.0 / (1.0 + math.exp(-w * logit(p)))  # noqa: E731 - logit(p') = w logit(p)
    return replace(occ, p_hit=min(scale(occ.p_hit), 1 - 1e-9), p_miss=max(scale(occ.p_miss), 1e-9))


class _Following:
    """A trajectory being followed from step `k0`, sampled once at the loop's steps (dt apart).

    The loop only ever asks for the reference at whole steps since the plan, so one vectorised
    `sample` per plan replaces a scalar call per step.
    """

    def __init__(self, traj, k0: int, dt_s: float) -> None:
        self.traj = traj
        self.k0 = k0
        self.duration_s = float(traj.duration_s)
        n = int(math.floor(self.duration_s / dt_s + 1e-9)) + 1
        ts = np.minimum(np.arange(n + 1) * dt_s, self.duration_s)  # the end point closes the list
        p, v, a = (np.asarray(x, dtype=float).reshape(-1, 3) for x in traj.sample(ts))
        self.p, self.v, self.a = p, v, a
        self.last = len(ts) - 1

    def index(self, step: int) -> int:
        return min(step - self.k0, self.last)

    def finished(self, step: int) -> bool:
        return step - self.k0 >= self.last

    def state(self, step: int):
        i = self.index(step)
        return self.p[i], self.v[i], self.a[i]

    def rest(self, step: int) -> np.ndarray:
        """Positions [N, 3] from this step to the end, the end point included."""
        return self.p[self.index(step):]


def _ticks(period_s: float, dt_s: float) -> int:
    return max(1, int(round(period_s / dt_s)))


def run_episode(world, method, cfg: EpisodeConfig | None = None, seed: int = 0,
                record_trace: bool = False) -> EpisodeResult:
    """Drive `method` from `world.start_m` to `world.goal_m`; see the module docstring.

    `seed` is recorded in the result; the loop itself draws no random numbers (the world and the
    methods are deterministic), so equal inputs give equal results.
    """
    from agrnav.mapping.occupancy import OccupancyMap
    from agrnav.planning.map_view import PlanningMap
    from agrnav.planning.state import State
    from agrnav.sim.energy import EnergyModel, Mode
    from agrnav.sim.perception_step import points_input, predict_window, window_grid, window_input
    from agrnav.sim.robot import RobotState, out_of_bounds, step_collides, track_step
    from agrnav.world.camera import CameraConfig, CameraPose, DepthCamera

    cfg = cfg if cfg is not None else EpisodeConfig()
    t_wall0 = time.perf_counter()
    wall = dict.fromkeys(STAGES, 0.0)
    grid = map_grid(world, cfg)
    omap = OccupancyMap(grid, occupancy_config(cfg))
    camera = DepthCamera(CameraConfig(stride_px=cfg.camera_stride_px))
    meter = EnergyModel(cfg.energy)
    maps = _PlanningMaps(grid, cfg)
    # No prediction within the search's inflation (+ one voxel) of the robot: the robot stands there
    # collision-free, and a predicted voxel that close would put its own start inside the inflated
    # map and freeze it (START_OCCUPIED) on a guess the robot's presence already contradicts.
    prediction = (_PredictionState(grid, method.update_rule, cfg.inflation_m + grid.voxel_m, cfg.observed_free_wins)
                  if method.predictor is not None else None)

    goal = np.asarray(world.goal_m, dtype=float)
    state = RobotState(np.asarray(world.start_m, dtype=float), np.zeros(3))
    yaw = float(world.start_yaw_rad)
    dt = cfg.dt_s
    cam_every = _ticks(cfg.camera_period_s, dt)
    perc_every = _ticks(cfg.perception_period_s, dt)
    replan_every = _ticks(cfg.replan_period_s, dt)
    retry_every = _ticks(cfg.plan_retry_s, dt)
    max_steps = int(math.ceil(cfg.timeout_s / dt))
    stall_every = _ticks(1.0, dt)
    stall_n = max(1, int(round(cfg.stall_time_s / (stall_every * dt))))
    history = [state.position_m.copy()]

    traj: _Following | None = None
    last_points = np.zeros((0, 3))
    pending: list[tuple[int, object]] = []  # (step at which usable, WindowPrediction)
    retry_step = 0  # after a failed replan, the next attempt waits until this step
    lat_steps = int(math.ceil(cfg.perception_latency_s / dt - 1e-9))
    fails = 0
    maps_obs: _PlanningMaps | None = None  # the observed map alone, built at the first fallback
    on_fallback = False  # the trajectory followed was planned without the predictions
    m = {"replans": 0, "plan_failures": 0, "fallback_plans": 0, "blocked_replans": 0, "takeoffs": 0,
         "perception_calls": 0,
         "camera_frames": 0, "energy_j": 0.0, "ground_time_s": 0.0, "hover_time_s": 0.0, "fly_time_s": 0.0,
         "ground_dist_m": 0.0, "air_dist_m": 0.0, "max_height_m": 0.0}
    outcome, error = None, ""
    tr_t, tr_p, tr_mode, tr_replan, tr_fallback = [], [], [], [], []
    step = 0
    prev_mode = Mode.GROUND
    plan_statuses: dict[str, int] = {}

    while outcome is None:
        t = step * dt
        changed = False
        # 1. a depth frame, fused into the observed map
        if step % cam_every == 0:
            t0 = time.perf_counter()
            cam_pos = state.position_m + np.array([0.0, 0.0, cfg.camera_height_m])
            rays = camera.cast(world, CameraPose(tuple(cam_pos), yaw, 0.0))
            hit = np.isfinite(rays.t_m)
            # Rays with no return within range carve free space up to the range, as a depth sensor's
            # "no return" does in the parents' mapping: the end point lies beyond max range (no hit).
            far = ~hit & ~rays.too_near
            pts = np.concatenate([rays.origin_m + rays.dirs[hit] * rays.t_m[hit, None],
                                  rays.origin_m + rays.dirs[far] * (rays.max_t_m[far, None] * 1.05)])
            cls = np.concatenate([rays.classes[hit], np.zeros(int(far.sum()), dtype=np.uint8)])
            # The training data's input rule: hits pushed 0.1 mm into the surface they hit.
            last_points = rays.origin_m + rays.dirs[hit] * (rays.t_m[hit, None] + 1e-4)
            t1 = time.perf_counter()
            omap.integrate(pts, rays.origin_m, cls)
            t2 = time.perf_counter()
            wall["camera"] += t1 - t0
            wall["fusion"] += t2 - t1
            m["camera_frames"] += 1
            changed = True
        # 2. perception on the robot-centred window; usable after its latency
        # Scheduled `latency` ahead of the replanning clock, so a periodic replan meets a fresh prediction.
        if prediction is not None and (step + lat_steps) % perc_every == 0:
            t0 = time.perf_counter()
            window = window_grid(grid, state.position_m[:2], cfg.window_voxel_m, cfg.window_shape,
                                 cfg.window_z_min_m)
            if cfg.perception_input == "map":
                x = window_input(grid, omap.occupied(), omap.ground_class != 255, window)
            else:
                x = points_input(window, last_points)
            wp = predict_window(method.predictor, window, x, started_s=t)
            wall["perception"] += time.perf_counter() - t0
            m["perception_calls"] += 1
            lat = wp.wall_s if cfg.latency_mode == "measured" else cfg.perception_latency_s
            pending.append((step + int(math.ceil(lat / dt - 1e-9)), wp))
        if prediction is not None and pending and pending[0][0] <= step:
            t0 = time.perf_counter()
            while pending and pending[0][0] <= step:
                prediction.apply(pending.pop(0)[1], omap, state.position_m)
            wall["update"] += time.perf_counter() - t0
            changed = True
        # 3. does the rest of the trajectory meet something we now know?
        need = traj is None or step % replan_every == 0
        if traj is not None and not need:
            if traj.finished(step):
                need = True
            elif changed:
                t0 = time.perf_counter()
                if prediction is None:
                    occ_now = omap.blocked()
                elif on_fallback:  # what the fallback planned on (the predictions only when some are kept)
                    occ_now = omap.blocked() if cfg.fallback_keep_m <= 0 else _fallback_occupancy(
                        grid, omap.blocked(), prediction.combined(omap), state.position_m, cfg.fallback_keep_m)
                else:
                    occ_now = prediction.combined(omap)
                hit_rest = maps.blocked(traj.rest(step), occ_now)
                wall["check"] += time.perf_counter() - t0
                if hit_rest:
                    need = True
                    m["blocked_replans"] += 1
        # 4. replan
        if need and step >= retry_step:
            t0 = time.perf_counter()
            occ = prediction.combined(omap) if prediction is not None else omap.blocked()
            t_esdf = maps.refresh(occ, state.position_m)
            wall["esdf"] += t_esdf
            ground_cls = None
            if method.speed_compensation:
                ground_cls = prediction.ground_class(omap) if prediction is not None else omap.ground_class
            pmap = PlanningMap(grid, maps.inflated, maps.esdf, ground_cls)
            t1 = time.perf_counter()
            wall["update"] += t1 - t0 - t_esdf
            if traj is not None and not traj.finished(step):
                p0, v0, a0 = traj.state(step)
            else:
                p0, v0, a0 = state.position_m, np.zeros(3), np.zeros(3)
            res, status, crash = _plan_once(method.planner, State(p0, v0, a0), goal, pmap)
            wall["plan"] += time.perf_counter() - t1
            if crash is not None:
                outcome, error = "crash", crash
                break
            plan_statuses[status] = plan_statuses.get(status, 0) + 1
            fallback = False
            if status != "OK" and prediction is not None and cfg.prediction_fallback:
                # The predictions close every way: they are guesses about unseen space, so plan on what
                # was observed and drive on; seeing the space settles the guess either way.
                t2 = time.perf_counter()
                first = maps_obs is None
                if first:
                    maps_obs = _PlanningMaps(grid, cfg)
                occ_fb = _fallback_occupancy(grid, omap.blocked(), occ, state.position_m, cfg.fallback_keep_m)
                t_esdf = maps_obs.refresh(occ_fb, None if first else state.position_m)
                wall["esdf"] += t_esdf
                ground_obs = omap.ground_class if method.speed_compensation else None
                t3 = time.perf_counter()
                res_obs, st_obs, crash = _plan_once(method.planner, State(p0, v0, a0), goal,
                                                    PlanningMap(grid, maps_obs.inflated, maps_obs.esdf, ground_obs))
                wall["plan"] += time.perf_counter() - t3
                wall["update"] += t3 - t2 - t_esdf
                if crash is not None:
                    outcome, error = "crash", crash
                    break
                plan_statuses[f"fallback_{st_obs}"] = plan_statuses.get(f"fallback_{st_obs}", 0) + 1
                if res_obs.trajectory is not None and st_obs == "OK":
                    res, status, fallback = res_obs, st_obs, True
                    m["fallback_plans"] += 1
            if res.trajectory is not None and status == "OK":
                traj = _Following(res.trajectory, step, dt)
                on_fallback = fallback
                fails = 0
                m["replans"] += 1
                tr_replan.append(t)
                if fallback:
                    tr_fallback.append(t)
            else:
                fails += 1
                m["plan_failures"] += 1
                retry_step = step + retry_every
                # The old trajectory is kept only while it is still clear of what we know (of what was
                # observed, for one planned without the predictions).
                if traj is not None and (traj.finished(step) or (
                        maps_obs.blocked(traj.rest(step)) if on_fallback else maps.blocked(traj.rest(step)))):
                    traj = None
                if fails >= cfg.max_plan_failures and traj is None:
                    outcome, error = "planner_failure", f"{fails} failed replans, last: {status} {res.message}"
                    break
        # 5. track one step
        t0 = time.perf_counter()
        if traj is not None:
            rp, rv, _ = traj.state(step + 1)
            if traj.finished(step + 1):
                rv = np.zeros(3)
        else:  # no trajectory: stop where we are (hover if airborne)
            rp, rv = state.position_m, np.zeros(3)
        new = track_step(state, rp, rv, dt, cfg.robot)
        collided = step_collides(world, state.position_m, new.position_m, cfg.robot) \
            or out_of_bounds(world, new.position_m, cfg.robot)
        mode = Mode(int(meter.mode(new.position_m[2], math.hypot(new.velocity_mps[0], new.velocity_mps[1]))))
        m["energy_j"] += float(meter.power_w(mode)) * dt
        m[{Mode.GROUND: "ground_time_s", Mode.HOVER: "hover_time_s", Mode.FLY: "fly_time_s"}[mode]] += dt
        seg = float(np.linalg.norm(new.position_m - state.position_m))
        m["ground_dist_m" if mode == Mode.GROUND else "air_dist_m"] += seg
        if prev_mode == Mode.GROUND and mode != Mode.GROUND:
            m["takeoffs"] += 1
        prev_mode = mode
        m["max_height_m"] = max(m["max_height_m"], float(new.position_m[2]))
        sp = math.hypot(new.velocity_mps[0], new.velocity_mps[1])
        if sp > 0.1:
            yaw = math.atan2(new.velocity_mps[1], new.velocity_mps[0])
        state = new
        step += 1
        wall["track"] += time.perf_counter() - t0
        if record_trace:
            tr_t.append(step * dt)
            tr_p.append(state.position_m.copy())
            tr_mode.append(int(mode))
        if collided:
            outcome = "collision"
        elif np.linalg.norm(state.position_m - goal) <= cfg.goal_tolerance_m:
            outcome = "success"
        elif step >= max_steps:
            outcome = "timeout"
        elif step % stall_every == 0:
            history.append(state.position_m.copy())
            if len(history) > stall_n and np.linalg.norm(history[-1] - history[-1 - stall_n]) < cfg.stall_dist_m:
                outcome, error = "timeout", f"stalled: moved less than {cfg.stall_dist_m} m in {cfg.stall_time_s} s"

    time_s = step * dt
    air = m["hover_time_s"] + m["fly_time_s"]
    metrics = {
        "outcome": outcome, "error": error, "time_s": time_s,
        "path_length_m": m["ground_dist_m"] + m["air_dist_m"], "ground_time_s": m["ground_time_s"],
        "air_time_s": air, "hover_time_s": m["hover_time_s"], "fly_time_s": m["fly_time_s"],
        "ground_dist_m": m["ground_dist_m"], "air_dist_m": m["air_dist_m"], "energy_j": m["energy_j"],
        "avg_power_w": m["energy_j"] / time_s if time_s > 0 else 0.0, "takeoffs": m["takeoffs"],
        "max_height_m": m["max_height_m"], "replans": m["replans"], "blocked_replans": m["blocked_replans"],
        "plan_failures": m["plan_failures"], "fallback_plans": m["fallback_plans"],
        "camera_frames": m["camera_frames"],
        "perception_calls": m["perception_calls"],
        "final_goal_dist_m": float(np.linalg.norm(state.position_m - goal)),
        "start_x_m": float(world.start_m[0]), "start_y_m": float(world.start_m[1]),
        "goal_x_m": float(goal[0]), "goal_y_m": float(goal[1]), "episode_seed": int(seed),
        "world_resample_count": int(getattr(world, "resample_count", 0)),
        "hidden_obstacles": len(getattr(world, "hidden_indices", ())),
        "plan_statuses": ",".join(f"{k}:{v}" for k, v in sorted(plan_statuses.items())),
    }
    for s in STAGES:
        metrics[f"wall_{s}_s"] = wall[s]
    metrics["wall_total_s"] = time.perf_counter() - t_wall0
    trace = None
    if record_trace:
        known = omap.known()
        trace = {
            "t_s": np.asarray(tr_t, dtype=float), "p_m": np.asarray(tr_p, dtype=float).reshape(-1, 3),
            "mode": np.asarray(tr_mode, dtype=np.uint8), "replan_t_s": np.asarray(tr_replan, dtype=float),
            "fallback_t_s": np.asarray(tr_fallback, dtype=float),
            "known_xy": known.any(axis=2), "occupied_xy": omap.occupied().any(axis=2),
            "predicted_xy": (prediction.predicted.any(axis=2) if prediction is not None
                             else np.zeros(grid.shape[:2], dtype=bool)),
            "grid_origin_m": grid.origin, "grid_voxel_m": np.array(grid.voxel_m),
            "start_m": np.asarray(world.start_m, dtype=float), "goal_m": goal,
            "world_seed": np.array(world.seed), "outcome": np.array(outcome),
        }
    return EpisodeResult(metrics, trace)
