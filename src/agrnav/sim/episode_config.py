"""The settings of one closed-loop episode, and the two maps they define.

AGRNav paper, section V (the simulation protocol of Table 1) and the parents' rates (replanning
every 1 s, a 30 Hz depth camera, a 0.1 m log-odds map): `EpisodeConfig` holds every rate,
tolerance and map size of `agrnav.sim.episode.run_episode`; `map_grid` is the navigation map
of a world and `occupancy_config` the log-odds parameters of one simulated camera frame.
The rules behind the defaults are in docs/decisions.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from agrnav.errors import BadArgumentError, is_real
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
    first_prediction_before_plan: bool = field(default=False, metadata={
        "help": "methods with a network: one more call on the first frame, and the robot stands until its "
                "prediction is usable, so the first plan is made with one (false: the first plan, at t = 0, has "
                "none; the first call lands before the first periodic replan)"})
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
    window_lead_m: float = field(default=0.0, metadata={
        "help": "the window's x-y centre lies this far from the robot towards the goal (0: robot-centred, the "
                "paper's local window); at most half the window's narrower x-y side, so the robot stays inside, m"})
    inflation_m: float = field(default=0.4, metadata={
        "help": "obstacle inflation for the search: body radius + one map voxel, m"})
    body_clearance: str = field(default="capsule", metadata={
        "help": "what the inflation covers: 'capsule' = the whole body sphere (robot.radius_m above its lowest "
                "point) with the map's sides and top as obstacles; 'ball' = a ball around the lowest point, no "
                "walls (the rule before overhangs and ceilings were handled; reproduces older rows)"})
    unseen_overhead_m: float | None = field(default=0.5, metadata={
        "help": "never-observed voxels within this x-y distance of the robot and more than the drive-under "
                "clearance (0.8 m) above its lowest point count as obstacles for its plans: a climb does not "
                "rise into space the forward camera has never seen (null: unknown is free everywhere, as the "
                "parents), m"})
    prediction_inflation_m: float | None = field(default=0.3, metadata={
        "help": "margin of a predicted (not observed) voxel for the search, at most inflation_m (default: the "
                "body radius; docs/decisions.md); null = inflation_m, predictions are obstacles like "
                "observations, m"})
    prediction_cost_per_s: float | None = field(default=None, metadata={
        "help": "predictions as a cost instead of a wall: the search charges this much per second a path spends "
                "within a predicted (not observed) voxel's margin, so a prediction steers the plan but never closes "
                "a way, and the optimiser sees only observed obstacles (the ground rate is the search's rho = 10 "
                "per second, flying 5 x that; docs/decisions.md); null = predictions are obstacles (the paper)"})
    prediction_min_confidence: float | None = field(default=None, metadata={
        "help": "a network's voxel is predicted occupied only where its probability of not being empty reaches "
                "this (networks with probabilities; the oracles are exact); null = the class argmax (the paper)"})
    prediction_resolution: Literal["window", "map"] = field(default="window", metadata={
        "help": "'window': each predicted window voxel fills its block of map voxels (the paper); 'map': a "
                "predictor that takes the window's pose (the oracles) answers at the map's resolution, and so does "
                "a network with a fine head (<checkpoint>/fine/, agrnav ssc train-fine); other networks keep "
                "their blocks"})
    prediction_expiry_s: float | None = field(default=None, metadata={
        "help": "a predicted voxel that no later network call renews within this time is dropped (counted in "
                "camera frames); null = predictions stay until replaced or observed, s"})
    esdf_max_distance_m: float = field(default=1.0, metadata={
        "help": "ESDF cap (above the optimiser's 0.4 m clearance), m"})
    local_box_half_m: float | None = field(default=None, metadata={
        "help": "half size (x-y) of the box around the robot where the planner's ESDF and inflation are "
                "refreshed at a replan; null = the planner's receding horizon + 1 m (11 m for ours, 6 m for the "
                "parents' 5 m; sim.planning_maps.with_local_box), m"})
    max_plan_failures: int = field(default=5, metadata={
        "help": "consecutive failed replans with no usable trajectory before 'planner_failure'"})
    plan_retry_s: float = field(default=0.2, metadata={"help": "retry period after a failed replan, sim s"})
    observed_free_wins: bool = field(default=True, metadata={
        "help": "a voxel the map holds as observed free is never blocked by a prediction, however old the "
                "observation (the world is static); False = only observations after the prediction win"})
    prediction_fallback: bool = field(default=True, metadata={
        "help": "methods with a network: when the map with predictions admits no trajectory, plan on the "
                "observed map alone and follow that until a replan with predictions succeeds (docs/decisions.md); "
                "False = the paper's rule, predictions are obstacles like observations"})
    fallback_keep_m: float = field(default=0.0, metadata={
        "help": "the fallback plan keeps the predictions within this x-y distance of the robot (space it may enter "
                "before it sees it settled); 0 = the observed map alone (default: 1.5 m did worse, "
                "docs/decisions.md), m"})
    unknown_is_occupied: bool = field(default=False, metadata={
        "help": "plan with unknown space as occupied (parents: False, unknown is free)"})
    occupancy: OccupancyConfig = field(default_factory=OccupancyConfig, metadata={
        "help": "log-odds map parameters at the parents' 30 Hz (scaled by evidence_rate_hz)"})
    robot: RobotConfig = field(default_factory=RobotConfig, metadata={"help": "vehicle body and tracking"})
    energy: EnergyConfig = field(default_factory=EnergyConfig, metadata={"help": "powers of the modes"})

    def __post_init__(self) -> None:
        positive = ("dt_s", "timeout_s", "goal_tolerance_m", "camera_period_s", "perception_period_s",
                    "replan_period_s", "map_voxel_m", "window_voxel_m", "esdf_max_distance_m",
                    "plan_retry_s", "camera_height_m", "map_height_m", "stall_time_s", "stall_dist_m")
        for name in positive:
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v > 0):
                raise BadArgumentError(f"EpisodeConfig.{name}: expected a finite number > 0, found {v!r}")
        box = self.local_box_half_m
        if box is not None and not (is_real(box) and math.isfinite(box) and box > 0):
            raise BadArgumentError(f"EpisodeConfig.local_box_half_m: expected null or a finite number > 0, "
                                   f"found {box!r}")
        if self.prediction_inflation_m is not None and not (
                isinstance(self.prediction_inflation_m, (int, float)) and math.isfinite(self.prediction_inflation_m)
                and 0 <= self.prediction_inflation_m <= self.inflation_m):
            raise BadArgumentError(f"EpisodeConfig.prediction_inflation_m: expected null or a number in "
                                   f"[0, inflation_m = {self.inflation_m}], found {self.prediction_inflation_m!r}")
        if self.body_clearance not in ("capsule", "ball"):
            raise BadArgumentError(f"EpisodeConfig.body_clearance: expected 'capsule' or 'ball', found "
                                   f"{self.body_clearance!r}")
        if self.prediction_resolution not in ("window", "map"):
            raise BadArgumentError(f"EpisodeConfig.prediction_resolution: expected 'window' or 'map', found "
                                   f"{self.prediction_resolution!r}")
        e = self.prediction_expiry_s
        if e is not None and not (is_real(e) and math.isfinite(e) and e > 0):
            raise BadArgumentError(f"EpisodeConfig.prediction_expiry_s: expected null or a finite number > 0, "
                                   f"found {e!r}")
        c = self.prediction_min_confidence
        if c is not None and not (is_real(c) and 0 < c < 1):
            raise BadArgumentError(f"EpisodeConfig.prediction_min_confidence: expected null or a number in (0, 1), "
                                   f"found {c!r}")
        u = self.unseen_overhead_m
        if u is not None and not (is_real(u) and math.isfinite(u) and u > 0):
            raise BadArgumentError(f"EpisodeConfig.unseen_overhead_m: expected null or a finite number > 0, "
                                   f"found {u!r}")
        c = self.prediction_cost_per_s
        if c is not None and not (is_real(c) and math.isfinite(c) and c > 0):
            raise BadArgumentError(f"EpisodeConfig.prediction_cost_per_s: expected null or a finite number > 0, "
                                   f"found {c!r}")
        for name in ("perception_latency_s", "inflation_m", "evidence_rate_hz", "fallback_keep_m"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v >= 0):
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
        lead, half = self.window_lead_m, 0.5 * min(ws[:2]) * self.window_voxel_m
        if not (is_real(lead) and math.isfinite(lead) and 0 <= lead <= half):
            raise BadArgumentError(f"EpisodeConfig.window_lead_m: expected a number in [0, {half:g}] (half the "
                                   f"window's narrower side), found {lead!r}")
        ratio = self.window_voxel_m / self.map_voxel_m
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise BadArgumentError(f"EpisodeConfig.window_voxel_m: expected a whole multiple of map_voxel_m "
                                   f"({self.map_voxel_m}), found {self.window_voxel_m}")


    @property
    def body_rise_m(self) -> float:
        """How far the body reaches above its reference point for the inflation (agrnav.mapping.inflation):
        the sphere's centre, `robot.radius_m`, with the capsule; 0 with the ball."""
        return float(self.robot.radius_m) if self.body_clearance == "capsule" else 0.0

    @property
    def fallback_active(self) -> bool:
        """Whether a failed plan with predictions is retried on the observed map (prediction_fallback); never
        with predictions as a cost, whose walls are the observed map's already."""
        return bool(self.prediction_fallback) and self.prediction_cost_per_s is None

    @property
    def map_walls(self) -> bool:
        """Whether the map's sides and top are obstacles for the planner (with the capsule)."""
        return self.body_clearance == "capsule"


