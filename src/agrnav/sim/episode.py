"""One closed-loop navigation episode: sense, predict, update the map, plan, track, meter energy.

AGRNav paper, section V (simulation protocol of Table 1) and the system of its Fig. 2: depth
frames are fused into an occupancy map, a network completes the occluded scene in a robot-centred
window, the prediction enters the map through the method's update rule, the ESDF is refreshed
locally, and the hierarchical planner replans every second (FACTS.md section 4) and whenever the
current trajectory meets a newly known obstacle. The robot tracks the trajectory; its body is
checked against the ground-truth world, never the map.

Time. The loop runs on simulated time in steps of `dt_s`. Camera frames arrive every
`camera_period_s`, perception runs every `perception_period_s`, both on the sim clock, so a run is
deterministic for a seed whatever the machine's load. Stage wall-clock times are measured and
reported, but never feed back into the simulation unless asked (below).

Perception latency. A prediction started at sim time t from the map as it was at t becomes usable
at t + latency: `latency_mode="configured"` (default) uses `perception_latency_s` (deterministic;
the default 0.05 s is the paper's 20 FPS), `"measured"` uses the wall-clock time the network took
on this machine (realistic, not reproducible bit for bit). Until then the planner sees the previous
prediction. Planning is instantaneous in sim time (its wall clock is reported), as in the parents'
simulator where the replan runs between two control ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from agrnav.errors import BadArgumentError
from agrnav.sim.energy import EnergyConfig
from agrnav.sim.robot import RobotConfig


@dataclass(frozen=True)
class EpisodeConfig:
    """Rates, tolerances and maps of one episode (sim time in seconds, lengths in metres)."""

    dt_s: float = field(default=0.05, metadata={"help": "simulation step, s"})
    timeout_s: float = field(default=60.0, metadata={"help": "episode ends as 'timeout' after this sim time, s"})
    goal_tolerance_m: float = field(default=0.5, metadata={"help": "success when within this distance of the goal, m"})
    camera_period_s: float = field(default=0.1, metadata={"help": "depth frame period (10 Hz), sim s"})
    camera_stride_px: int = field(default=4, metadata={
        "help": "pixel stride of the 640x480 depth camera (4 -> 160x120 rays), px"})
    camera_height_m: float = field(default=0.3, metadata={"help": "camera height above the robot position, m"})
    perception_period_s: float = field(default=0.5, metadata={"help": "scene-completion period, sim s"})
    perception_latency_s: float = field(default=0.05, metadata={
        "help": "delay before a prediction is usable (latency_mode=configured), s"})
    latency_mode: Literal["configured", "measured"] = field(default="configured", metadata={
        "help": "'configured' (deterministic) or 'measured' (wall-clock of the network)"})
    replan_period_s: float = field(default=1.0, metadata={"help": "replanning period (parents: 1 s), sim s"})
    map_voxel_m: float = field(default=0.1, metadata={"help": "voxel of the world-sized occupancy map, m"})
    window_voxel_m: float = field(default=0.2, metadata={"help": "voxel of the perception window, m"})
    window_shape: tuple[int, int, int] = field(default=(64, 64, 16), metadata={
        "help": "perception window in voxels (x, y, z), robot-centred"})
    window_z_min_m: float = field(default=-0.2, metadata={"help": "floor of the perception window (layer 0), m"})
    inflation_m: float = field(default=0.4, metadata={
        "help": "obstacle inflation for the search: body radius + one map voxel, m"})
    esdf_max_distance_m: float = field(default=2.0, metadata={"help": "ESDF cap, m"})
    local_box_half_m: float = field(default=7.0, metadata={
        "help": "half size (x-y) of the box around the robot where the planner's map is refreshed, m"})
    max_plan_failures: int = field(default=5, metadata={
        "help": "consecutive failed replans with no usable trajectory before 'planner_failure'"})
    plan_retry_s: float = field(default=0.2, metadata={"help": "retry period after a failed replan, sim s"})
    unknown_is_occupied: bool = field(default=False, metadata={
        "help": "plan with unknown space as occupied (parents: False, unknown is free)"})
    robot: RobotConfig = field(default_factory=RobotConfig, metadata={"help": "vehicle body and tracking"})
    energy: EnergyConfig = field(default_factory=EnergyConfig, metadata={"help": "powers of the modes"})

    def __post_init__(self) -> None:
        positive = ("dt_s", "timeout_s", "goal_tolerance_m", "camera_period_s", "perception_period_s",
                    "replan_period_s", "map_voxel_m", "window_voxel_m", "esdf_max_distance_m", "local_box_half_m",
                    "plan_retry_s", "camera_height_m")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise BadArgumentError(f"EpisodeConfig.{name}: expected a finite number > 0, found {v!r}")
        for name in ("perception_latency_s", "inflation_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise BadArgumentError(f"EpisodeConfig.{name}: expected a finite number >= 0, found {v!r}")
        if self.camera_stride_px < 1:
            raise BadArgumentError(f"EpisodeConfig.camera_stride_px: expected >= 1, found {self.camera_stride_px}")
        if self.max_plan_failures < 1:
            raise BadArgumentError(f"EpisodeConfig.max_plan_failures: expected >= 1, found {self.max_plan_failures}")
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
