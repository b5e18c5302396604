"""GridSpec: the one place that knows how voxels map to world positions.

Conventions (docs/CONTRACTS.md, "Conventions"): world frame, z up, metres. Arrays over voxels are indexed
[x, y, z] in C order (z fastest). Voxel (i, j, k) covers the half-open box
origin_m + [i, i+1) * voxel_m (likewise j, k); its centre is origin_m + (ijk + 0.5) * voxel_m.
Integer indices are called `ijk`, positions `xyz`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agrnav.errors import BadArgumentError, is_real

#: Largest grid (in voxels) we allow to be described; beyond it allocation would exhaust memory
#: on the machines we target (a bool grid of this size is 2 GiB).
MAX_VOXELS = 2**31


@dataclass(frozen=True)
class GridSpec:
    """A regular voxel grid: `origin_m` is the world position of the min corner of voxel 0."""

    origin_m: tuple[float, float, float]
    voxel_m: float
    shape: tuple[int, int, int]

    def __post_init__(self) -> None:
        origin = tuple(float(v) for v in np.asarray(self.origin_m, dtype=float).reshape(-1))
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise BadArgumentError(f"GridSpec.origin_m: expected 3 finite numbers, found {self.origin_m!r}")
        try:
            voxel = float(self.voxel_m)
        except (TypeError, ValueError):
            raise BadArgumentError(f"GridSpec.voxel_m: expected a positive number, found {self.voxel_m!r}") from None
        if not math.isfinite(voxel) or voxel <= 0:
            raise BadArgumentError(f"GridSpec.voxel_m: expected a finite number > 0, found {self.voxel_m!r}")
        shape_in = tuple(self.shape)
        if len(shape_in) != 3 or not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool)
                                         for n in shape_in):
            raise BadArgumentError(f"GridSpec.shape: expected 3 integers, found {self.shape!r}")
        shape = tuple(int(n) for n in shape_in)
        if min(shape) < 1:
            raise BadArgumentError(f"GridSpec.shape: expected every size >= 1, found {shape}")
        n = shape[0] * shape[1] * shape[2]
        if n > MAX_VOXELS:
            raise BadArgumentError(
                f"GridSpec.shape: {shape} has {n} voxels, more than the limit {MAX_VOXELS}; "
                f"use a coarser voxel_m or a smaller region")
        object.__setattr__(self, "origin_m", origin)
        object.__setattr__(self, "voxel_m", voxel)
        object.__setattr__(self, "shape", shape)

    # ----- construction -------------------------------------------------------------------
    @classmethod
    def from_bounds(cls, min_m, max_m, voxel_m: float) -> GridSpec:
        """The grid of `voxel_m` cubes covering the box [min_m, max_m] (rounded up to whole voxels)."""
        lo = np.asarray(min_m, dtype=float)
        hi = np.asarray(max_m, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
            raise BadArgumentError(f"GridSpec.from_bounds: expected two finite 3-vectors, found {min_m!r}, {max_m!r}")
        if np.any(hi <= lo):
            raise BadArgumentError(f"GridSpec.from_bounds: expected max_m > min_m on every axis, found {lo} and {hi}")
        if not (is_real(voxel_m) and math.isfinite(voxel_m) and voxel_m > 0):
            raise BadArgumentError(f"GridSpec.from_bounds: voxel_m expected a finite number > 0, found {voxel_m!r}")
        shape = tuple(int(n) for n in np.ceil((hi - lo) / voxel_m - 1e-9))
        return cls(tuple(lo), voxel_m, shape)

    @classmethod
    def centered(cls, center_m, voxel_m: float, shape) -> GridSpec:
        """A grid of `shape` whose x-y centre is `center_m[:2]` and whose floor (z min) is `center_m[2]`.

        This is the robot-centred window: the robot stands in the middle of the x-y plane and the
        grid starts at the ground under it.
        """
        c = np.asarray(center_m, dtype=float)
        shape = tuple(int(n) for n in shape)
        origin = (c[0] - shape[0] * voxel_m / 2, c[1] - shape[1] * voxel_m / 2, c[2])
        return cls(origin, voxel_m, shape)

    # ----- derived quantities -------------------------------------------------------------
    @property
    def origin(self) -> np.ndarray:
        return np.asarray(self.origin_m, dtype=float)

    @property
    def size_m(self) -> np.ndarray:
        """Extent of the grid in metres along x, y, z."""
        return np.asarray(self.shape, dtype=float) * self.voxel_m

    @property
    def max_m(self) -> np.ndarray:
        """World position of the max corner of the grid."""
        return self.origin + self.size_m

    @property
    def num_voxels(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    def axis_centers_m(self, axis: int) -> np.ndarray:
        """Centres of the voxels along one axis (0 = x, 1 = y, 2 = z)."""
        return self.origin_m[axis] + (np.arange(self.shape[axis]) + 0.5) * self.voxel_m

    def centers_m(self) -> np.ndarray:
        """Centres of all voxels, float64 [X, Y, Z, 3]."""
        xs, ys, zs = (self.axis_centers_m(a) for a in range(3))
        return np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1)

    # ----- conversions --------------------------------------------------------------------
    def world_to_index(self, xyz) -> np.ndarray:
        """Voxel index (int64 [..., 3]) containing each point; points outside give indices outside."""
        p = np.asarray(xyz, dtype=float)
        return np.floor((p - self.origin) / self.voxel_m).astype(np.int64)

    def index_to_world(self, ijk) -> np.ndarray:
        """Centre (float64 [..., 3]) of each voxel index."""
        return self.origin + (np.asarray(ijk, dtype=float) + 0.5) * self.voxel_m

    def contains_index(self, ijk) -> np.ndarray:
        """bool [...]: which indices lie inside the grid (negative indices are outside, never wrapped)."""
        idx = np.asarray(ijk)
        return np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=-1)

    def contains_point(self, xyz) -> np.ndarray:
        """bool [...]: which finite points lie inside the grid's box (upper bound excluded)."""
        p = np.asarray(xyz, dtype=float)
        finite = np.all(np.isfinite(p), axis=-1)
        with np.errstate(invalid="ignore"):
            inside = np.all((p >= self.origin) & (p < self.max_m), axis=-1)
        return finite & inside

    def flat_index(self, ijk) -> np.ndarray:
        """C-order flat index of in-bounds voxel indices (x * Y * Z + y * Z + z)."""
        idx = np.asarray(ijk, dtype=np.int64)
        return (idx[..., 0] * self.shape[1] + idx[..., 1]) * self.shape[2] + idx[..., 2]

    def points_to_occupancy(self, xyz) -> np.ndarray:
        """bool [X, Y, Z]: voxels that contain at least one of the points (outside points dropped)."""
        p = np.asarray(xyz, dtype=float).reshape(-1, 3)
        occ = np.zeros(self.shape, dtype=bool)
        keep = self.contains_point(p)
        ijk = self.world_to_index(p[keep])
        occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
        return occ

    def with_shape_check(self, array: np.ndarray, name: str) -> np.ndarray:
        """Return `array` if its leading three dims match this grid, else raise naming `name`."""
        a = np.asarray(array)
        if a.shape[:3] != self.shape:
            raise BadArgumentError(f"{name}: expected shape {self.shape}, found {a.shape}")
        return a

    def to_dict(self) -> dict:
        return {"origin_m": list(self.origin_m), "voxel_m": self.voxel_m, "shape": list(self.shape)}

    @classmethod
    def from_dict(cls, d: dict) -> GridSpec:
        try:
            return cls(tuple(d["origin_m"]), float(d["voxel_m"]), tuple(int(n) for n in d["shape"]))
        except KeyError as e:
            raise BadArgumentError(f"GridSpec.from_dict: missing key {e.args[0]!r} in {d!r}") from None
