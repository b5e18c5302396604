"""Frames of a recording: the pose of each depth frame, the camera on the robot, and a depth image as rays.

The conventions (docs/CONTRACTS.md, "Replay"):
- world frame = the pose topic's frame (the odometry frame), z up, the ground at z = 0 (so a robot
  driving on the ground has z = 0, as in the simulator); the pose is the robot body's (x forward, y left,
  z up: the REP-103 body frame of the simulator, agrnav.world.camera);
- the depth image is in the camera's optical frame (z forward along the optical axis, x right, y down).
  Its axes in the camera's body-like frame (x forward, y left, z up) are x = z_opt, y = -x_opt,
  z = -y_opt (`OPTICAL_TO_BODY`); the camera sits at `offset_m` in the body frame (default: the
  simulator's camera, `EpisodeConfig.camera_height_m` = 0.3 m above the robot's position, looking along
  its heading) and is pitched by `pitch_rad` about the body y axis (positive = looking down, as
  `agrnav.world.camera.CameraPose`): camera-to-world = R_body Ry(pitch) (the optical axes through
  OPTICAL_TO_BODY), camera origin = p_body + R_body offset_m;
- a frame's pose is interpolated at the frame's time between the two pose samples around it (position
  linearly, orientation by spherical linear interpolation) when both lie within `tolerance_s` of it;
  otherwise the nearest sample within `tolerance_s` is used; a frame with no sample that close gets no
  pose (the replay counts and skips it). The robot's velocity is the difference quotient of those two
  samples (of the nearest pair at the ends of the recording; zero with a single sample).

A depth image becomes the simulator's `Rays` (agrnav.world.camera): one ray per used pixel, through
its centre (u, v) = (column, row) in the ROS convention of K, the direction ((u - cx) / fx, (v - cy) / fy,
1) in the optical frame, its range = pinhole depth x |that direction|; the depth gate of the
simulator's camera (`CameraConfig.min_depth_m`, `max_depth_m`) applies: a depth above the gate (or +inf)
is a ray without a return, one below it (or -inf) a ray that saw something too near, and NaN, 0 and
negative finite depths are dropped and counted as invalid (they tell nothing; docs/bad_inputs.md row 3).
`agrnav.sim.depth_fusion` then turns the rays into the map's points exactly as for the simulator's camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.replay.recording import Intrinsics
from agrnav.world.camera import CameraConfig, Rays

#: Optical frame (z forward, x right, y down) -> camera body frame (x forward, y left, z up).
OPTICAL_TO_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def yaw_of(rotation: np.ndarray) -> float:
    """Heading (rad, about world z, 0 = +x) of a body-to-world rotation [3, 3]: the direction of body x."""
    return math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))


def pitch_matrix(pitch_rad: float) -> np.ndarray:
    """Ry(pitch): positive pitch tilts the camera's x axis down (agrnav.world.camera)."""
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class FramePose:
    """The robot's pose at one frame's time, in the world frame."""

    position_m: np.ndarray    # float64 [3]
    rotation: np.ndarray      # float64 [3, 3], body-to-world
    velocity_mps: np.ndarray  # float64 [3]
    quaternion_xyzw: np.ndarray  # float64 [4]
    rule: str                 # "interpolated", "nearest" or "exact"

    @property
    def yaw_rad(self) -> float:
        return yaw_of(self.rotation)


