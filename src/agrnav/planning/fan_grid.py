"""The grid side of the Fan et al. 2019 baseline (agrnav.planning.fan): its A* (26-connected over coarse
cells, flying cells cost `aerial` times their length plus a height cost, no corner cutting, in numba),
the clearance and free-space checks of its primitives, and the path helpers.

Written as resumable chunks (`_astar_chunk` over state arrays the caller owns) so the planner's time
budget is checked between them; the chunks expand exactly the nodes one uninterrupted search would.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from agrnav.mapping.esdf import trilinear
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.minheap import heap_pop, heap_push

#: Expansions of one A* chunk: the budget is checked between chunks (a chunk takes ~10 ms here).
ASTAR_CHUNK = 20_000


@numba.njit(cache=True)
def _astar_chunk(blocked, goal, aerial, height_cost, cell_m, k_ground, g, parent, closed, hf, hid, size,
                 max_expansions):
    """Up to `max_expansions` A* expansions from the open heap (hf, hid, size) over the state (g,
    parent, closed); returns (hf, hid, size, expansions, reached): the heap may have grown."""
    nx, ny, nz = blocked.shape
    t = (goal[0] * ny + goal[1]) * nz + goal[2]
    cap = hf.shape[0]
    expansions = 0
    reached = False
    while size > 0 and expansions < max_expansions:
        cur, size = heap_pop(hf, hid, size)
        if closed[cur]:
            continue
        closed[cur] = True
        expansions += 1
        if cur == t:
            reached = True
            break
        ci = cur // (ny * nz)
        cj = (cur // nz) % ny
        ck = cur % nz
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    if di == 0 and dj == 0 and dk == 0:
                        continue
                    a = ci + di
                    b = cj + dj
                    c = ck + dk
                    if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz or c < k_ground:
                        continue
                    if blocked[a, b, c]:
                        continue
                    # No corner cutting: a diagonal move is taken only when every cell of the box it
                    # spans is free, so the straight segment between the two centres stays in free
                    # cells. A move past a blocked edge left a path no motion could follow (into a
                    # passage free only in the ground layer, from the layer above: the robot hovered).
                    cut = False
                    for ai in range(0, abs(di) + 1):
                        for bj in range(0, abs(dj) + 1):
                            for ck2 in range(0, abs(dk) + 1):
                                if blocked[ci + ai * di, cj + bj * dj, ck + ck2 * dk]:
                                    cut = True
                    if cut:
                        continue
                    nb = (a * ny + b) * nz + c
                    if closed[nb]:
                        continue
                    step = math.sqrt(di * di + dj * dj + dk * dk) * cell_m
                    if c > k_ground:
                        step = step * aerial + height_cost * (c - k_ground) * cell_m
                    ng = g[cur] + step
                    if ng < g[nb]:
                        g[nb] = ng
                        parent[nb] = cur
                        h = math.sqrt((a - goal[0]) ** 2 + (b - goal[1]) ** 2 + (c - goal[2]) ** 2) * cell_m
                        if size == cap:  # lazy deletion: the heap may hold stale entries; grow it
                            cap *= 2
                            hf2 = np.empty(cap)
                            hid2 = np.empty(cap, dtype=np.int64)
                            hf2[:size] = hf[:size]
                            hid2[:size] = hid[:size]
                            hf = hf2
                            hid = hid2
                        size = heap_push(hf, hid, size, ng + h, nb)
    return hf, hid, size, expansions, reached


@numba.njit(cache=True)
def _astar_path(parent, s, t, ny, nz):
    """The cells [M, 3] from start index s to goal index t along `parent`."""
    count = 1
    x = t
    while x != s:
        x = parent[x]
        count += 1
    out = np.empty((count, 3), dtype=np.int64)
    x = t
    for q in range(count - 1, -1, -1):
        out[q, 0] = x // (ny * nz)
        out[q, 1] = (x // nz) % ny
        out[q, 2] = x % nz
        if q > 0:
            x = parent[x]
    return out


def astar(blocked, start, goal, aerial, height_cost, cell_m, k_ground, max_expansions, deadline=None):
    """Path of cell indices [M, 3] from start to goal (26-connected), or an empty array; None when the
    wall clock passed `deadline` (time.perf_counter() value) first. Runs in chunks of ASTAR_CHUNK
    expansions so the budget is honoured between them; the chunks expand exactly the nodes one
    uninterrupted search would."""
    nx, ny, nz = blocked.shape
    n = nx * ny * nz
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    hf, hid = np.empty(1024), np.empty(1024, dtype=np.int64)
    s = (int(start[0]) * ny + int(start[1])) * nz + int(start[2])
    t = (int(goal[0]) * ny + int(goal[1])) * nz + int(goal[2])
    g[s], hf[0], hid[0] = 0.0, 0.0, s
    size, left = 1, int(max_expansions)
    goal = np.asarray(goal, dtype=np.int64)
    while size > 0 and left > 0:
        hf, hid, size, done, reached = _astar_chunk(blocked, goal, aerial, height_cost, cell_m, k_ground, g, parent,
                                                    closed, hf, hid, size, min(left, ASTAR_CHUNK))
        left -= done
        if reached:
            break
        if deadline is not None and time.perf_counter() > deadline:
            return None
    if not closed[t]:
        return np.empty((0, 3), dtype=np.int64)
    return _astar_path(parent, s, t, ny, nz)


def _pool(occ: np.ndarray, f: int) -> np.ndarray:
    if f <= 1:
        return occ.copy()
    sx, sy, sz = (int(math.ceil(s / f)) for s in occ.shape)
    pad = np.zeros((sx * f, sy * f, sz * f), dtype=bool)
    pad[: occ.shape[0], : occ.shape[1], : occ.shape[2]] = occ
    return pad.reshape(sx, f, sy, f, sz, f).any(axis=(1, 3, 5))


@numba.njit(cache=True)
def _min_clearance(dist, origin, voxel, pts):
    out = np.empty(pts.shape[0])
    for n in range(pts.shape[0]):
        out[n] = trilinear(dist, origin, voxel, pts[n])[0]
    return out


#: A point this close to the face of a free cell counts as free (see `_free`).
FACE_TOLERANCE_M = 1e-3


def _free(pmap: PlanningMap, pts, tol_m: float = FACE_TOLERANCE_M) -> np.ndarray:
    """pmap.is_free(pts), except that a point within tol_m of a free cell's face (or edge, or
    corner) counts as free whichever side of the face rounding puts it on.

    The primitives' positions lie on a lattice aligned with the cells (accelerations in multiples
    of 1 m/s^2 held 0.4 s, from a start on a cell face), so a chain often runs exactly along a face:
    through a passage one cell wide, or where it reverses in front of an obstacle. The executor
    samples the same trajectory at other times and with other rounding, and a point the planner had
    on the free side fell into the blocked cell: the next plan started "inside the inflated map"
    and failed with START_OCCUPIED until the episode ended (room seed 7). Used for the start and
    for every executed primitive, so a state on an accepted trajectory is always a valid start; it
    concedes at most tol_m of the inflation margin.
    """
    pts = np.asarray(pts, dtype=float)
    shape = pts.shape[:-1]
    pts = pts.reshape(-1, 3)
    free = pmap.is_free(pts)
    g = pmap.grid
    frac = (pts - g.origin) / g.voxel_m
    near = np.abs(frac - np.round(frac)) < tol_m / g.voxel_m
    idx = np.flatnonzero(~free & near.any(axis=1))
    if idx.size:
        q, m = pts[idx], near[idx]
        side = np.zeros(idx.size, dtype=bool)
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                for sz in (-1.0, 1.0):
                    side |= pmap.is_free(q + tol_m * m * np.array([sx, sy, sz]))
        free[idx] = side
    return free.reshape(shape)


def _densify(path: np.ndarray, step_m: float) -> np.ndarray:
    """The polyline `path` [M, 3] resampled with points at most step_m apart (vertices kept)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    reps = np.maximum(1, np.ceil(seg / step_m)).astype(int)
    return np.concatenate([path[i] + np.linspace(0, 1, r, endpoint=False)[:, None] * (path[i + 1] - path[i])
                           for i, r in enumerate(reps)] + [path[-1:]])
