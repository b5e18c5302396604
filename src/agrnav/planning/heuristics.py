"""Lower bounds on the cost still ahead of the kinodynamic search (kinodynamic.py uses them).

* `time_effort_heuristic`: the closed-form minimum over the arrival time T of rho T + int |u|^2 of
  the unconstrained double integrator from (p0, v0) to (p1, v1). Per axis the minimum-effort control
  is linear in t and (with dp = p1 - p0) the effort is
      12 dp^2 / T^3 - 12 dp (v0 + v1) / T^2 + 4 (v0^2 + v0 v1 + v1^2) / T ,
  so dJ/dT = 0 is the quartic  rho T^4 - 4 c T^2 + 24 b T - 36 a = 0  with a = |dp|^2,
  b = dp . (v0 + v1), c = |v0|^2 + v0 . v1 + |v1|^2; its positive roots are bracketed between the
  critical points of the quartic (a depressed cubic, in closed form) and refined by safeguarded
  Newton; J is evaluated at each and the least is the heuristic (tested against brute force).
* `min_time_to_rest`, `air_time_ahead`: bang-bang bounds on the air time a robot still needs (to
  come down, or to climb over a barrier and come down).
* `crossing_heights`: per column, the least height the robot must fly over on its way to the goal
  (minimax Dijkstra); `ground_reach`: its zero set by connected-component labelling (the cheap form).
"""

from __future__ import annotations

import hashlib
import math

import numba
import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from agrnav.planning.minheap import heap_pop, heap_push


@numba.njit(cache=True)
def _quartic(rho, a, b, c, t):
    return ((rho * t * t - 4.0 * c) * t + 24.0 * b) * t - 36.0 * a


@numba.njit(cache=True)
def _cost_at(rho, a, b, c, t):
    return rho * t + 12.0 * a / (t * t * t) - 12.0 * b / (t * t) + 4.0 * c / t


@numba.njit(cache=True)
def time_effort_heuristic(p0, v0, p1, v1, rho):
    """(J*, T*): the minimum over T > 0 of rho T + min-effort(T) of the double integrator (see module doc)."""
    a = 0.0
    b = 0.0
    c = 0.0
    for k in range(3):
        dp = p1[k] - p0[k]
        a += dp * dp
        b += dp * (v0[k] + v1[k])
        c += v0[k] * v0[k] + v0[k] * v1[k] + v1[k] * v1[k]
    if a <= 1e-18:
        if c <= 1e-18:
            return 0.0, 0.0
        # Quartic degenerates to T^2 (rho T^2 - 4c) (b = 0 too): one interior minimum.
        t = math.sqrt(4.0 * c / rho)
        return _cost_at(rho, a, b, c, t) if a > 0 else rho * t + 4.0 * c / t, t
    # Critical points of the quartic Q(T) = rho T^4 - 4c T^2 + 24 b T - 36 a solve the depressed
    # cubic T^3 + p T + q = 0 with p = -2c/rho, q = 6b/rho. Q is monotone between them, Q(0) < 0,
    # and each sign change of Q from - to + is a local minimum of J.
    p = -2.0 * c / rho
    q = 6.0 * b / rho
    c0 = -1.0
    c1 = -1.0
    c2 = -1.0
    disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
    if disc > 0:
        s = math.sqrt(disc)
        u = -q / 2.0 + s
        w = -q / 2.0 - s
        c0 = math.copysign(abs(u) ** (1.0 / 3.0), u) + math.copysign(abs(w) ** (1.0 / 3.0), w)
    elif p < 0:
        r = math.sqrt(-p / 3.0)
        arg = 3.0 * q / (2.0 * p) * math.sqrt(-3.0 / p)
        arg = min(1.0, max(-1.0, arg))
        phi = math.acos(arg) / 3.0
        # cos(phi) >= cos(phi - 4pi/3) >= cos(phi - 2pi/3) for phi in [0, pi/3]: already ordered.
        c2 = 2.0 * r * math.cos(phi)
        c1 = 2.0 * r * math.cos(phi - 4.0 * math.pi / 3.0)
        c0 = 2.0 * r * math.cos(phi - 2.0 * math.pi / 3.0)
    # Upper bound on the positive roots: where each of 4cT^2, 24|b|T, 36a is below rho T^4 / 3,
    # Q(T) > 0. Tight, so the Newton iterations from it are few (Cauchy's bound is ~100x looser).
    hi = 1e-9 + max(math.sqrt(12.0 * abs(c) / rho), max((72.0 * abs(b) / rho) ** (1.0 / 3.0),
                                                          (108.0 * a / rho) ** 0.25))
    best = np.inf
    best_t = 0.0
    lo_t = 0.0
    for k in range(4):
        if k == 0:
            hi_t = c0
        elif k == 1:
            hi_t = c1
        elif k == 2:
            hi_t = c2
        else:
            hi_t = hi
        if hi_t <= lo_t or hi_t > hi:
            continue
        qlo = _quartic(rho, a, b, c, lo_t)
        qhi = _quartic(rho, a, b, c, hi_t)
        if not (qlo < 0.0 and qhi >= 0.0):
            lo_t = hi_t
            continue
        a_t = lo_t
        b_t = hi_t
        # Safeguarded Newton (bisection whenever the Newton step leaves the bracket).
        # From the upper end: Q is increasing there and, beyond its inflection, convex, so Newton
        # steps descend monotonically onto the root.
        t = b_t
        for _ in range(60):
            qm = _quartic(rho, a, b, c, t)
            if qm < 0.0:
                a_t = t
            else:
                b_t = t
            dq = (4.0 * rho * t * t - 8.0 * c) * t + 24.0 * b
            t_new = t - qm / dq if dq != 0.0 else 0.5 * (a_t + b_t)
            if not (a_t < t_new < b_t):
                t_new = 0.5 * (a_t + b_t)
            if abs(t_new - t) <= 1e-10 * (1.0 + t):
                t = t_new
                break
            t = t_new
        if t > 0.0:
            j = _cost_at(rho, a, b, c, t)
            if j < best:
                best = j
                best_t = t
        lo_t = hi_t
    return best, best_t