class PoseTrack:
    """The recording's pose samples, sorted by time (a later sample at an equal time replaces an earlier one)."""

    def __init__(self, t_ns, positions_m, quaternions_xyzw) -> None:
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
        q = np.asarray(quaternions_xyzw, dtype=np.float64).reshape(-1, 4)
        if not (len(t) == len(p) == len(q)) or len(t) == 0:
            raise BadArgumentError(f"PoseTrack: expected N >= 1 times, positions and quaternions, found "
                                   f"{len(t)}, {len(p)}, {len(q)}")
        order = np.argsort(t, kind="stable")
        t, p, q = t[order], p[order], q[order]
        keep = np.append(t[1:] != t[:-1], True)  # the last sample of each time
        self.t_ns, self.p, self.q = t[keep], p[keep], q[keep]

    def __len__(self) -> int:
        return len(self.t_ns)

    @property
    def positions_m(self) -> np.ndarray:
        return self.p

    def at(self, t_ns: int, tolerance_s: float) -> FramePose | None:
        """The pose at `t_ns` by the rule of the module doc, or None when no sample lies within `tolerance_s`."""
        from scipy.spatial.transform import Rotation, Slerp

        tol = int(round(tolerance_s * 1e9))
        t = self.t_ns
        n = len(t)
        j = int(np.searchsorted(t, t_ns, side="left"))  # first sample at or after t_ns
        if j < n and t[j] == t_ns:
            lo, hi, rule = j, j, "exact"
        else:
            before, after = j - 1, j
            ok_b = before >= 0 and t_ns - t[before] <= tol
            ok_a = after < n and t[after] - t_ns <= tol
            if ok_b and ok_a:
                lo, hi, rule = before, after, "interpolated"
            elif ok_b or ok_a:
                k = before if ok_b else after
                lo, hi, rule = k, k, "nearest"
            else:
                return None
        if lo == hi:
            p = self.p[lo].copy()
            rot = Rotation.from_quat(self.q[lo])
        else:
            w = (t_ns - t[lo]) / float(t[hi] - t[lo])
            p = self.p[lo] + w * (self.p[hi] - self.p[lo])
            rot = Slerp([0.0, 1.0], Rotation.from_quat(self.q[[lo, hi]]))([w])[0]
        a, b = (lo, hi) if lo != hi else ((lo, lo + 1) if lo + 1 < n else (lo - 1, lo))
        if n < 2:
            v = np.zeros(3)
        else:
            v = (self.p[b] - self.p[a]) / ((t[b] - t[a]) * 1e-9)
        return FramePose(p, rot.as_matrix(), v, rot.as_quat(), rule)


@dataclass(frozen=True)
class CameraMount:
    """Where the depth camera sits on the robot: `offset_m` in the body frame, pitched by `pitch_rad`."""

    offset_m: tuple[float, float, float]
    pitch_rad: float = 0.0

    def __post_init__(self) -> None:
        o = np.asarray(self.offset_m, dtype=float).reshape(-1)
        if o.shape != (3,) or not np.all(np.isfinite(o)) or not math.isfinite(self.pitch_rad):
            raise BadArgumentError(f"camera mount (--camera-offset, --camera-pitch): expected 3 finite offsets (m) "
                                   f"and a finite pitch (rad), found {self.offset_m!r}, {self.pitch_rad!r}")
        object.__setattr__(self, "offset_m", tuple(float(v) for v in o))
        object.__setattr__(self, "pitch_rad", float(self.pitch_rad))

    def camera_pose(self, pose: FramePose) -> tuple[np.ndarray, np.ndarray]:
        """(origin [3], camera-body-to-world rotation [3, 3]) of the camera at the robot pose `pose`."""
        rot = pose.rotation @ pitch_matrix(self.pitch_rad)
        origin = pose.position_m + pose.rotation @ np.asarray(self.offset_m)
        return origin, rot

    def to_dict(self) -> dict:
        return {"offset_m": list(self.offset_m), "pitch_rad": self.pitch_rad}


