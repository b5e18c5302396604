"""Voxel traversal of line segments (Amanatides and Woo 1987, "A fast voxel traversal algorithm for ray tracing").

The one voxel walk of the project, below both users: the occupancy map (agrnav.mapping.occupancy)
finds the voxels a depth ray passes through on its way from the camera to the measured point (the
misses; the end voxel is the hit), and the synthetic data (agrnav.world.raycast.traverse_voxels)
marks the voxels a camera ray crossed.

Definition (what the tests check against an exact oracle): a segment from `origin` to `end`
visits, in order, the voxel holding `origin` and every voxel of the grid that holds a part of
positive length of the segment, membership by GridSpec's floor rule (voxel i covers [i, i+1)
voxels along each axis, so a segment lying in a voxel face belongs to the voxel above it); the
voxel containing `end` is left out, and so is everything outside the grid's box.
Segments that start outside the box are clipped to it, not dropped. Where the segment crosses
several voxel faces at the same parameter (through an edge or a corner), all those axes step at
once, so voxels the segment only touches in a single point are not reported, like a dense sampling
of the segment. The next-crossing parameters are recomputed from the integer index at each step
instead of being accumulated, so long rays do not drift, and an axis never steps past the end
voxel's index, so the walk always ends on the end voxel (or at the box boundary).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec

#: Crossing parameters closer than this (the segment runs over t in [0, 1]) count as one crossing.
TIE_EPS = 1e-10

_MODE_COUNT = 0
_MODE_WRITE = 1
_MODE_MARK = 2


@numba.njit(cache=True, inline="always")
def _next_t(i, step, q, d):
    if step > 0:
        return (i + 1 - q) / d
    if step < 0:
        return (i - q) / d
    return math.inf


@numba.njit(cache=True, inline="always")
def _entry_index(s, d):
    """Index of the voxel a segment runs into from coordinate s (voxel units) moving with sign d."""
    fl = math.floor(s)
    if d > 0:
        # s a hair below an integer face (rounding of the entry point) is on that face.
        return int(fl) + 1 if fl + 1.0 - s < 1e-9 else int(fl)
    if d < 0:
        return int(fl) - 1 if s - fl < 1e-9 else int(fl)
    return int(fl)


@numba.njit(cache=True)
def walk(ox, oy, oz, ex, ey, ez, org, voxel_m, nx, ny, nz, buf, pos, mode):
    """Walk one segment (world coordinates); count, write flat indices at buf[pos:], or mark buf[flat] = 1."""
    # Voxel coordinates: the grid spans [0, n) on each axis.
    qx = (ox - org[0]) / voxel_m
    qy = (oy - org[1]) / voxel_m
    qz = (oz - org[2]) / voxel_m
    px = (ex - org[0]) / voxel_m
    py = (ey - org[1]) / voxel_m
    pz = (ez - org[2]) / voxel_m
    dx = px - qx
    dy = py - qy
    dz = pz - qz
    # Slab clipping of t in [0, 1] to the box [0, n)^3.
    t0 = 0.0
    t1 = 1.0
    for a in range(3):
        if a == 0:
            q, d, n = qx, dx, nx
        elif a == 1:
            q, d, n = qy, dy, ny
        else:
            q, d, n = qz, dz, nz
        if d == 0.0:
            if q < 0.0 or q >= n:
                return 0
        else:
            ta = (0.0 - q) / d
            tb = (n - q) / d
            if ta > tb:
                ta, tb = tb, ta
            if ta > t0:
                t0 = ta
            if tb < t1:
                t1 = tb
    if t0 > t1:
        return 0
    # End voxel, by the same floor rule and arithmetic as GridSpec.world_to_index.
    jx = int(math.floor(px))
    jy = int(math.floor(py))
    jz = int(math.floor(pz))
    if t1 - t0 <= TIE_EPS:
        # The segment only touches the box in one point (up to the tie tolerance: an edge grazed);
        # it counts when that point is the origin and lies in the box by the floor rule.
        ix = int(math.floor(qx))
        iy = int(math.floor(qy))
        iz = int(math.floor(qz))
        if t0 > 0.0 or ix < 0 or ix >= nx or iy < 0 or iy >= ny or iz < 0 or iz >= nz:
            return 0
        if ix == jx and iy == jy and iz == jz:
            return 0
        flat = (ix * ny + iy) * nz + iz
        if mode == _MODE_WRITE:
            buf[pos] = flat
        elif mode == _MODE_MARK:
            buf[flat] = 1
        return 1
    if t0 > 0.0:
        sx = qx + dx * t0
        sy = qy + dy * t0
        sz = qz + dz * t0
    else:
        sx, sy, sz = qx, qy, qz
    if t0 > 0.0:
        # A clipped segment enters on a box face, possibly on a voxel face too: the voxel it runs
        # into lies above that face when moving up an axis and below it when moving down.
        ix = _entry_index(sx, dx)
        iy = _entry_index(sy, dy)
        iz = _entry_index(sz, dz)
    else:
        ix = int(math.floor(sx))
        iy = int(math.floor(sy))
        iz = int(math.floor(sz))
    # A clipped entry point can round to just outside the box; the true entry voxel is the edge one.
    ix = min(max(ix, 0), nx - 1)
    iy = min(max(iy, 0), ny - 1)
    iz = min(max(iz, 0), nz - 1)
    stx = 1 if dx > 0 else (-1 if dx < 0 else 0)
    sty = 1 if dy > 0 else (-1 if dy < 0 else 0)
    stz = 1 if dz > 0 else (-1 if dz < 0 else 0)
    count = 0
    while True:
        if ix == jx and iy == jy and iz == jz:
            break
        flat = (ix * ny + iy) * nz + iz
        if mode == _MODE_WRITE:
            buf[pos + count] = flat
        elif mode == _MODE_MARK:
            buf[flat] = 1
        count += 1
        # Axes that already sit on the end index are frozen (see the module docstring).
        tx = _next_t(ix, stx, qx, dx) if ix != jx else math.inf
        ty = _next_t(iy, sty, qy, dy) if iy != jy else math.inf
        tz = _next_t(iz, stz, qz, dz) if iz != jz else math.inf
        tm = min(tx, min(ty, tz))
        if tm == math.inf:
            break  # cannot happen for a consistent walk; guards against an endless loop
        if tx <= tm + TIE_EPS:
            ix += stx
        if ty <= tm + TIE_EPS:
            iy += sty
        if tz <= tm + TIE_EPS:
            iz += stz
        if ix < 0 or ix >= nx or iy < 0 or iy >= ny or iz < 0 or iz >= nz:
            break
    return count


@numba.njit(cache=True)
def _count_all(o, e, org, voxel_m, nx, ny, nz, counts):
    dummy = np.empty(0, np.int64)
    for r in range(e.shape[0]):
        k = r if o.shape[0] > 1 else 0
        counts[r] = walk(o[k, 0], o[k, 1], o[k, 2], e[r, 0], e[r, 1], e[r, 2], org, voxel_m, nx, ny, nz,
                          dummy, 0, _MODE_COUNT)


@numba.njit(cache=True)
def _write_all(o, e, org, voxel_m, nx, ny, nz, offsets, out):
    for r in range(e.shape[0]):
        k = r if o.shape[0] > 1 else 0
        walk(o[k, 0], o[k, 1], o[k, 2], e[r, 0], e[r, 1], e[r, 2], org, voxel_m, nx, ny, nz,
              out, offsets[r], _MODE_WRITE)


@numba.njit(cache=True)
def mark_all(o, e, org, voxel_m, nx, ny, nz, mask):
    """Set mask[flat] = 1 (uint8 [X*Y*Z]) for every voxel any segment visits; returns the step total.

    `o` is float64 [1, 3] (one origin for all) or [N, 3]; `e` float64 [N, 3]; both finite.
    This is the occupancy map's hot loop: no index list is materialised.
    """
    total = 0
    for r in range(e.shape[0]):
        k = r if o.shape[0] > 1 else 0
        total += walk(o[k, 0], o[k, 1], o[k, 2], e[r, 0], e[r, 1], e[r, 2], org, voxel_m, nx, ny, nz,
                       mask, 0, _MODE_MARK)
    return total


def _as_segments(origins, ends) -> tuple[np.ndarray, np.ndarray]:
    e = np.asarray(ends)
    if e.ndim != 2 or e.shape[1] != 3 or not np.issubdtype(e.dtype, np.number):
        raise BadArgumentError(f"ends: expected a numeric array [N, 3], found shape {e.shape} dtype {e.dtype}")
    o = np.asarray(origins)
    if not np.issubdtype(o.dtype, np.number):
        raise BadArgumentError(f"origins: expected numbers, found dtype {o.dtype}")
    if o.shape == (3,):
        o = o.reshape(1, 3)
    elif o.shape != e.shape:
        raise BadArgumentError(f"origins: expected shape [3] or {e.shape} (one per end point), found {o.shape}")
    o = np.ascontiguousarray(o, dtype=np.float64)
    e = np.ascontiguousarray(e, dtype=np.float64)
    if not np.all(np.isfinite(o)):
        raise BadArgumentError("origins: expected finite coordinates, found NaN or Inf")
    if not np.all(np.isfinite(e)):
        raise BadArgumentError("ends: expected finite coordinates, found NaN or Inf")
    return o, e


def traverse(grid: GridSpec, origins, ends) -> tuple[np.ndarray, np.ndarray]:
    """Voxels visited by each segment origins[n] -> ends[n] (end voxel excluded, clipped to the grid).

    `origins` is [3] (shared) or [N, 3]; `ends` [N, 3]. Returns (flat int64 [M], offsets int64
    [N + 1]): segment n visits, in order from its origin, the C-order flat indices
    flat[offsets[n]:offsets[n + 1]] (`np.unravel_index(flat, grid.shape)` gives ijk).
    """
    if not isinstance(grid, GridSpec):
        raise BadArgumentError(f"grid: expected a GridSpec, found {type(grid).__name__}")
    o, e = _as_segments(origins, ends)
    nx, ny, nz = grid.shape
    org = grid.origin.astype(np.float64)
    voxel_m = grid.voxel_m
    counts = np.zeros(e.shape[0], dtype=np.int64)
    _count_all(o, e, org, voxel_m, nx, ny, nz, counts)
    offsets = np.zeros(e.shape[0] + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    flat = np.empty(int(offsets[-1]), dtype=np.int64)
    _write_all(o, e, org, voxel_m, nx, ny, nz, offsets, flat)
    return flat, offsets