@numba.njit(cache=True)
def min_effort(p0, v0, p1, v1, t):
    """Effort int |u|^2 of the minimum-effort double-integrator trajectory taking time t."""
    e = 0.0
    for k in range(3):
        dp = p1[k] - p0[k]
        e += 12.0 * dp * dp / t ** 3 - 12.0 * dp * (v0[k] + v1[k]) / t ** 2 \
            + 4.0 * (v0[k] ** 2 + v0[k] * v1[k] + v1[k] ** 2) / t
    return e


@numba.njit(cache=True)
def min_time_to_rest(x, v, amax):
    """Least time to bring a 1-D double integrator from (x, v) to (0, 0) with |x''| <= amax
    (bang-bang with one switch; no velocity limit, so a lower bound under one)."""
    s = x + v * abs(v) / (2.0 * amax)  # > 0: above the switching curve, decelerate (u = -a) first
    if s > 0.0:
        return (v + 2.0 * math.sqrt(0.5 * v * v + amax * x)) / amax
    if s < 0.0:
        return (-v + 2.0 * math.sqrt(0.5 * v * v - amax * x)) / amax
    return abs(v) / amax


@numba.njit(cache=True)
def air_time_ahead(z, vz, cross_m, amax):
    """A lower bound on the air time still ahead of a robot at height z, vertical speed vz, that
    must pass over a barrier of height cross_m and then come to rest on the floor: straight down
    when already above it, else up to cross_m (at rest at the peak) and down from there."""
    if z >= cross_m:
        return min_time_to_rest(z, vz, amax)
    return min_time_to_rest(z - cross_m, vz, amax) + 2.0 * math.sqrt(cross_m / amax)


@numba.njit(cache=True)
def lowest_free_heights(occ, k0, voxel):
    """float [X, Y]: each column's lowest free height (m) above the floor voxel layer k0: 0 where the floor
    voxel is free (drivable), inf where the column is blocked to the top."""
    nx, ny, nz = occ.shape
    need = np.empty((nx, ny))
    for i in range(nx):
        for j in range(ny):
            if not occ[i, j, k0]:
                need[i, j] = 0.0
                continue
            need[i, j] = np.inf
            for k in range(k0 + 1, nz):
                if not occ[i, j, k]:
                    need[i, j] = (k - k0) * voxel
                    break
    return need


