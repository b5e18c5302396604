"""What `agrnav replay` is asked to do (`ReplaySettings`, one field per flag) and the check of the settings
before anything is read (each bad value is an error naming its flag)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agrnav.errors import BadArgumentError

CLOCKS = ("header", "log")


@dataclass(frozen=True)
class ReplaySettings:
    """What to replay and how (the flags of `agrnav replay`; None = the simulator's value)."""

    bag: str
    depth_topic: str
    odom_topic: str
    goal_m: tuple[float, float, float]
    out_dir: str
    camera_info_topic: str | None = None
    intrinsics: tuple[float, float, float, float] | None = None  # fx, fy, cx, cy (px), without camera info
    method: str = "agrnav"
    checkpoints_dir: str | None = None
    perception_dtype: str = "auto"
    every: int = 1                     # use every n-th depth message
    max_frames: int | None = None      # of the messages kept by `every`
    plan_every_s: float | None = None  # None: EpisodeConfig.replan_period_s
    perceive_every_s: float | None = None  # None: EpisodeConfig.perception_period_s
    pose_tolerance_s: float = 0.1
    camera_offset_m: tuple[float, float, float] | None = None  # None: (0, 0, EpisodeConfig.camera_height_m)
    camera_pitch_rad: float = 0.0
    pixel_stride: int = 1
    map_bounds_m: tuple[float, float, float, float] | None = None  # xmin, ymin, xmax, ymax; None: from the poses
    clock: str = "header"
    overwrite: bool = False
    rerun: str | None = None           # also write a Rerun recording (.rrd) of the replay (the viewer extra)
    # the simulator's episode settings (EpisodeConfig; None: its defaults): window, update rule, confidence, maps.
    # The camera period is always the recording's; plan_every_s / perceive_every_s, when given, set the two periods
    episode: Any = None
    planner: Any = None                # the planner's settings (PlannerConfig; None: the method's defaults)


def _finite(v, what: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(float(v)) \
            or (positive and not float(v) > 0):
        raise BadArgumentError(f"{what}: expected a finite number{' > 0' if positive else ''}, found {v!r}")
    return float(v)


def _whole(v, what: str, least: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < least:
        raise BadArgumentError(f"{what}: expected a whole number >= {least}, found {v!r}")
    return int(v)


def _check(s: ReplaySettings) -> None:
    from agrnav.planning.planner import PlannerConfig
    from agrnav.sim.episode_config import EpisodeConfig

    for name, cls in (("episode", EpisodeConfig), ("planner", PlannerConfig)):
        v = getattr(s, name)
        if v is not None and not isinstance(v, cls):
            raise BadArgumentError(f"ReplaySettings.{name}: expected None or {cls.__name__}, found "
                                   f"{type(v).__name__}")
    g = s.goal_m
    if not (isinstance(g, (tuple, list)) and len(g) == 3):
        raise BadArgumentError(f"--goal X Y Z: expected 3 numbers, found {g!r}")
    for v in g:
        _finite(v, "--goal X Y Z")
    _whole(s.every, "--every")
    if s.max_frames is not None:
        _whole(s.max_frames, "--max-frames")
    for name, flag in (("plan_every_s", "--plan-every-s"), ("perceive_every_s", "--perceive-every-s")):
        if getattr(s, name) is not None:
            _finite(getattr(s, name), flag, positive=True)
    _finite(s.pose_tolerance_s, "--pose-tolerance-s")
    if s.pose_tolerance_s < 0:
        raise BadArgumentError(f"--pose-tolerance-s: expected a number >= 0, found {s.pose_tolerance_s}")
    _whole(s.pixel_stride, "--pixel-stride")
    if s.clock not in CLOCKS:
        raise BadArgumentError(f"--clock: expected one of {list(CLOCKS)}, found {s.clock!r}")
    if (s.camera_info_topic is None) == (s.intrinsics is None):
        raise BadArgumentError("intrinsics: expected exactly one of --camera-info-topic T or --fx/--fy/--cx/--cy, "
                               f"found camera-info-topic={s.camera_info_topic!r} and intrinsics={s.intrinsics!r}")
    if s.map_bounds_m is not None:
        b = [_finite(v, "--map-bounds XMIN YMIN XMAX YMAX") for v in s.map_bounds_m]
        if len(b) != 4 or not (b[0] < b[2] and b[1] < b[3]):
            raise BadArgumentError(f"--map-bounds XMIN YMIN XMAX YMAX: expected XMIN < XMAX and YMIN < YMAX, found "
                                   f"{list(s.map_bounds_m)}")


__all__ = ["CLOCKS", "ReplaySettings"]
