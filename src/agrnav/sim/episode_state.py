"""The state of one closed-loop episode and what it reports (agrnav.sim.episode runs the loop).

`EpisodeState` is everything the stage functions of agrnav.sim.episode read and advance; `Counters`
what they count and meter; `episode_metrics` turns a finished state into the benchmark row and
`episode_trace` into the arrays the figures draw (`MapTrace`: the maps and plans the 3D viewer,
agrnav.viz.rerun_log, shows). `PerceptionSample` is what a recorder is handed at every perception call
(agrnav.sim.loop_data).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from agrnav.mapping.snapshots import ChangeLog
from agrnav.sim.episode_config import EpisodeConfig
from agrnav.sim.planning_maps import PlanningMaps, PredictionState

#: Stages whose wall-clock time is reported per episode.
STAGES = ("camera", "fusion", "perception", "score", "update", "esdf", "plan", "check", "track")


@dataclass
class EpisodeResult:
    """`metrics`: the flat dict of one trial's numbers (the benchmark row). `trace`: arrays for plots."""

    metrics: dict
    trace: dict | None = None



class Following:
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


class MapTrace:
    """What `record_trace` keeps of the maps and plans, for the 3D view (agrnav.viz.rerun_log).

    At every replan call (`maps`), the map as the planner is about to see it: the observed occupied
    voxels and the prediction layer, as change logs (agrnav.mapping.snapshots; predicted voxels carry
    their class, 255 = without semantics), and the ESDF's x-y slice at the layer of the planned start
    (float16). At every accepted plan (`plan`), the trajectory sampled at the loop's steps with the
    energy model's mode of each sample (agrnav.sim.energy: 0 ground, 1 hover, 2 fly). One more map
    snapshot closes the episode (`close`). It only reads: the episode is the same with it or without.
    """

    def __init__(self, grid) -> None:
        self.grid = grid
        self.observed = ChangeLog(grid.shape)
        self.predicted = ChangeLog(grid.shape)
        self.esdf_t: list[float] = []
        self.esdf_z: list[float] = []
        self.esdf_xy: list[np.ndarray] = []
        self.plan_t: list[float] = []
        self.plan_p: list[np.ndarray] = []
        self.plan_mode: list[np.ndarray] = []
        self.plan_fallback: list[bool] = []

    def _layers(self, t_s: float, omap, prediction) -> None:
        self.observed.add(t_s, omap.occupied().view(np.uint8))
        if prediction is not None:
            layer = prediction.layer
            cls = np.asarray(layer.classes)
            self.predicted.add(t_s, np.where(layer.occupied, np.where(cls == 0, 255, cls), 0).astype(np.uint8))

    def maps(self, t_s: float, omap, prediction, esdf, z_m: float) -> None:
        """Snapshot the map layers and the ESDF slice at height `z_m` (clamped into the grid)."""
        self._layers(t_s, omap, prediction)
        g = self.grid
        k = int(np.clip(np.floor((z_m - g.origin[2]) / g.voxel_m), 0, g.shape[2] - 1))
        self.esdf_t.append(float(t_s))
        self.esdf_z.append(float(g.origin[2] + (k + 0.5) * g.voxel_m))
        self.esdf_xy.append(np.asarray(esdf.distance[:, :, k], dtype=np.float16))

    def plan(self, t_s: float, following: Following, modes: np.ndarray, fallback: bool) -> None:
        self.plan_t.append(float(t_s))
        self.plan_p.append(np.asarray(following.p, dtype=np.float32))
        self.plan_mode.append(np.asarray(modes, dtype=np.uint8))
        self.plan_fallback.append(bool(fallback))

    def close(self, t_s: float, omap, prediction) -> None:
        """The layers as the episode ended (camera frames after the last replan included)."""
        last = self.observed.last_t_s
        if last is None or t_s > last:
            self._layers(t_s, omap, prediction)

    def arrays(self) -> dict[str, np.ndarray]:
        n = [len(p) for p in self.plan_p]
        xy = self.grid.shape[:2]
        return {
            **self.observed.arrays("obs_"), **self.predicted.arrays("pred_"),
            "esdf_t_s": np.asarray(self.esdf_t, dtype=float), "esdf_z_m": np.asarray(self.esdf_z, dtype=float),
            "esdf_xy": (np.stack(self.esdf_xy) if self.esdf_xy else np.zeros((0, *xy), dtype=np.float16)),
            "plan_t_s": np.asarray(self.plan_t, dtype=float),
            "plan_start": np.concatenate([[0], np.cumsum(n)]).astype(np.int64),
            "plan_p_m": np.concatenate(self.plan_p) if n else np.zeros((0, 3), dtype=np.float32),
            "plan_mode": np.concatenate(self.plan_mode) if n else np.zeros(0, dtype=np.uint8),
            "plan_fallback": np.asarray(self.plan_fallback, dtype=bool),
        }