@numba.njit(cache=True)
def crossing_heights(occ, k0, voxel, gi, gj):
    """float [X, Y]: for every column, the least height (m) the robot must fly over on its way to the
    goal's column (gi, gj): the minimax over 8-connected paths of each column's lowest free height
    (lowest_free_heights). 0 on the goal's drivable component, inf where no path exists. Dijkstra with
    max in place of +."""
    nx, ny = occ.shape[0], occ.shape[1]
    need = lowest_free_heights(occ, k0, voxel)
    out = np.full((nx, ny), np.inf)
    cap = 8 * nx * ny + 1
    hf = np.empty(cap)
    hid = np.empty(cap, dtype=np.int64)
    out[gi, gj] = need[gi, gj]
    size = heap_push(hf, hid, 0, out[gi, gj], gi * ny + gj)
    while size > 0:
        f = hf[0]
        c, size = heap_pop(hf, hid, size)
        i = c // ny
        j = c - i * ny
        if f > out[i, j]:
            continue  # stale entry
        for di in range(-1, 2):
            for dj in range(-1, 2):
                a = i + di
                b = j + dj
                if (di == 0 and dj == 0) or a < 0 or b < 0 or a >= nx or b >= ny:
                    continue
                v = max(f, need[a, b])
                if v < out[a, b] and size < cap:
                    out[a, b] = v
                    size = heap_push(hf, hid, size, v, a * ny + b)
    return out


def ground_reach(occ, k0, gi, gj):
    """float [X, Y]: 0 on the goal's drivable component (free floor voxels k0, 8-connected to the goal's
    column (gi, gj)), 1 elsewhere: which ground nodes must take off. scipy's component labelling, the
    cheap form of crossing_heights(...) == 0 for air_heuristic 'none'."""
    label, _n = ndimage.label(~np.asarray(occ[:, :, k0], dtype=bool), structure=np.ones((3, 3), dtype=bool))
    goal = label[gi, gj]
    if goal == 0:  # the goal's own floor voxel is occupied: no drivable component holds it
        return np.ones(label.shape)
    return np.where(label == goal, 0.0, 1.0)


