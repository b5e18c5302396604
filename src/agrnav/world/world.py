"""World: the ground truth a simulated robot and camera live in (primitives, bounds, start, goal).

The world answers three exact questions: what a ray hits first (the depth camera, AGRNav
section IV's RGB-D input), which voxels of a grid a primitive overlaps (the complete ground truth
that SCONet learns to predict, section III-A), and whether a sphere around the robot touches an
obstacle (the benchmark's collision test, section V). No approximation by sampling: boxes and
cylinders are intersected analytically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.world.primitives import Box, Cylinder, GroundPatch, Primitive, pack_boxes, pack_cylinders
from agrnav.world.raycast import build_xy_index, raycast_indexed

# Faces that sit within this fraction of a voxel of a voxel boundary are treated as lying on it,
# so that a box standing on z = 0 does not leak into the floor layer through round-off.
_FACE_TOL_VOX = 1e-9


def _points(x, what: str) -> tuple[np.ndarray, bool]:
    a = np.asarray(x, dtype=np.float64)
    single = a.ndim == 1
    a2 = a.reshape(1, -1) if single else a
    if a2.ndim != 2 or a2.shape[1] != 3:
        raise BadArgumentError(f"{what}: expected shape [3] or [N, 3], found {a.shape}")
    if not np.all(np.isfinite(a2)):
        raise BadArgumentError(f"{what}: expected finite coordinates, found {np.count_nonzero(~np.isfinite(a2))} "
                               f"NaN/Inf values")
    return a2, single


@dataclass(frozen=True)
class World:
    """A bounded scene of primitives; floor at z = 0; start and goal on the ground (z = 0).

    Every field, required or optional, with its units and default: docs/CONTRACTS.md, "World layout contract".
    """

    name: str
    seed: int
    bounds_min_m: tuple[float, float, float]
    bounds_max_m: tuple[float, float, float]
    primitives: tuple[Primitive, ...]
    start_m: tuple[float, float, float]
    goal_m: tuple[float, float, float]
    #: Heading the robot starts with (rad, about z; 0 = +x). None (the default): towards the goal,
    #: atan2 of goal - start in x-y (0 when they coincide); the field always holds a float afterwards.
    start_yaw_rad: float | None = None
    #: How many layouts the generator drew and rejected before this one (docs/bad_inputs.md row 25).
    resample_count: int = 0
    #: Indices into `primitives` of obstacles placed to be hidden behind others from the start.
    hidden_indices: tuple[int, ...] = ()
    _packed: dict = field(default=None, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        lo = tuple(float(v) for v in np.asarray(self.bounds_min_m, dtype=float).reshape(3))
        hi = tuple(float(v) for v in np.asarray(self.bounds_max_m, dtype=float).reshape(3))
        if not all(math.isfinite(v) for v in lo + hi) or any(h <= low for low, h in zip(lo, hi)):
            raise BadArgumentError(f"World.bounds: expected finite bounds_max_m > bounds_min_m, found {lo}, {hi}")
        prims = tuple(self.primitives)
        for i, p in enumerate(prims):
            if not isinstance(p, (Box, Cylinder, GroundPatch)):
                raise BadArgumentError(f"World.primitives[{i}]: expected Box, Cylinder or GroundPatch, found {p!r}")
        for name in ("start_m", "goal_m"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise BadArgumentError(f"World.{name}: expected 3 finite numbers, found {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(c) for c in v))
        if self.start_yaw_rad is None:
            dx, dy = self.goal_m[0] - self.start_m[0], self.goal_m[1] - self.start_m[1]
            object.__setattr__(self, "start_yaw_rad", math.atan2(dy, dx) if (dx or dy) else 0.0)
        elif isinstance(self.start_yaw_rad, bool) or not isinstance(self.start_yaw_rad, (int, float, np.number)) \
                or not math.isfinite(self.start_yaw_rad):
            raise BadArgumentError(f"World.start_yaw_rad: expected a finite number (rad) or None (towards the goal), "
                                   f"found {self.start_yaw_rad!r}")
        else:
            object.__setattr__(self, "start_yaw_rad", float(self.start_yaw_rad))
        object.__setattr__(self, "bounds_min_m", lo)
        object.__setattr__(self, "bounds_max_m", hi)
        object.__setattr__(self, "primitives", prims)
        object.__setattr__(self, "hidden_indices", tuple(int(i) for i in self.hidden_indices))
        floors = [p.as_box() for p in prims if isinstance(p, GroundPatch)]
        boxes = [p for p in prims if isinstance(p, Box)]
        cyls = [p for p in prims if isinstance(p, Cylinder)]
        ob, ob_cls = pack_boxes(boxes)
        fb, fb_cls = pack_boxes(floors)
        cy, cy_cls = pack_cylinders(cyls)
        object.__setattr__(self, "_packed", {
            # Obstacles first so that, on exact ties at a box's base, the obstacle's class wins.
            "ray_boxes": np.concatenate([ob, fb]), "ray_box_cls": np.concatenate([ob_cls, fb_cls]),
            "obst_boxes": ob, "cyls": cy, "cyl_cls": cy_cls,
        })

    # ----- views ----------------------------------------------------------------------------
    @property
    def obstacles(self) -> tuple[Box | Cylinder, ...]:
        return tuple(p for p in self.primitives if not isinstance(p, GroundPatch))

    @property
    def floors(self) -> tuple[GroundPatch, ...]:
        return tuple(p for p in self.primitives if isinstance(p, GroundPatch))

    def classes(self) -> set[int]:
        """The learning classes of the world's primitives."""
        return {p.cls for p in self.primitives}

    # ----- ray casting ----------------------------------------------------------------------
    def raycast(self, origins_m, dirs, max_range_m=math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Nearest hit along each ray: (t float64 [N], inf on a miss; cls uint8 [N], 0 on a miss).

        `dirs` are normalised here (a zero direction is an error), so t is in metres. Hits beyond
        `max_range_m` (scalar or [N]) are misses. A ray starting inside a primitive hits it at t = 0.
        """
        o, _ = _points(origins_m, "World.raycast.origins_m")
        d, _ = _points(dirs, "World.raycast.dirs")
        if o.shape != d.shape:
            raise BadArgumentError(f"World.raycast: expected origins and dirs of one shape, found {o.shape}, {d.shape}")
        norm = np.linalg.norm(d, axis=1)
        if np.any(norm <= 0):
            raise BadArgumentError(f"World.raycast.dirs: expected non-zero directions, found {np.sum(norm <= 0)} zero")
        rng = np.asarray(max_range_m, dtype=np.float64)
        if np.any(np.isnan(rng)) or np.any(rng < 0):
            raise BadArgumentError(f"World.raycast.max_range_m: expected >= 0, found {max_range_m!r}")
        return self.raycast_unit(o, d / norm[:, None], rng)

    def raycast_unit(self, origins_m: np.ndarray, unit_dirs: np.ndarray, max_range_m) -> tuple[np.ndarray, np.ndarray]:
        """`raycast` without the argument checks, for callers that already hold finite origins and
        unit directions as float64 [N, 3] (the camera); answers are identical."""
        pk = self._packed
        if "xy_index" not in pk:  # built on first use: generators make many worlds that never cast
            pk["xy_index"] = build_xy_index(pk["ray_boxes"], pk["cyls"])
        return raycast_indexed(origins_m, unit_dirs, max_range_m, pk["ray_boxes"], pk["ray_box_cls"], pk["cyls"],
                               pk["cyl_cls"], pk["xy_index"])

    # ----- voxelising -----------------------------------------------------------------------
    def voxelize(self, grid: GridSpec) -> tuple[np.ndarray, np.ndarray]:
        """(occupied bool [X, Y, Z], classes uint8 [X, Y, Z]) of the world in `grid`.

        A voxel (a half-open cube) is occupied when it overlaps a primitive's interior, so thin walls
        are never lost and faces on voxel boundaries do not spill into the neighbour. Floors are
        painted first, then obstacles in list order, so obstacles win over floor and a later
        obstacle over an earlier one (a tree's canopy over its trunk).
        """
        if not isinstance(grid, GridSpec):
            raise BadArgumentError(f"World.voxelize.grid: expected a GridSpec, found {type(grid).__name__}")
        occ = np.zeros(grid.shape, dtype=bool)
        cls = np.zeros(grid.shape, dtype=np.uint8)
        org = grid.origin
        v = grid.voxel_m
        shape = np.asarray(grid.shape)

        def index_range(lo, hi):
            # voxel i = [o + i v, o + (i+1) v) overlaps the open interval (lo, hi) iff
            # i > (lo - o)/v - 1 and i < (hi - o)/v.
            i0 = np.floor((np.asarray(lo) - org[: len(lo)]) / v + _FACE_TOL_VOX).astype(np.int64)
            i1 = np.ceil((np.asarray(hi) - org[: len(hi)]) / v - _FACE_TOL_VOX).astype(np.int64)
            return np.maximum(i0, 0), np.minimum(i1, shape[: len(hi)])  # half-open [i0, i1)

        for p in (*self.floors, *self.obstacles):
            if isinstance(p, GroundPatch):
                p = p.as_box()
            if isinstance(p, Box):
                a, b = index_range(p.min_m, p.max_m)
                if np.any(b <= a):
                    continue
                sl = tuple(slice(int(s), int(e)) for s, e in zip(a, b))
                occ[sl] = True
                cls[sl] = p.cls
                continue
            cx, cy = p.center_xy_m
            r = p.radius_m
            a, b = index_range((cx - r, cy - r, p.z_min_m), (cx + r, cy + r, p.z_max_m))
            if np.any(b <= a):
                continue
            ii = np.arange(a[0], b[0])
            jj = np.arange(a[1], b[1])
            # Closest point of each voxel's x-y rectangle to the axis.
            qx = np.clip(cx, org[0] + ii * v, org[0] + (ii + 1) * v) - cx
            qy = np.clip(cy, org[1] + jj * v, org[1] + (jj + 1) * v) - cy
            inside = (qx[:, None] ** 2 + qy[None, :] ** 2) < r * r * (1.0 - 1e-12)
            sub_occ = occ[a[0]:b[0], a[1]:b[1], a[2]:b[2]]
            sub_cls = cls[a[0]:b[0], a[1]:b[1], a[2]:b[2]]
            sub_occ[inside] = True
            sub_cls[inside] = p.cls
        return occ, cls

    # ----- collisions -----------------------------------------------------------------------
    def collides_sphere(self, center_m, radius_m: float):
        """Does a sphere touch an obstacle's interior or go below the floor (z < 0)?

        Exact: the distance from the centre to a box is the distance to its closest point; to a
        vertical cylinder it combines the radial excess over the radius and the height excess over
        the z span. Touching (distance == radius) is not a collision. Returns bool for one centre
        [3], bool [N] for [N, 3].
        """
        c, single = _points(center_m, "World.collides_sphere.center_m")
        r = float(radius_m)
        if not math.isfinite(r) or r < 0:
            raise BadArgumentError(f"World.collides_sphere.radius_m: expected a finite number >= 0, found {radius_m!r}")
        hit = c[:, 2] - r < 0.0
        pk = self._packed
        boxes = pk["obst_boxes"]
        if len(boxes):
            q = np.clip(c[:, None, :], boxes[None, :, :3], boxes[None, :, 3:])
            d2 = np.sum((c[:, None, :] - q) ** 2, axis=2)
            hit |= np.any(d2 < r * r, axis=1) | np.any(np.all((c[:, None, :] > boxes[None, :, :3])
                                                             & (c[:, None, :] < boxes[None, :, 3:]), axis=2), axis=1)
        cy = pk["cyls"]
        if len(cy):
            rho = np.hypot(c[:, None, 0] - cy[None, :, 0], c[:, None, 1] - cy[None, :, 1])
            dr = np.maximum(rho - cy[None, :, 2], 0.0)
            dz = np.maximum(np.maximum(cy[None, :, 3] - c[:, None, 2], c[:, None, 2] - cy[None, :, 4]), 0.0)
            inside = (rho < cy[None, :, 2]) & (dz == 0.0) & (c[:, None, 2] > cy[None, :, 3]) & (
                c[:, None, 2] < cy[None, :, 4])
            hit |= np.any((dr * dr + dz * dz < r * r) | inside, axis=1)
        return bool(hit[0]) if single else hit

    def clearance_ok(self, xy_m, clearance_m: float) -> bool:
        """Is a ground position at least `clearance_m` (horizontally) from every obstacle near the floor?

        Tested as a sphere of radius `clearance_m` resting on the floor, which touches every obstacle
        whose footprint is closer than the clearance and whose base is lower than 2 x clearance.
        """
        x, y = float(xy_m[0]), float(xy_m[1])
        return not self.collides_sphere((x, y, clearance_m + 1e-9), clearance_m)

    def floor_class(self, xy_m) -> np.ndarray:
        """uint8 [N]: class of the floor patch under each x-y position (0 where there is none)."""
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        out = np.zeros(len(xy), dtype=np.uint8)
        for p in self.floors:  # later patches win, as in voxelize
            m = ((xy[:, 0] >= p.min_xy_m[0]) & (xy[:, 0] <= p.max_xy_m[0])
                 & (xy[:, 1] >= p.min_xy_m[1]) & (xy[:, 1] <= p.max_xy_m[1]))
            out[m] = p.cls
        return out
