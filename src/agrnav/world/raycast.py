"""Exact ray-primitive intersection and voxel traversal (numba kernels behind numpy-facing functions).

Ray-box: the slab method (Kay and Kajiya, 1986): the ray is inside the box on the intersection of
the three parameter intervals where it lies between each pair of parallel planes. A vertical
cylinder is the intersection of an infinite vertical cylinder (a quadratic in t over the ray's
horizontal part) and a z slab, both convex, so the same interval intersection gives the side and
the caps exactly. Floor patches are thin boxes whose top face is the floor plane z = 0.

Voxel traversal: Amanatides and Woo (1987), "A fast voxel traversal algorithm for ray tracing";
used to mark the voxels a depth ray crosses as observed (synthetic dataset `invalid` masks).

A ray whose origin lies inside a primitive hits it at t = 0 (the camera is inside an obstacle, so
it sees nothing else). One ray of N against P primitives is O(P); numba makes the N x P loop
about 30x faster than the equivalent chunked numpy broadcasting (benchmarks/bench_synth.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS_DIR = 1e-12


@numba.njit(cache=True, error_model="numpy")
def _slab(o: float, d: float, lo: float, hi: float):
    """Parameter interval [t0, t1] where o + t d lies in [lo, hi] (empty when t0 > t1)."""
    if abs(d) < _EPS_DIR:
        if o < lo or o > hi:
            return math.inf, -math.inf
        return -math.inf, math.inf
    inv = 1.0 / d
    ta = (lo - o) * inv
    tb = (hi - o) * inv
    if ta > tb:
        return tb, ta
    return ta, tb


@numba.njit(cache=True, error_model="numpy")
def _ray_box(ox, oy, oz, dx, dy, dz, b):
    t0, t1 = _slab(ox, dx, b[0], b[3])
    ty0, ty1 = _slab(oy, dy, b[1], b[4])
    t0 = max(t0, ty0)
    t1 = min(t1, ty1)
    tz0, tz1 = _slab(oz, dz, b[2], b[5])
    t0 = max(t0, tz0)
    t1 = min(t1, tz1)
    if t0 > t1 or t1 < 0.0:
        return math.inf
    return max(t0, 0.0)


@numba.njit(cache=True, error_model="numpy")
def _ray_cylinder(ox, oy, oz, dx, dy, dz, c):
    # Side: |(o + t d)_xy - c_xy|^2 = r^2, i.e. a t^2 + 2 h t + k = 0 over the horizontal part.
    px = ox - c[0]
    py = oy - c[1]
    r = c[2]
    a = dx * dx + dy * dy
    k = px * px + py * py - r * r
    if a < _EPS_DIR:
        if k > 0.0:
            return math.inf
        t0, t1 = -math.inf, math.inf
    else:
        h = px * dx + py * dy
        disc = h * h - a * k
        if disc < 0.0:
            return math.inf
        s = math.sqrt(disc)
        # Numerically stable roots (avoid cancellation when h is large against s).
        q = -(h + s) if h >= 0.0 else -(h - s)
        if q == 0.0:
            t0, t1 = 0.0, 0.0
        else:
            ra = q / a
            rb = k / q
            t0, t1 = (ra, rb) if ra <= rb else (rb, ra)
    tz0, tz1 = _slab(oz, dz, c[3], c[4])
    t0 = max(t0, tz0)
    t1 = min(t1, tz1)
    if t0 > t1 or t1 < 0.0:
        return math.inf
    return max(t0, 0.0)


@numba.njit(cache=True, error_model="numpy")
def _raycast_kernel(origins, dirs, max_range, boxes, box_cls, cyls, cyl_cls, t_out, cls_out):
    n = origins.shape[0]
    for i in range(n):
        ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        best = math.inf
        best_cls = 0
        for j in range(boxes.shape[0]):
            t = _ray_box(ox, oy, oz, dx, dy, dz, boxes[j])
            if t < best:
                best = t
                best_cls = box_cls[j]
        for j in range(cyls.shape[0]):
            t = _ray_cylinder(ox, oy, oz, dx, dy, dz, cyls[j])
            if t < best:
                best = t
                best_cls = cyl_cls[j]
        if best > max_range[i]:
            best = math.inf
            best_cls = 0
        t_out[i] = best
        cls_out[i] = best_cls


def raycast_packed(origins: np.ndarray, dirs: np.ndarray, max_range_m, boxes: np.ndarray, box_cls: np.ndarray,
                   cyls: np.ndarray, cyl_cls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit of each ray against packed boxes [B, 6] and cylinders [C, 5].

    `origins`, `dirs`: float [N, 3] (dirs need not be unit; t is then in units of |dir|).
    `max_range_m`: scalar or [N]; hits beyond it count as misses. Returns (t float64 [N], inf on a
    miss; cls uint8 [N], 0 on a miss). Ties go to the primitive listed first (boxes before cylinders).
    """
    o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
    n = o.shape[0]
    rng = np.ascontiguousarray(np.broadcast_to(np.asarray(max_range_m, dtype=np.float64), (n,)))
    t = np.empty(n, dtype=np.float64)
    cls = np.empty(n, dtype=np.uint8)
    if n:
        _raycast_kernel(o, d, rng, np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6),
                        np.ascontiguousarray(box_cls, dtype=np.uint8),
                        np.ascontiguousarray(cyls, dtype=np.float64).reshape(-1, 5),
                        np.ascontiguousarray(cyl_cls, dtype=np.uint8), t, cls)
    return t, cls