def ticks(period_s: float, dt_s: float) -> int:
    """Whole loop steps of `dt_s` in `period_s` (at least 1)."""
    return max(1, int(round(period_s / dt_s)))


@dataclass
class Counters:
    """What the episode counts and meters (the row's numbers before the derived ones)."""

    replans: int = 0
    plan_failures: int = 0
    fallback_plans: int = 0
    kept_plans: int = 0
    blocked_replans: int = 0
    takeoffs: int = 0
    perception_calls: int = 0
    camera_frames: int = 0
    energy_j: float = 0.0
    ground_time_s: float = 0.0
    hover_time_s: float = 0.0
    fly_time_s: float = 0.0
    ground_dist_m: float = 0.0
    air_dist_m: float = 0.0
    max_height_m: float = 0.0
    # landings (flights that ended on the ground) and the air time after each one's last obstacle
    landings: int = 0
    landing_after_s: float = 0.0
    landing_min_s: float = 0.0
    prompt_landings: int = 0
    flights_over_nothing: int = 0
    air_over_nothing_s: float = 0.0
    # the predicted occupied voxels on never-observed space against the ground truth (perceive)
    unobs_tp: int = 0
    unobs_fp: int = 0
    unobs_fn: int = 0


@dataclass
class EpisodeState:
    """The whole state of one episode; the stage functions read and advance it."""

    world: object
    method: object
    cfg: EpisodeConfig
    grid: object
    omap: object
    camera: object
    meter: object
    maps: PlanningMaps
    prediction: PredictionState | None
    goal: np.ndarray
    robot: object  # RobotState
    yaw: float
    record_trace: bool
    recorder: object | None  # called with a PerceptionSample at every perception call
    # step counts of the periodic events
    cam_every: int
    perc_every: int
    replan_every: int
    retry_every: int
    max_steps: int
    stall_every: int
    stall_n: int
    lat_steps: int
    step: int = 0
    traj: Following | None = None
    last_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pending: list = field(default_factory=list)  # (step at which usable, WindowPrediction)
    retry_step: int = 0  # after a failed replan, the next attempt waits until this step
    fails: int = 0
    maps_obs: PlanningMaps | None = None  # the observed map alone, built at the first fallback
    on_fallback: bool = False  # the trajectory followed was planned without the predictions
    prev_mode: int = 0
    #: the current flight's last moment over an obstacle, (t_s, z_m, vz_mps), or None (none yet / on the ground)
    last_over: tuple | None = None
    #: when the current flight took off (s)
    flight_t0: float = 0.0
    outcome: str | None = None
    error: str = ""
    n: Counters = field(default_factory=Counters)
    plan_statuses: dict = field(default_factory=dict)
    wall: dict = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    history: list = field(default_factory=list)
    trace: dict = field(default_factory=lambda: {k: [] for k in ("t", "p", "mode", "replan", "fallback")})
    maps_trace: MapTrace | None = None  # with record_trace: the maps and plans over time

    @property
    def dt(self) -> float:
        return self.cfg.dt_s

    def count_status(self, name: str) -> None:
        self.plan_statuses[name] = self.plan_statuses.get(name, 0) + 1


@dataclass(frozen=True)
class PerceptionSample:
    """One perception call as a recorder sees it (`run_episode(recorder=...)`): the window's views,
    its ground truth, the robot's pose, and the prediction (None for a method without a network)."""

    views: object                # agrnav.sim.perception_step.WindowViews
    truth_occupied: np.ndarray   # bool [window shape]: World.voxelize of the window
    truth_classes: np.ndarray    # uint8 [window shape] (learning classes, 0 = empty)
    t_s: float
    position_m: np.ndarray
    yaw_rad: float
    prediction: object | None    # agrnav.sim.perception_step.WindowPrediction
    #: `at_voxel(voxel_m)` -> (views, truth_occupied, truth_classes) of the same window on the finer
    #: lattice of `voxel_m` (a whole divisor of the window voxel; the map's 0.1 m gives the map's own
    #: voxels), computed from the same map state; valid only during the recorder call.
    at_voxel: Callable[[float], tuple] | None = None