def route_cost_to_go(occ, k0: int, voxel: float, gi: int, gj: int, ground_per_m: float, air_per_m: float,
                     climb_per_sqrt_m: float) -> np.ndarray:
    """float [X, Y]: the least cost from every column to the goal's column (gi, gj) along an 8-connected
    route over the columns, the robot driving where the floor voxel k0 is free and flying elsewhere.

    Each column is drivable (lowest_free_heights 0), flown (its lowest free height h > 0) or closed (inf).
    A step between neighbouring columns costs its length times the mean of their per-metre rates
    (`ground_per_m` on a drivable column, `air_per_m` on a flown one); a step up into a column whose
    climb term c sqrt(h) (c = `climb_per_sqrt_m`, 0 on drivable columns) is higher than the last one's
    also pays the difference, so a flight pays c sqrt(h_max) for its highest column once (the time up
    to h and back down at the acceleration limit grows with sqrt(h)). inf where the goal cannot be
    reached, and everywhere when the goal's column is closed.

    This is the "holonomic with obstacles" heuristic of hybrid A* (Dolgov et al., "Practical search
    techniques in path planning for autonomous driving", 2008) with the air-ground robot's two modes:
    it ignores the dynamics but knows the detours and barriers of the whole map that the straight-line
    heuristic cannot see (docs/decisions.md, "Route guidance"). scipy's Dijkstra on the reversed
    directed graph (the climb term makes a step's cost depend on its direction).
    """
    need = lowest_free_heights(np.ascontiguousarray(occ, dtype=np.bool_), int(k0), float(voxel))
    nx, ny = need.shape
    out = np.full((nx, ny), np.inf)
    if not np.isfinite(need[gi, gj]):
        return out
    open_ = np.isfinite(need) if math.isfinite(air_per_m) else need == 0.0  # no flight: flown columns closed
    rate = np.where(need == 0.0, float(ground_per_m), float(air_per_m))
    climb = np.where(open_, float(climb_per_sqrt_m) * np.sqrt(np.where(open_, need, 0.0)), 0.0)
    idx = np.arange(nx * ny).reshape(nx, ny)
    src_l, dst_l, w_l = [], [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            # forward step from column a = (i, j) to b = (i + di, j + dj), both open
            a = (slice(max(0, -di), nx - max(0, di)), slice(max(0, -dj), ny - max(0, dj)))
            b = (slice(max(0, di), nx - max(0, -di)), slice(max(0, dj), ny - max(0, -dj)))
            ok = open_[a] & open_[b]
            length = voxel * math.hypot(di, dj)
            w = length * 0.5 * (rate[a] + rate[b]) + np.maximum(climb[b] - climb[a], 0.0)
            # reversed graph: an edge b -> a of the forward step's cost, so distances from the goal are
            # costs to go
            src_l.append(idx[b][ok])
            dst_l.append(idx[a][ok])
            w_l.append(w[ok])
    graph = csr_matrix((np.concatenate(w_l), (np.concatenate(src_l), np.concatenate(dst_l))), shape=(nx * ny,) * 2)
    dist = dijkstra(graph, directed=True, indices=int(gi * ny + gj))
    return dist.reshape(nx, ny)


def route_detour_factor(occ, k0: int, voxel: float, gi: int, gj: int, rho: float, vmax_mps: float, amax_mps2: float,
                        air_ratio: float | None) -> np.ndarray:
    """float [X, Y]: `route_cost_to_go` over the same cost on an empty floor (the octile distance at the ground
    rate), 1 at the goal's column (gi, gj), inf where the route cannot reach it: the search's route guidance.
    A metre costs rho / vmax on the ground and air_ratio times that in the air; a flight's climb to height h
    and back pays the air surcharge (air_ratio - 1) rho over the bang-bang time 4 sqrt(h / amax). air_ratio
    None: no flight (flown columns closed)."""
    ground = rho / vmax_mps
    if air_ratio is None:
        air, climb = math.inf, 0.0
    else:
        air, climb = ground * air_ratio, (air_ratio - 1.0) * rho * 4.0 / math.sqrt(amax_mps2)
    cost = route_cost_to_go(occ, k0, voxel, gi, gj, ground, air, climb)
    di = np.abs(np.arange(cost.shape[0]) - gi)[:, None]
    dj = np.abs(np.arange(cost.shape[1]) - gj)[None, :]
    empty = ground * voxel * (np.maximum(di, dj) + (math.sqrt(2.0) - 1.0) * np.minimum(di, dj))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = cost / empty
    ratio[gi, gj] = 1.0
    return ratio


# The last route_detour_factor answer in this process, under the key of everything it depends on.
_ROUTE_MEMO: dict = {}


def route_detour_factor_memo(occ: np.ndarray, k0: int, voxel: float, gi: int, gj: int, rho: float, vmax_mps: float,
                             amax_mps2: float, air_ratio: float | None) -> np.ndarray:
    """`route_detour_factor`, its last answer kept (read-only) and given again for the same map bytes, cells and
    rates: a replan asks for it in the search and again in commitment's pricing on the same map and goal. The
    map enters the key as a digest of its bytes (a map changed in place gets a new key): 2.6 ms on a
    200 x 200 x 50 map against 23.5 ms for the route (benchmarks/bench_planning.py, "route map")."""
    occ = np.ascontiguousarray(occ, dtype=np.bool_)
    key = (hashlib.blake2b(occ.view(np.uint8).data, digest_size=16).digest(), occ.shape, int(k0), float(voxel),
           int(gi), int(gj), float(rho), float(vmax_mps), float(amax_mps2), air_ratio)
    hit = _ROUTE_MEMO.get(key)
    if hit is not None:
        return hit
    route = route_detour_factor(occ, k0, voxel, gi, gj, rho, vmax_mps, amax_mps2, air_ratio)
    route.flags.writeable = False
    _ROUTE_MEMO.clear()
    _ROUTE_MEMO[key] = route
    return route