@numba.njit(cache=True, error_model="numpy")
def _traverse_kernel(origins, dirs, lengths, include_end, origin_g, voxel, shape, out):
    nx, ny, nz = shape[0], shape[1], shape[2]
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = origin_g[a]
        hi[a] = origin_g[a] + shape[a] * voxel
    for r in range(origins.shape[0]):
        length = lengths[r]
        if not length > 0.0:
            continue
        o0, o1, o2 = origins[r, 0], origins[r, 1], origins[r, 2]
        d0, d1, d2 = dirs[r, 0], dirs[r, 1], dirs[r, 2]
        # Clip the segment [0, length] to the grid box so rays starting outside still mark voxels.
        t_enter = 0.0
        t_exit = length
        o = (o0, o1, o2)
        d = (d0, d1, d2)
        for a in range(3):
            ta, tb = _slab(o[a], d[a], lo[a], hi[a])
            t_enter = max(t_enter, ta)
            t_exit = min(t_exit, tb)
        if t_enter >= t_exit:
            continue
        end_inside = t_exit >= length
        # Start voxel: a point slightly inside the clipped segment, robust to starting on a face.
        t_start = t_enter + 1e-9 * max(1.0, length)
        p0 = o0 + t_start * d0
        p1 = o1 + t_start * d1
        p2 = o2 + t_start * d2
        i = min(max(int(math.floor((p0 - lo[0]) / voxel)), 0), nx - 1)
        j = min(max(int(math.floor((p1 - lo[1]) / voxel)), 0), ny - 1)
        k = min(max(int(math.floor((p2 - lo[2]) / voxel)), 0), nz - 1)
        si = 1 if d0 > 0 else -1
        sj = 1 if d1 > 0 else -1
        sk = 1 if d2 > 0 else -1
        if abs(d0) > _EPS_DIR:
            nb = lo[0] + (i + (1 if d0 > 0 else 0)) * voxel
            tmx = (nb - o0) / d0
            tdx = voxel / abs(d0)
        else:
            tmx = math.inf
            tdx = math.inf
        if abs(d1) > _EPS_DIR:
            nb = lo[1] + (j + (1 if d1 > 0 else 0)) * voxel
            tmy = (nb - o1) / d1
            tdy = voxel / abs(d1)
        else:
            tmy = math.inf
            tdy = math.inf
        if abs(d2) > _EPS_DIR:
            nb = lo[2] + (k + (1 if d2 > 0 else 0)) * voxel
            tmz = (nb - o2) / d2
            tdz = voxel / abs(d2)
        else:
            tmz = math.inf
            tdz = math.inf
        while True:
            t_next = min(tmx, tmy, tmz)
            at_end = t_next >= t_exit
            if not at_end or include_end or not end_inside:
                out[i, j, k] = True
            if at_end:
                break
            if tmx <= tmy and tmx <= tmz:
                i += si
                tmx += tdx
                if i < 0 or i >= nx:
                    break
            elif tmy <= tmz:
                j += sj
                tmy += tdy
                if j < 0 or j >= ny:
                    break
            else:
                k += sk
                tmz += tdz
                if k < 0 or k >= nz:
                    break


def traverse_voxels(grid, origins: np.ndarray, dirs: np.ndarray, lengths, include_end: bool = True,
                    out: np.ndarray | None = None) -> np.ndarray:
    """bool [X, Y, Z]: voxels of `grid` crossed by the segments origin + t dir, t in [0, length].

    With `include_end=False` the voxel holding each segment's end point is left out (a free-space
    pass that stops short of the surface hit). `out`, if given, is a bool grid ORed into and returned
    (it is the caller's own accumulator, created by a previous call); otherwise a new grid is made.
    """
    o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
    n = o.shape[0]
    ln = np.ascontiguousarray(np.broadcast_to(np.asarray(lengths, dtype=np.float64), (n,)))
    mask = np.zeros(grid.shape, dtype=bool) if out is None else out
    if mask.shape != tuple(grid.shape) or mask.dtype != bool:
        from agrnav.errors import BadArgumentError
        raise BadArgumentError(f"traverse_voxels.out: expected bool {grid.shape}, found {mask.dtype} {mask.shape}")
    if n:
        _traverse_kernel(o, d, ln, bool(include_end), np.asarray(grid.origin_m, dtype=np.float64),
                         float(grid.voxel_m), np.asarray(grid.shape, dtype=np.int64), mask)
    return mask
