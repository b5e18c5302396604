"""The one inflation rule of the code base: a voxel is inflated when its centre lies within
`radius_m` of the centre of an occupied voxel (a Euclidean ball of centre-to-centre distances),
or, for a body that extends `rise_m` above its reference point, when any point of the vertical
segment from the voxel's centre up to `rise_m` above it does (a capsule); with `walls`, the grid's
four sides and its top count as occupied voxels just outside the grid (the floor does not: the
robot drives on it).

The robot's reference point is its lowest point (agrnav.sim.robot): its body, a sphere of radius r,
reaches 2 r above it. A ball of r + one voxel around the reference point clears the body below and
to the sides but not above, so an obstacle overhead (a tree crown, a table top, a ceiling) could be
met by the top of the body while the ball is still clear. The capsule with `rise_m` = r covers the
body sphere and a voxel of margin everywhere (r + voxel above the sphere's centre, r + voxel + r
above the reference point). For an obstacle that stands on the floor (every voxel below an occupied
one occupied, down to the floor layer) the capsule and the ball block the same voxels, so worlds of
floor-standing boxes and columns plan exactly as with the ball (tested): the capsule only adds
what hangs above free space. docs/decisions.md, "The body against overhangs and ceilings".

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


def _check_voxel(voxel_m: float) -> float:
    if not (isinstance(voxel_m, (int, float, np.floating)) and math.isfinite(voxel_m) and voxel_m > 0):
        raise BadArgumentError(f"voxel_m: expected a finite number > 0, found {voxel_m!r}")
    return float(voxel_m)


def _radius_voxels(radius_m: float, voxel_m: float) -> float:
    if isinstance(radius_m, bool) or not isinstance(radius_m, (int, float, np.integer, np.floating)) \
            or not math.isfinite(radius_m) or radius_m < 0:
        raise BadArgumentError(f"radius_m: expected a finite number >= 0, found {radius_m!r}")
    return float(radius_m) / _check_voxel(voxel_m)


def rise_voxels(rise_m: float, voxel_m: float) -> int:
    """The body's extent above its reference point in whole voxels (rounded to the nearest; a rise
    is a multiple of the voxel in every configuration we ship: 0.3 m at 0.1 m)."""
    if isinstance(rise_m, bool) or not isinstance(rise_m, (int, float, np.integer, np.floating)) \
            or not math.isfinite(rise_m) or rise_m < 0:
        raise BadArgumentError(f"rise_m: expected a finite number >= 0, found {rise_m!r}")
    return int(math.floor(float(rise_m) / _check_voxel(voxel_m) + 0.5))


def ball_offsets(radius_m: float, voxel_m: float) -> np.ndarray:
    """int64 [N, 3]: the index offsets whose centres lie within radius_m of the origin voxel's."""
    rv = _radius_voxels(radius_m, voxel_m)
    r = int(math.floor(rv + 1e-9))
    g = np.arange(-r, r + 1)
    off = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return off[(off ** 2).sum(1) <= rv * rv + _EPS].astype(np.int64)


def body_offsets(radius_m: float, voxel_m: float, rise_m: float = 0.0) -> np.ndarray:
    """int64 [N, 3]: the offsets o such that an occupied voxel at q + o blocks voxel q: the ball of
    `radius_m` around each voxel of the segment from q up to `rise_m` above it (unique rows)."""
    ball = ball_offsets(radius_m, voxel_m)
    k = rise_voxels(rise_m, voxel_m)
    if k == 0:
        return ball
    lifted = np.concatenate([ball + np.array([0, 0, dz]) for dz in range(k + 1)])
    return np.unique(lifted, axis=0)


def _rise(blocked: np.ndarray, k: int) -> np.ndarray:
    """In place: voxel q blocked when any of q, q + 1 z, ..., q + k z is (the capsule from the ball)."""
    if k > 0:
        src = blocked.copy()
        for dz in range(1, min(k, blocked.shape[2] - 1) + 1):
            blocked[:, :, :-dz] |= src[:, :, dz:]
    return blocked


def wall_band(shape, voxel_m: float, radius_m: float, rise_m: float = 0.0) -> np.ndarray:
    """bool `shape`: the voxels the grid's sides and top block under the rule (see the module
    docstring), as if one layer of occupied voxels lay just outside them; the floor blocks nothing.
    The nearest outside voxel of a side is straight across it, so the band is a slab per face."""
    rv = _radius_voxels(radius_m, voxel_m)
    k = rise_voxels(rise_m, voxel_m)
    nx, ny, nz = (int(n) for n in shape)
    reach = int(math.floor(rv + 1e-9))  # voxel i blocks when the outside centre is i + 1 <= rv away
    out = np.zeros((nx, ny, nz), dtype=bool)
    out[:reach] = True
    out[max(nx - reach, 0):] = True
    out[:, :reach] = True
    out[:, max(ny - reach, 0):] = True
    out[:, :, max(nz - reach - k, 0):] = True
    return out


def inflate(occupied: np.ndarray, voxel_m: float, radius_m: float, rise_m: float = 0.0,
            walls: bool = False) -> np.ndarray:
    """bool copy of `occupied` grown by the rule of `radius_m`, `rise_m` and `walls` (see the module
    docstring; the defaults are the plain ball)."""
    mask = np.asarray(occupied, dtype=bool)
    k = rise_voxels(rise_m, voxel_m)
    out = _rise(_ball_inflate(mask, voxel_m, radius_m), k)
    if walls:
        out |= wall_band(mask.shape, voxel_m, radius_m, rise_m)
    return out


def _ball_inflate(mask: np.ndarray, voxel_m: float, radius_m: float) -> np.ndarray:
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


def inflated_from_distance(distance_m: np.ndarray, voxel_m: float, radius_m: float,
                           rise_m: float = 0.0) -> np.ndarray:
    """The same rule (without walls) read off an ESDF whose value is (centre-to-centre distance to
    the nearest occupied voxel) - voxel / 2 (agrnav.mapping.esdf): valid where the ESDF is not capped
    below radius_m. With a rise, `distance_m` must hold whole columns (the full z range of the grid).
    The 1e-4 m slack absorbs the ESDF's float32 rounding; centre distances on the lattice differ by
    far more than that."""
    rv = _radius_voxels(radius_m, voxel_m)
    d = np.asarray(distance_m, dtype=np.float64) + 0.5 * voxel_m
    return _rise(d <= rv * voxel_m + 1e-4, rise_voxels(rise_m, voxel_m))