#: Memory one map voxel costs an episode: the log-odds map, the prediction layer, the planning maps
#: (occupancy, inflation, ESDF) and the fallback's second set. Measured: 52 bytes per voxel at the
#: peak of an `oracle_world` room episode (tracemalloc; 1.2 M voxels, 63 MB); 64 leaves room for the
#: fallback maps of a network method.
MAP_BYTES_PER_VOXEL = 64


def _physical_memory_bytes() -> int | None:
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # not a POSIX system: no check
        return None


def map_grid(world, cfg: EpisodeConfig, memory_bytes: int | None = None):
    """The navigation map: the world's x-y extent, z from the floor to min(world top, map_height_m).

    A map whose episode would need more memory than the machine has (`MAP_BYTES_PER_VOXEL` per voxel
    against `memory_bytes`, default the physical memory) is refused up front, naming the world's size
    and the voxel, instead of failing (or swapping) mid-episode."""
    from agrnav.grid import GridSpec

    hi = np.asarray(world.bounds_max_m, dtype=float).copy()
    hi[2] = min(hi[2], float(world.bounds_min_m[2]) + cfg.map_height_m)
    extent = hi - np.asarray(world.bounds_min_m, dtype=float)
    n = float(np.prod(np.ceil(extent / cfg.map_voxel_m - 1e-9)))
    limit = _physical_memory_bytes() if memory_bytes is None else int(memory_bytes)
    if limit is not None and n * MAP_BYTES_PER_VOXEL > limit:
        raise BadArgumentError(
            f"world {getattr(world, 'name', '?')!r}: expected a map that fits in memory, found "
            f"{extent.round(2).tolist()} m at map_voxel_m {cfg.map_voxel_m} = {n:.3g} voxels, about "
            f"{n * MAP_BYTES_PER_VOXEL / 2**30:.1f} GiB "
            f"for an episode against {limit / 2**30:.1f} GiB here; use a coarser map_voxel_m or a smaller world")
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