def unobserved_metrics(tp: int, fp: int, fn: int) -> dict:
    """The row's in-loop perception numbers: counts, and precision / recall / IoU (None where the
    denominator is 0: no prediction, or nothing to find)."""
    def ratio(a: int, b: int) -> float | None:
        return a / b if b > 0 else None

    return {"unobs_tp": tp, "unobs_fp": fp, "unobs_fn": fn, "unobs_precision": ratio(tp, tp + fp),
            "unobs_recall": ratio(tp, tp + fn), "unobs_iou": ratio(tp, tp + fp + fn)}


def episode_metrics(ep: EpisodeState, seed: int) -> dict:
    n, world = ep.n, ep.world
    time_s = ep.step * ep.dt
    metrics = {
        "outcome": ep.outcome, "error": ep.error, "time_s": time_s,
        "path_length_m": n.ground_dist_m + n.air_dist_m, "ground_time_s": n.ground_time_s,
        "air_time_s": n.hover_time_s + n.fly_time_s, "hover_time_s": n.hover_time_s, "fly_time_s": n.fly_time_s,
        "ground_dist_m": n.ground_dist_m, "air_dist_m": n.air_dist_m, "energy_j": n.energy_j,
        "avg_power_w": n.energy_j / time_s if time_s > 0 else 0.0, "takeoffs": n.takeoffs,
        "max_height_m": n.max_height_m, "replans": n.replans, "blocked_replans": n.blocked_replans,
        "plan_failures": n.plan_failures, "fallback_plans": n.fallback_plans, "kept_plans": n.kept_plans,
        "landings": n.landings, "landing_after_s": n.landing_after_s, "landing_min_s": n.landing_min_s,
        "prompt_landings": n.prompt_landings, "flights_over_nothing": n.flights_over_nothing,
        "air_over_nothing_s": n.air_over_nothing_s,
        "camera_frames": n.camera_frames,
        "perception_calls": n.perception_calls,
        **unobserved_metrics(n.unobs_tp, n.unobs_fp, n.unobs_fn),
        "final_goal_dist_m": float(np.linalg.norm(ep.robot.position_m - ep.goal)),
        "start_x_m": float(world.start_m[0]), "start_y_m": float(world.start_m[1]),
        "goal_x_m": float(ep.goal[0]), "goal_y_m": float(ep.goal[1]), "episode_seed": int(seed),
        "world_resample_count": int(getattr(world, "resample_count", 0)),
        "hidden_obstacles": len(getattr(world, "hidden_indices", ())),
        "plan_statuses": ",".join(f"{k}:{v}" for k, v in sorted(ep.plan_statuses.items())),
    }
    for s in STAGES:
        metrics[f"wall_{s}_s"] = ep.wall[s]
    return metrics


def episode_trace(ep: EpisodeState) -> dict:
    grid, tr = ep.grid, ep.trace
    extra = {}
    if ep.maps_trace is not None:
        ep.maps_trace.close(ep.step * ep.dt, ep.omap, ep.prediction)
        extra = ep.maps_trace.arrays()
    return {
        "t_s": np.asarray(tr["t"], dtype=float), "p_m": np.asarray(tr["p"], dtype=float).reshape(-1, 3),
        "mode": np.asarray(tr["mode"], dtype=np.uint8), "replan_t_s": np.asarray(tr["replan"], dtype=float),
        "fallback_t_s": np.asarray(tr["fallback"], dtype=float),
        "known_xy": ep.omap.known().any(axis=2), "occupied_xy": ep.omap.occupied().any(axis=2),
        "predicted_xy": (ep.prediction.predicted.any(axis=2) if ep.prediction is not None
                         else np.zeros(grid.shape[:2], dtype=bool)),
        "grid_origin_m": grid.origin, "grid_voxel_m": np.array(grid.voxel_m),
        "start_m": np.asarray(ep.world.start_m, dtype=float), "goal_m": ep.goal,
        "world_seed": np.array(ep.world.seed), "outcome": np.array(ep.outcome),
        "grid_shape": np.asarray(grid.shape, dtype=np.int64), "robot_radius_m": np.array(float(ep.cfg.robot.radius_m)),
        **extra,
    }
