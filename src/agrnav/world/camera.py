"""Semantic depth camera: a pinhole model ray-cast exactly against the world.

AGRNav (section IV) perceives with an RGB-D camera; the parent planners simulate a 640 x 480 depth
camera with fx = fy = 387.23 px and a 0.2-5 m depth range (docs/facts.md section 4). Here each pixel
centre (u, v) = (col + 0.5, row + 0.5) casts the ray with pinhole direction ((u - cx) / fx,
(v - cy) / fy, 1) in the optical frame (x right, y down, z forward), i.e. (1, -(u-cx)/fx,
-(v-cy)/fy) in the body frame (x forward, y left, z up). With a pixel stride s, one ray goes
through the centre of each s x s block of pixels. The depth gate applies to pinhole depth (the body-x
component of the hit), as a real depth camera reports it, not to the Euclidean range.

Pose: position, yaw about world z (0 looks along +x) and pitch about the body y axis, with the
right-hand (ROS REP-103) sign: positive pitch tilts the optical axis down. R = Rz(yaw) Ry(pitch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agrnav.errors import BadArgumentError, BadConfigError, is_real
from agrnav.world.world import World

#: Distance a depth hit is pushed along its ray into the surface it hit (m): a hit on a face that
#: lies on a voxel lattice then falls in the solid's voxel, not in the free one in front of it.
INTO_SURFACE_M = 1e-4


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole depth camera intrinsics, range gate and pixel subsampling."""

    width_px: int = field(default=640, metadata={"help": "image width (pixels)"})
    height_px: int = field(default=480, metadata={"help": "image height (pixels)"})
    fx_px: float = field(default=387.23, metadata={"help": "focal length along image x (pixels)"})
    fy_px: float = field(default=387.23, metadata={"help": "focal length along image y (pixels)"})
    cx_px: float | None = field(default=None, metadata={"help": "principal point x (pixels); None = width / 2"})
    cy_px: float | None = field(default=None, metadata={"help": "principal point y (pixels); None = height / 2"})
    min_depth_m: float = field(default=0.2, metadata={"help": "nearest valid pinhole depth (m)"})
    max_depth_m: float = field(default=5.0, metadata={"help": "farthest valid pinhole depth (m)"})
    stride_px: int = field(default=1, metadata={"help": "cast one ray every stride_px pixels in u and v"})

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px", "stride_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise BadConfigError(f"CameraConfig.{name}: expected an integer >= 1, found {v!r}")
        for name in ("fx_px", "fy_px"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v > 0):
                raise BadConfigError(f"CameraConfig.{name}: expected a finite number > 0, found {v!r}")
        for name in ("cx_px", "cy_px"):
            v = getattr(self, name)
            if v is not None and not (is_real(v) and math.isfinite(v)):
                raise BadConfigError(f"CameraConfig.{name}: expected a finite number or None, found {v!r}")
        lo, hi = self.min_depth_m, self.max_depth_m
        if not (is_real(lo) and is_real(hi) and math.isfinite(hi) and 0 <= lo < hi):
            raise BadConfigError(f"CameraConfig: expected 0 <= min_depth_m < max_depth_m < inf, found {lo!r}, {hi!r}")

    @property
    def principal_point_px(self) -> tuple[float, float]:
        cx = self.width_px / 2 if self.cx_px is None else float(self.cx_px)
        cy = self.height_px / 2 if self.cy_px is None else float(self.cy_px)
        return cx, cy

    @property
    def image_shape(self) -> tuple[int, int]:
        """(rows, columns) of the strided image."""
        return -(-self.height_px // self.stride_px), -(-self.width_px // self.stride_px)


@dataclass(frozen=True)
class CameraPose:
    """Camera position (m) and heading: yaw about z (0 = +x), pitch about body y (positive = down)."""

    position_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0

    def __post_init__(self) -> None:
        try:
            p = np.asarray(self.position_m, dtype=float).reshape(-1)
            yaw, pitch = float(self.yaw_rad), float(self.pitch_rad)
        except (TypeError, ValueError):
            raise BadArgumentError(f"CameraPose: expected numbers, found {self!r}") from None
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise BadArgumentError(f"CameraPose.position_m: expected 3 finite numbers, found {self.position_m!r}")
        if not (math.isfinite(yaw) and math.isfinite(pitch)):
            raise BadArgumentError(f"CameraPose: expected finite yaw_rad and pitch_rad, found {yaw!r}, {pitch!r}")
        object.__setattr__(self, "position_m", tuple(float(v) for v in p))
        object.__setattr__(self, "yaw_rad", yaw)
        object.__setattr__(self, "pitch_rad", pitch)

    def rotation(self) -> np.ndarray:
        """Body-to-world rotation R = Rz(yaw) Ry(pitch), float64 [3, 3]."""
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        cp, sp = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        # The product written out (no BLAS call: its kernels round differently on different CPUs, and
        # the simulator's rows must not depend on the machine; docs/decisions.md, "Deterministic benchmark").
        return np.array([[cy * cp, -sy, cy * sp], [sy * cp, cy, sy * sp], [-sp, 0.0, cp]])

    def to_dict(self) -> dict:
        return {"position_m": list(self.position_m), "yaw_rad": self.yaw_rad, "pitch_rad": self.pitch_rad}


@dataclass(frozen=True)
class Capture:
    """What one depth frame saw: world points on surfaces, their classes, and the camera origin."""

    points_m: np.ndarray   # float64 [N, 3]
    classes: np.ndarray    # uint8 [N]
    origin_m: np.ndarray   # float64 [3]


@dataclass(frozen=True)
class Rays:
    """All rays of one frame, hit or not: unit directions, range along them, gated hits."""

    origin_m: np.ndarray    # float64 [3]
    dirs: np.ndarray        # float64 [M, 3], unit
    t_m: np.ndarray         # float64 [M]: distance to the hit, inf where no valid return
    classes: np.ndarray     # uint8 [M]: class hit, 0 where no valid return
    max_t_m: np.ndarray     # float64 [M]: distance along the ray at which pinhole depth = max_depth_m
    too_near: np.ndarray    # bool [M]: the first hit is nearer than min_depth_m (the ray saw nothing)


class DepthCamera:
    """Pinhole semantic depth camera; `capture(world, pose)` ray-casts every (strided) pixel exactly."""

    def __init__(self, cfg: CameraConfig | None = None):
        self.cfg = cfg or CameraConfig()
        c = self.cfg
        cx, cy = c.principal_point_px
        # One ray per stride x stride block, through the block's centre (the pixel centre at
        # stride 1), so that a strided image stays symmetric about the principal point.
        u0 = np.arange(0, c.width_px, c.stride_px)
        v0 = np.arange(0, c.height_px, c.stride_px)
        u = 0.5 * (u0 + np.minimum(u0 + c.stride_px, c.width_px))
        v = 0.5 * (v0 + np.minimum(v0 + c.stride_px, c.height_px))
        uu, vv = np.meshgrid(u, v)  # rows = v (image y), columns = u (image x)
        # Body frame: x forward (optical axis), y left (= -image x), z up (= -image y).
        body = np.stack([np.ones_like(uu), -(uu - cx) / c.fx_px, -(vv - cy) / c.fy_px], axis=-1).reshape(-1, 3)
        self._body_norm = np.linalg.norm(body, axis=1)   # |d| with unit pinhole depth
        self._body_unit = body / self._body_norm[:, None]

    @property
    def num_rays(self) -> int:
        return len(self._body_norm)

    def cast(self, world: World, pose: CameraPose) -> Rays:
        """Every ray of the frame with its gated hit (used for free-space marking as well as points)."""
        if not isinstance(pose, CameraPose):
            raise BadArgumentError(f"DepthCamera.pose: expected a CameraPose, found {type(pose).__name__}")
        if not isinstance(world, World):
            raise BadArgumentError(f"DepthCamera.world: expected a World, found {type(world).__name__}")
        c = self.cfg
        # einsum, not matmul: a [N, 3] x [3, 3] product is faster without BLAS threads.
        dirs = np.einsum("nj,ij->ni", self._body_unit, pose.rotation())
        origin = np.asarray(pose.position_m, dtype=np.float64)
        max_t = c.max_depth_m * self._body_norm
        t, cls = world.raycast_unit(np.broadcast_to(origin, dirs.shape), dirs, max_t)
        near = t < c.min_depth_m * self._body_norm
        t = np.where(near, np.inf, t)
        cls = np.where(near, np.uint8(0), cls).astype(np.uint8)
        return Rays(origin, dirs, t, cls, max_t, near)

    def capture(self, world: World, pose: CameraPose) -> Capture:
        """World points (and classes) hit by rays whose pinhole depth lies in [min_depth_m, max_depth_m]."""
        r = self.cast(world, pose)
        hit = np.isfinite(r.t_m)
        pts = r.origin_m + r.dirs[hit] * r.t_m[hit, None]
        return Capture(pts, r.classes[hit], r.origin_m.copy())

    def depth_image(self, world: World, pose: CameraPose) -> tuple[np.ndarray, np.ndarray]:
        """(pinhole depth float64 [rows, cols], 0 where no valid return; class uint8 [rows, cols])."""
        r = self.cast(world, pose)
        depth = np.where(np.isfinite(r.t_m), r.t_m / self._body_norm, 0.0)
        shape = self.cfg.image_shape
        return depth.reshape(shape), r.classes.reshape(shape)
