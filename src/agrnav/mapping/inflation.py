"""The one inflation rule of the code base: a voxel is inflated when its centre lies within
`radius_m` of the centre of an occupied voxel (a Euclidean ball of centre-to-centre distances).

The parents inflate the occupancy grid by the robot radius before the kinodynamic search checks
it (docs/facts.md, "Map"); the map, the planner's view of it and the simulator's checks all use
this rule, so a voxel is blocked for one exactly when it is blocked for the others (tested).
Dilation by the ball's offsets for small radii, by an exact Euclidean distance transform
(scipy.ndimage) when the ball holds many voxels.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from agrnav.errors import BadArgumentError

#: Slack on the squared radius (in voxels^2): a centre exactly at the radius is inside.
_EPS = 1e-9
#: Above this many offsets one exact distance transform beats OR-ing shifted copies.
_MAX_SHIFTS = 33


def _radius_voxels(radius_m: float, voxel_m: float) -> float:
    if isinstance(radius_m, bool) or not isinstance(radius_m, (int, float, np.integer, np.floating)) \
            or not math.isfinite(radius_m) or radius_m < 0:
        raise BadArgumentError(f"radius_m: expected a finite number >= 0, found {radius_m!r}")
    if not (isinstance(voxel_m, (int, float, np.floating)) and math.isfinite(voxel_m) and voxel_m > 0):
        raise BadArgumentError(f"voxel_m: expected a finite number > 0, found {voxel_m!r}")
    return float(radius_m) / float(voxel_m)


def ball_offsets(radius_m: float, voxel_m: float) -> np.ndarray:
    """int64 [N, 3]: the index offsets whose centres lie within radius_m of the origin voxel's."""
    rv = _radius_voxels(radius_m, voxel_m)
    r = int(math.floor(rv + 1e-9))
    g = np.arange(-r, r + 1)
    off = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return off[(off ** 2).sum(1) <= rv * rv + _EPS].astype(np.int64)


def inflate(occupied: np.ndarray, voxel_m: float, radius_m: float) -> np.ndarray:
    """bool copy of `occupied` grown by the ball of `radius_m` (see the module docstring)."""
    mask = np.asarray(occupied, dtype=bool)
    rv = _radius_voxels(radius_m, voxel_m)
    if rv < 1.0 or not mask.any():
        return mask.copy()
    off = ball_offsets(radius_m, voxel_m)
    if len(off) > _MAX_SHIFTS:
        return ndimage.distance_transform_edt(~mask) ** 2 <= rv * rv + _EPS
    out = mask.copy()
    shape = mask.shape
    for dx, dy, dz in off:
        if dx == dy == dz == 0:
            continue
        src = tuple(slice(max(0, -d), n - max(0, d)) for d, n in zip((dx, dy, dz), shape))
        dst = tuple(slice(max(0, d), n - max(0, -d)) for d, n in zip((dx, dy, dz), shape))
        out[dst] |= mask[src]
    return out


def inflated_from_distance(distance_m: np.ndarray, voxel_m: float, radius_m: float) -> np.ndarray:
    """The same ball read off an ESDF whose value is (centre-to-centre distance to the nearest
    occupied voxel) - voxel / 2 (agrnav.mapping.esdf): valid where the ESDF is not capped below
    radius_m. The 1e-4 m slack absorbs the ESDF's float32 rounding; centre distances on the lattice
    differ by far more than that."""
    rv = _radius_voxels(radius_m, voxel_m)
    d = np.asarray(distance_m, dtype=np.float64) + 0.5 * voxel_m
    return d <= rv * voxel_m + 1e-4