@dataclass(frozen=True)
class PixelCounts:
    """What became of a frame's used pixels."""

    hits: int = 0        # a depth inside the gate: a point in the map
    no_return: int = 0   # above the gate or +inf: free space up to the range
    too_near: int = 0    # below the gate or -inf: nothing
    invalid: int = 0     # NaN, 0 or negative: dropped

    def __add__(self, other: PixelCounts) -> PixelCounts:
        return PixelCounts(self.hits + other.hits, self.no_return + other.no_return,
                           self.too_near + other.too_near, self.invalid + other.invalid)

    @property
    def total(self) -> int:
        return self.hits + self.no_return + self.too_near + self.invalid

    def to_dict(self) -> dict:
        return {"total": self.total, "hits": self.hits, "no_return": self.no_return, "too_near": self.too_near,
                "invalid_dropped": self.invalid}


class DepthRays:
    """Per-pixel ray directions of one image size and intrinsics (built once, as DepthCamera does)."""

    def __init__(self, intrinsics: Intrinsics, shape: tuple[int, int], stride_px: int = 1,
                 camera: CameraConfig | None = None) -> None:
        rows, cols = (int(n) for n in shape)
        k = intrinsics
        if (k.width_px is not None and k.width_px != cols) or (k.height_px is not None and k.height_px != rows):
            raise BadArgumentError(f"depth image: expected the camera info's size {k.width_px} x {k.height_px} px, "
                                   f"found {cols} x {rows} px")
        if isinstance(stride_px, bool) or not isinstance(stride_px, (int, np.integer)) or stride_px < 1:
            raise BadArgumentError(f"pixel stride (--pixel-stride): expected a whole number >= 1, found {stride_px!r}")
        self.shape = (rows, cols)
        self.stride_px = int(stride_px)
        self.camera = camera or CameraConfig()
        first = (self.stride_px - 1) // 2  # the pixel nearest the centre of each stride x stride block
        self.rows = np.arange(first, rows, self.stride_px)
        self.cols = np.arange(first, cols, self.stride_px)
        vv, uu = np.meshgrid(self.rows.astype(np.float64), self.cols.astype(np.float64), indexing="ij")
        # the optical direction ((u - cx) / fx, (v - cy) / fy, 1) in the body-like frame (OPTICAL_TO_BODY)
        body = np.stack([np.ones_like(uu), -(uu - k.cx_px) / k.fx_px, -(vv - k.cy_px) / k.fy_px],
                        axis=-1).reshape(-1, 3)
        self.norm = np.linalg.norm(body, axis=1)
        self.unit = body / self.norm[:, None]

    def rays(self, depth_m: np.ndarray, origin_m: np.ndarray, rotation: np.ndarray) -> tuple[Rays, PixelCounts]:
        """The frame's rays (agrnav.world.camera.Rays, class 0: a depth image has no semantics) and its counts."""
        if depth_m.shape != self.shape:
            raise BadArgumentError(f"depth image: expected {self.shape[1]} x {self.shape[0]} px like the first "
                                   f"frame, found {depth_m.shape[1]} x {depth_m.shape[0]} px")
        d = depth_m[np.ix_(self.rows, self.cols)].reshape(-1)
        lo, hi = self.camera.min_depth_m, self.camera.max_depth_m
        with np.errstate(invalid="ignore"):
            too_near_inf = d == -np.inf
            invalid = np.isnan(d) | ((d <= 0.0) & ~too_near_inf)
            near = too_near_inf | ((d > 0.0) & (d < lo))
            far = d > hi  # +inf included
        hit = ~(invalid | near | far)
        t = np.full(d.shape, np.inf)
        t[hit] = d[hit] * self.norm[hit]
        dirs = np.einsum("nj,ij->ni", self.unit, rotation)
        rays = Rays(np.asarray(origin_m, dtype=np.float64), dirs, t, np.zeros(d.shape, dtype=np.uint8),
                    hi * self.norm, near | invalid)
        counts = PixelCounts(int(hit.sum()), int(far.sum()), int(near.sum()), int(invalid.sum()))
        return rays, counts


__all__ = ["OPTICAL_TO_BODY", "CameraMount", "DepthRays", "FramePose", "PixelCounts", "PoseTrack", "pitch_matrix",
           "yaw_of"]
