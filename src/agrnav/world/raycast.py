"""Exact ray-primitive intersection and voxel traversal (numba kernels behind numpy-facing functions).

Ray-box: the slab method (Kay and Kajiya, 1986): the ray is inside the box on the intersection of
the three parameter intervals where it lies between each pair of parallel planes. A vertical
cylinder is the intersection of an infinite vertical cylinder (a quadratic in t over the ray's
horizontal part) and a z slab, both convex, so the same interval intersection gives the side and
the caps exactly. Floor patches are thin boxes whose top face is the floor plane z = 0.

Voxel traversal: Amanatides and Woo (1987), "A fast voxel traversal algorithm for ray tracing";
used to mark the voxels a depth ray crosses as observed (synthetic dataset `invalid` masks).

A ray whose origin lies inside a primitive hits it at t = 0 (the camera is inside an obstacle, so
it sees nothing else). The brute-force kernel tests every ray against every primitive; numba
makes that N x P loop about 28x faster than the equivalent chunked numpy broadcasting
(benchmarks/bench_synth.py). `raycast_indexed` adds a uniform x-y cell grid (our primitives are
vertical extrusions and camera rays run mostly horizontally): each ray walks the cells under its
path (the same 2-D DDA) and stops at the first cell that holds a hit, giving bit-identical
answers (ties included) with fewer tests in cluttered worlds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from agrnav.traversal import mark_all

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


@numba.njit(cache=True, error_model="numpy")
def _test_item(item, nb, ox, oy, oz, dx, dy, dz, boxes, cyls):
    if item < nb:
        return _ray_box(ox, oy, oz, dx, dy, dz, boxes[item])
    return _ray_cylinder(ox, oy, oz, dx, dy, dz, cyls[item - nb])


@numba.njit(cache=True, error_model="numpy")
def _raycast_grid_kernel(origins, dirs, max_range, boxes, box_cls, cyls, cyl_cls, lo, cell, dims, starts, items,
                         t_out, cls_out):
    nb = boxes.shape[0]
    nx, ny = dims[0], dims[1]
    hx = lo[0] + nx * cell
    hy = lo[1] + ny * cell
    mailbox = np.full(nb + cyls.shape[0], -1, dtype=np.int64)
    for r in range(origins.shape[0]):
        ox, oy, oz = origins[r, 0], origins[r, 1], origins[r, 2]
        dx, dy, dz = dirs[r, 0], dirs[r, 1], dirs[r, 2]
        best = math.inf
        best_item = -1
        # Clip the ray's horizontal projection to the index rectangle.
        t0x, t1x = _slab(ox, dx, lo[0], hx)
        t0y, t1y = _slab(oy, dy, lo[1], hy)
        t_enter = max(0.0, max(t0x, t0y))
        t_exit = min(max_range[r], min(t1x, t1y))
        if t_enter <= t_exit:
            px = ox + t_enter * dx
            py = oy + t_enter * dy
            i = min(max(int(math.floor((px - lo[0]) / cell)), 0), nx - 1)
            j = min(max(int(math.floor((py - lo[1]) / cell)), 0), ny - 1)
            si = 1 if dx > 0 else -1
            sj = 1 if dy > 0 else -1
            if abs(dx) > _EPS_DIR:
                tmx = (lo[0] + (i + (1 if dx > 0 else 0)) * cell - ox) / dx
                tdx = cell / abs(dx)
            else:
                tmx = math.inf
                tdx = math.inf
            if abs(dy) > _EPS_DIR:
                tmy = (lo[1] + (j + (1 if dy > 0 else 0)) * cell - oy) / dy
                tdy = cell / abs(dy)
            else:
                tmy = math.inf
                tdy = math.inf
            while True:
                c = i * ny + j
                for q in range(starts[c], starts[c + 1]):
                    it = items[q]
                    if mailbox[it] == r:
                        continue
                    mailbox[it] = r
                    t = _test_item(it, nb, ox, oy, oz, dx, dy, dz, boxes, cyls)
                    # Ties go to the lower index, exactly as in the brute-force kernel.
                    if t < best or (t == best and t < math.inf and it < best_item):
                        best = t
                        best_item = it
                t_cell_exit = min(tmx, tmy)
                # A hit inside the cells visited so far cannot be beaten by primitives further on:
                # any nearer hit point lies in a visited cell, where its primitive is registered.
                if best <= t_cell_exit or t_cell_exit >= t_exit:
                    break
                if tmx <= tmy:
                    i += si
                    tmx += tdx
                    if i < 0 or i >= nx:
                        break
                else:
                    j += sj
                    tmy += tdy
                    if j < 0 or j >= ny:
                        break
        if best > max_range[r] or best_item < 0:
            t_out[r] = math.inf
            cls_out[r] = 0
        else:
            t_out[r] = best
            cls_out[r] = box_cls[best_item] if best_item < nb else cyl_cls[best_item - nb]


@dataclass(frozen=True)
class XYIndex:
    """A uniform x-y grid of cells listing the primitives whose footprint box overlaps each cell (CSR)."""

    lo_xy: np.ndarray      # float64 [2]
    cell_m: float
    dims: np.ndarray       # int64 [2]
    starts: np.ndarray     # int64 [nx * ny + 1]
    items: np.ndarray      # int64 [M]: box index, or num_boxes + cylinder index


def build_xy_index(boxes: np.ndarray, cyls: np.ndarray, cell_m: float | None = None,
                   max_cells: int = 4096) -> XYIndex:
    """Bin packed boxes [B, 6] and cylinders [C, 5] into an x-y cell grid over their footprints.

    Vertical extrusions dominate our scenes and most camera rays run nearly horizontally, so a 2-D
    grid lets a ray test only the primitives near its path and stop at the first cell holding a hit.
    `cell_m` defaults to 1 m, coarsened so that there are at most `max_cells` cells.
    """
    foot_lo = np.concatenate([boxes[:, :2], cyls[:, :2] - cyls[:, 2:3]]).reshape(-1, 2)
    foot_hi = np.concatenate([boxes[:, 3:5], cyls[:, :2] + cyls[:, 2:3]]).reshape(-1, 2)
    if len(foot_lo) == 0:
        return XYIndex(np.zeros(2), 1.0, np.ones(2, dtype=np.int64), np.zeros(2, dtype=np.int64),
                       np.zeros(0, dtype=np.int64))
    lo = foot_lo.min(axis=0)
    hi = foot_hi.max(axis=0)
    ext = np.maximum(hi - lo, 1e-6)
    cell = float(cell_m) if cell_m is not None else max(1.0, math.sqrt(ext[0] * ext[1] / max_cells))
    dims = np.maximum(np.ceil(ext / cell).astype(np.int64), 1)
    i0 = np.clip(np.floor((foot_lo - lo) / cell).astype(np.int64), 0, dims - 1)
    i1 = np.clip(np.floor((foot_hi - lo) / cell).astype(np.int64), 0, dims - 1)
    counts = np.zeros(int(dims[0] * dims[1]), dtype=np.int64)
    cells_of = []
    for k in range(len(foot_lo)):
        ii, jj = np.meshgrid(np.arange(i0[k, 0], i1[k, 0] + 1), np.arange(i0[k, 1], i1[k, 1] + 1), indexing="ij")
        c = (ii * dims[1] + jj).ravel()
        cells_of.append(c)
        counts[c] += 1
    starts = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=starts[1:])
    items = np.empty(starts[-1], dtype=np.int64)
    fill = starts[:-1].copy()
    for k, c in enumerate(cells_of):  # items in each cell stay in primitive order
        items[fill[c]] = k
        fill[c] += 1
    return XYIndex(lo.astype(np.float64), cell, dims, starts, items)


def raycast_indexed(origins: np.ndarray, dirs: np.ndarray, max_range_m, boxes: np.ndarray, box_cls: np.ndarray,
                    cyls: np.ndarray, cyl_cls: np.ndarray, index: XYIndex) -> tuple[np.ndarray, np.ndarray]:
    """`raycast_packed` through an `XYIndex` (same answers, ties included; faster for many primitives)."""
    o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
    n = o.shape[0]
    rng = np.ascontiguousarray(np.broadcast_to(np.asarray(max_range_m, dtype=np.float64), (n,)))
    t = np.empty(n, dtype=np.float64)
    cls = np.empty(n, dtype=np.uint8)
    if n:
        _raycast_grid_kernel(o, d, rng, np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6),
                             np.ascontiguousarray(box_cls, dtype=np.uint8),
                             np.ascontiguousarray(cyls, dtype=np.float64).reshape(-1, 5),
                             np.ascontiguousarray(cyl_cls, dtype=np.uint8), index.lo_xy, float(index.cell_m),
                             index.dims, index.starts, index.items, t, cls)
    return t, cls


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


def traverse_voxels(grid, origins: np.ndarray, dirs: np.ndarray, lengths, include_end: bool = True,
                    out: np.ndarray | None = None) -> np.ndarray:
    """bool [X, Y, Z]: voxels of `grid` crossed by the segments origin + t dir, t in [0, length]
    (the walk of agrnav.traversal: clipped to the grid, corner touches not counted).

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
    use = ln > 0.0
    if not use.any():
        return mask
    o, ends = np.ascontiguousarray(o[use]), np.ascontiguousarray(o[use] + ln[use, None] * d[use])
    nx, ny, nz = (int(s) for s in grid.shape)
    flat = np.zeros(nx * ny * nz, dtype=np.uint8)
    mark_all(o, ends, np.asarray(grid.origin_m, dtype=np.float64), float(grid.voxel_m), nx, ny, nz, flat)
    if include_end:
        ijk = np.floor((ends - np.asarray(grid.origin_m)) / grid.voxel_m).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < np.asarray(grid.shape)), axis=1)
        flat[np.ravel_multi_index(tuple(ijk[inside].T), grid.shape)] = 1
    mask |= flat.reshape(grid.shape).view(bool)
    return mask
