"""The numba kernel of the kinodynamic search: the expansion loop of Fast-Planner's hybrid A* (Zhou et al.,
RA-L 2019, section III) with the air-ground extension of TABV / AGRNav (Wang et al. 2024, section IV-C).
kinodynamic.py is its front end (settings, result types, the Python loop around this kernel) and documents
the algorithm; this module holds the numba code and states its data layout in one place: the settings
arrive as two flat arrays indexed by the P_* / IP_* slots, the loop's state between chunks lives in
`counters` (C_* slots, the status a SearchStatus), and the nodes in parallel arrays (one row per node, its
kind one of NODE_*).

Size: one file on purpose. numba compiles helpers from other modules too, but the on-disk cache of a kernel
(cache=True) is invalidated only when the kernel's own file changes, so a helper or slot constant moved to
another file could change while a stale compiled `_search_chunk` keeps running.
"""

from __future__ import annotations

import enum
import math

import numba
import numpy as np

from agrnav.planning.heuristics import air_time_ahead, min_effort, time_effort_heuristic
from agrnav.planning.minheap import heap_pop, heap_push

#: Values of SearchConfig.air_heuristic (the index is the code the numba loop sees).
AIR_HEURISTICS = ("none", "crossing", "landing")
AIR_NONE = AIR_HEURISTICS.index("none")
AIR_CROSSING = AIR_HEURISTICS.index("crossing")
AIR_LANDING = AIR_HEURISTICS.index("landing")


class SearchStatus(enum.IntEnum):
    """Outcome of a search; the numba loop writes these codes into counters[C_STATUS] (RUNNING: not done)."""

    RUNNING = 0
    REACHED_GOAL = 1
    REACHED_HORIZON = 2
    NO_PATH = 3
    BUDGET = 4
    TIMEOUT = 5


# The numba loop gets its settings as two flat arrays (numba has no cheap frozen dataclass); these are
# the slots. Module-level ints are compile-time constants inside numba.
P_VMAX = 0           # velocity limit per axis
P_AMAX = 1           # acceleration limit per axis
P_TAU = 2            # primitive duration
P_RHO = 3            # time weight of the edge cost
P_HORIZON = 4        # receding horizon (inf: the goal lies inside it)
P_GOAL_TOL = 5
P_SHOT_RADIUS = 6
P_W_HEUR = 7         # heuristic weight
P_POS_BIN = 8        # closed-set bins
P_VEL_BIN = 9
P_GROUND_Z = 10      # mode rule: below this is ground
P_AIR_RATIO = 11     # air time charged this many times ground time
P_KMAX = 12          # ground curvature limit
P_VMIN_CURV = 13     # curvature checked above this speed
P_CHECK_STEP = 14    # collision sample spacing
P_PATIENCE = 15      # expansions allowed after the first shot
P_AIR_TERM = 16      # code of SearchConfig.air_heuristic (AIR_NONE, AIR_CROSSING), as a float
N_PARAMS = 17
IP_FRONTIER = 0      # 1: the parent's frontier-only air penalty
IP_ALLOW_FLIGHT = 1
IP_N_CHECK = 2       # upper bound on collision samples per primitive of duration tau
IP_MAX_NODES = 3     # node budget
N_IPARAMS = 4

# counters: the loop's state that survives between chunks, and its result.
C_HEAP_SIZE = 0      # entries on the open heap
C_NODES = 1          # nodes stored
C_EXPANDED = 2       # nodes expanded
C_RESULT = 3         # the node the path ends at (-1: none yet)
C_STATUS = 4         # a SearchStatus code
C_SHOT_NODE = 5      # the cheapest feasible one-shot goal node so far (-1: none)
C_FIRST_SHOT_AT = 6  # the expansion count at the first feasible shot (-1: none), for shot_patience
N_COUNTERS = 7

# Node kinds: how a node was reached from its parent (also Edge.kind).
NODE_ORDINARY = 0    # a constant acceleration held for tau
NODE_LANDING = 1     # x-y constant acceleration, z a cubic down to (0, 0)
NODE_SHOT = 2        # the one-shot cubic to the goal, at rest


# ----- small pieces ----------------------------------------------------------------------------------

@numba.njit(cache=True)
def cubic_coeffs(p0, v0, p1, v1, t):
    """[3, 4] per-axis coefficients c0 + c1 s + c2 s^2 + c3 s^3 of the min-effort trajectory of duration t."""
    c = np.empty((3, 4))
    for k in range(3):
        d = p1[k] - p0[k] - v0[k] * t
        e = v1[k] - v0[k]
        c[k, 0] = p0[k]
        c[k, 1] = v0[k]
        c[k, 2] = (3.0 * d - e * t) / (t * t)
        c[k, 3] = (e * t - 2.0 * d) / (t * t * t)
    return c


@numba.njit(cache=True, inline="always")
def _blocked(occ, origin, inv_vox, x, y, z):
    """True outside the grid, below the floor, or in an inflated-occupied voxel."""
    if z < 0.0:
        return True
    fi = (x - origin[0]) * inv_vox
    fj = (y - origin[1]) * inv_vox
    fk = (z - origin[2]) * inv_vox
    # Compared as floats first: int() of a negative coordinate would truncate towards cell 0.
    if fi < 0.0 or fj < 0.0 or fk < 0.0:
        return True
    i = int(fi)
    j = int(fj)
    k = int(fk)
    if i >= occ.shape[0] or j >= occ.shape[1] or k >= occ.shape[2]:
        return True
    return occ[i, j, k]


@numba.njit(cache=True, inline="always")
def _soft_at(soft, origin, inv_vox, x, y, z):
    """The soft cost rate (per second) of the voxel holding a point that passed _blocked (indices clamped to
    the grid): the planning map's `soft_cost`, e.g. predicted obstacles as a cost instead of a wall."""
    i = min(max(int((x - origin[0]) * inv_vox), 0), soft.shape[0] - 1)
    j = min(max(int((y - origin[1]) * inv_vox), 0), soft.shape[1] - 1)
    k = min(max(int((z - origin[2]) * inv_vox), 0), soft.shape[2] - 1)
    return soft[i, j, k]


@numba.njit(cache=True, inline="always")
def _cell_at(grid2d, origin, inv_vox, x, y):
    """The value of the x-y cell holding (x, y) in a per-column grid [X, Y] (clamped to its edges)."""
    i = min(max(int((x - origin[0]) * inv_vox), 0), grid2d.shape[0] - 1)
    j = min(max(int((y - origin[1]) * inv_vox), 0), grid2d.shape[1] - 1)
    return grid2d[i, j]


@numba.njit(cache=True)
def _state_key(p, v, origin, inv_pos, inv_vel, vmax, nvb):
    """The closed-set bin of state (p, v) as one integer."""
    ix = int(math.floor((p[0] - origin[0]) * inv_pos))
    iy = int(math.floor((p[1] - origin[1]) * inv_pos))
    iz = int(math.floor((p[2] - origin[2]) * inv_pos))
    ivx = int(math.floor((v[0] + vmax) * inv_vel))
    ivy = int(math.floor((v[1] + vmax) * inv_vel))
    ivz = int(math.floor((v[2] + vmax) * inv_vel))
    # 16 bits per position bin (positive after the origin shift), 7 per velocity bin.
    return (((((ix & 0xFFFF) * 65536 + (iy & 0xFFFF)) * 65536 + (iz & 0xFFFF)) * nvb + ivx) * nvb + ivy) * nvb + ivz


@numba.njit(cache=True, inline="always")
def _slot(tkeys, key):
    """Open-addressing slot of `key` in tkeys (-1 = empty): where it is, or the empty slot to put it."""
    mask = tkeys.size - 1
    h = key * 2654435761
    h = (h ^ (h >> 17)) & mask
    while tkeys[h] != -1 and tkeys[h] != key:
        h = (h + 1) & mask
    return h


@numba.njit(cache=True, inline="always")
def _n_samples(reach, check_step, most):
    """Collision samples along a piece that moves at most `reach`: no farther apart than check_step, so slow
    pieces cost few look-ups, at least 2 and at most `most` (the bound for the fastest piece)."""
    return min(most, max(2, int(math.ceil(reach / check_step))))


# ----- heuristic -------------------------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _air_ahead_cost(cross, origin, inv_vox, surcharge, air_term, tau, amax, x, y, z, vz, on_ground):
    """Heuristic surcharge for the air time a node still needs (kinodynamic's module doc); inf: it cannot
    reach the goal."""
    if surcharge <= 0.0:
        return 0.0
    c = _cell_at(cross, origin, inv_vox, x, y)
    if c == np.inf:
        return np.inf
    if on_ground:
        if c <= 0.0:
            return 0.0
        return surcharge * (max(tau, 4.0 * math.sqrt(c / amax)) if air_term == AIR_CROSSING else tau)
    if air_term == AIR_LANDING:
        # the goal is on the floor, so every airborne node must still come down: the least time to
        # rest on the floor, whatever the map (no barrier heights, which the unseen map would make up)
        return surcharge * air_time_ahead(z, vz, 0.0, amax)
    return surcharge * air_time_ahead(z, vz, c, amax) if air_term == AIR_CROSSING else 0.0


@numba.njit(cache=True, inline="always")
def _child_f(g, p, v, goal_p, zero3, rho, w_heur, cross, route, origin, inv_vox, surcharge, air_term, tau, amax,
             on_ground, frontier):
    """f = g + w h + h_air of a new node (inf: it cannot reach the goal). The air-time surcharge is a cost
    every path still has to pay: added unweighted, or the weighted search would rather pay it early (take
    off at once); the plain take-off edge of 'none' stays inside the weighted heuristic (the rule
    before the bound existed).
    With the parent's cost (frontier) an airborne node's f also carries the parent's flying penalty
    10 z + 10 (its g then charges air time at the ground rate).
    Route guidance: h is multiplied by the route's detour factor of the node's column (`route` [X, Y],
    heuristics.route_detour_factor; a 1 x 1 placeholder of 0 when off); a factor below 1 or inf (a column the
    route cannot reach) leaves h as it is, so the route never prunes a node."""
    h, _t = time_effort_heuristic(p, v, goal_p, zero3, rho)
    r = _cell_at(route, origin, inv_vox, p[0], p[1])
    if r > 1.0 and r < np.inf:
        h *= r
    h_air = _air_ahead_cost(cross, origin, inv_vox, surcharge, air_term, tau, amax, p[0], p[1], p[2], v[2], on_ground)
    if h_air == np.inf:
        return np.inf
    # bounds on the air time are added unweighted; the plain take-off edge (ground nodes of 'none' and
    # 'landing') stays weighted, as before the bounds existed
    unweighted = air_term == AIR_CROSSING or (air_term == AIR_LANDING and not on_ground)
    f = g + w_heur * h + (h_air if unweighted else w_heur * h_air)
    if frontier and not on_ground:
        f += 10.0 * p[2] + 10.0
    return f


# ----- primitives: end states and collision checks ---------------------------------------------------

@numba.njit(cache=True, inline="always")
def _hold_acc(p0, v0, ux, uy, uz, dt, n_axes, vmax, p_end, v_end):
    """Write into p_end, v_end the state after holding u for dt on the first n_axes axes; False when the
    velocity limit is broken at the end (velocity is linear in t, so the end is its extreme)."""
    ok = True
    for k in range(n_axes):
        u = ux if k == 0 else (uy if k == 1 else uz)
        v_end[k] = v0[k] + u * dt
        p_end[k] = p0[k] + v0[k] * dt + 0.5 * u * dt * dt
        if abs(v_end[k]) > vmax + 1e-9:
            ok = False
    return ok


@numba.njit(cache=True, inline="always")
def _landing_z(z0, w0, tl, amax):
    """(ok, c2, c3, effort) of the landing's vertical Hermite cubic z(s) = z0 + w0 s + c2 s^2 + c3 s^3 with z(T) = 0,
    z'(T) = 0 over T = tl; ok: its acceleration (linear in s, so extreme at the ends) is within amax."""
    d = -z0 - w0 * tl
    e = -w0
    c2 = (3.0 * d - e * tl) / (tl * tl)
    c3 = (e * tl - 2.0 * d) / (tl * tl * tl)
    a_start = 2.0 * c2
    a_stop = 2.0 * c2 + 6.0 * c3 * tl
    if abs(a_start) > amax + 1e-9 or abs(a_stop) > amax + 1e-9:
        return False, c2, c3, 0.0
    # int (2 c2 + 6 c3 s)^2 ds over [0, T], with a linear: T (a0^2 + a0 a1 + a1^2) / 3.
    return True, c2, c3, tl * (a_start * a_start + a_start * a_stop + a_stop * a_stop) / 3.0


@numba.njit(cache=True)
def _check_shot(coef, t_total, occ, origin, inv_vox, vmax, amax, n_check, ground_z, kmax, vmin_curv, cap, use_cap,
                soft, use_soft):
    """(ok, airborne fraction, soft cost) of the one-shot cubic: collision, floor, velocity, acceleration,
    curvature; the soft cost is the `soft` rate integrated over its samples."""
    # Acceleration is linear in time: its extremes are at the ends.
    for k in range(3):
        if abs(2.0 * coef[k, 2]) > amax + 1e-9 or abs(2.0 * coef[k, 2] + 6.0 * coef[k, 3] * t_total) > amax + 1e-9:
            return False, 0.0, 0.0
    n_air = 0
    pen = 0.0
    dt = t_total / (n_check + 1.0)
    for s in range(n_check + 1):
        t = t_total * s / n_check
        x = coef[0, 0] + t * (coef[0, 1] + t * (coef[0, 2] + t * coef[0, 3]))
        y = coef[1, 0] + t * (coef[1, 1] + t * (coef[1, 2] + t * coef[1, 3]))
        z = coef[2, 0] + t * (coef[2, 1] + t * (coef[2, 2] + t * coef[2, 3]))
        if z < -1e-9 or _blocked(occ, origin, inv_vox, x, y, max(z, 0.0)):
            return False, 0.0, 0.0
        vx = coef[0, 1] + t * (2.0 * coef[0, 2] + 3.0 * t * coef[0, 3])
        vy = coef[1, 1] + t * (2.0 * coef[1, 2] + 3.0 * t * coef[1, 3])
        vz = coef[2, 1] + t * (2.0 * coef[2, 2] + 3.0 * t * coef[2, 3])
        if abs(vx) > vmax + 1e-9 or abs(vy) > vmax + 1e-9 or abs(vz) > vmax + 1e-9:
            return False, 0.0, 0.0
        if use_soft:
            pen += _soft_at(soft, origin, inv_vox, x, y, max(z, 0.0)) * dt
        if z >= ground_z:
            n_air += 1
        else:
            sp = math.sqrt(vx * vx + vy * vy)
            if use_cap and sp > _cell_at(cap, origin, inv_vox, x, y) + 1e-9:
                return False, 0.0, 0.0
            if z < 1e-6 and sp > vmin_curv:
                ax = 2.0 * coef[0, 2] + 6.0 * t * coef[0, 3]
                ay = 2.0 * coef[1, 2] + 6.0 * t * coef[1, 3]
                if abs(vx * ay - vy * ax) > kmax * sp ** 3 + 1e-9:
                    return False, 0.0, 0.0
    return True, n_air / (n_check + 1.0), pen


@numba.njit(cache=True)
def _best_shot(p0, v0, goal_p, zero3, rho, tau, n_check, frontier, air_ratio, occ, origin, inv_vox, cap, use_cap,
               soft, use_soft, vmax, amax, ground_z, kmax, vmin_curv):
    """(cost, duration) of the cheapest feasible one-shot cubic from (p0, v0) to the goal at rest; duration 0:
    none is feasible."""
    _jopt, topt = time_effort_heuristic(p0, v0, goal_p, zero3, rho)
    # The time-optimal T of the heuristic often asks for more than the acceleration limit, so slower
    # shots (1.5, 2, 3 x T*) are tried too.
    best_c = np.inf
    best_t = 0.0
    for mult in range(4):
        if topt <= 0.0:
            break
        t_shot = topt * (1.0 if mult == 0 else (1.5 if mult == 1 else (2.0 if mult == 2 else 3.0)))
        coef = cubic_coeffs(p0, v0, goal_p, zero3, t_shot)
        ns = max(4, int(math.ceil(n_check * t_shot / tau)))
        ok, frac, pen = _check_shot(coef, t_shot, occ, origin, inv_vox, vmax, amax, ns, ground_z, kmax, vmin_curv,
                                    cap, use_cap, soft, use_soft)
        if ok:
            # Air time at the air rate, as for the primitives (the parent's cost: all at the ground rate).
            rate = rho if frontier else rho * (1.0 + (air_ratio - 1.0) * frac)
            c_shot = min_effort(p0, v0, goal_p, zero3, t_shot) + rate * t_shot + pen
            if c_shot < best_c:
                best_c = c_shot
                best_t = t_shot
    return best_c, best_t


# ----- storing nodes ---------------------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _store_node(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, size, n, p, v, g, f, parent,
                ux, uy, uz, dur, kind, ground):
    """Write node n (state, cost, the edge from its parent) and push it on the open heap; new heap size."""
    npos[n, :] = p
    nvel[n, :] = v
    ng[n] = g
    nf[n] = f
    nparent[n] = parent
    nu[n, 0] = ux
    nu[n, 1] = uy
    nu[n, 2] = uz
    ndur[n] = dur
    nkind[n] = kind
    nground[n] = ground
    return heap_push(hf, hid, size, f, n)


@numba.njit(cache=True, inline="always")
def _push_child(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, tkeys, tg, size, count, max_nodes,
                slot, key, p, v, g, f, parent, ux, uy, uz, dur, kind, ground):
    """Store a checked child (ordinary or landing) of cost g and priority f (_child_f) as node `count`:
    (heap size, node count, status).

    Its bin (`slot` of `key` in the table) records g even when the child cannot reach the goal (f = inf, not
    stored): a dearer path to the same bin is then pruned without another check. Status BUDGET, nothing
    stored or recorded: the node budget is spent. (Keep it to at most 30 arguments: CPython compiles a longer
    call as f(*args), which numba cannot inline.)"""
    if count >= max_nodes:
        return size, count, SearchStatus.BUDGET
    tkeys[slot] = key
    tg[slot] = g
    if f == np.inf:
        return size, count, SearchStatus.RUNNING
    size = _store_node(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, size, count, p, v, g, f, parent,
                       ux, uy, uz, dur, kind, ground)
    return size, count + 1, SearchStatus.RUNNING


@numba.njit(cache=True, inline="always")
def _save(counters, size, count):
    """Keep the heap size and node count for the next chunk."""
    counters[C_HEAP_SIZE] = size
    counters[C_NODES] = count


# ----- the search loop -------------------------------------------------------------------------------

@numba.njit(cache=True)
def _search_chunk(occ, origin, voxel, cap, use_cap, soft, use_soft, cross, route, surcharge,
                  start_p, goal_p, params, iparams,
                  npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground,
                  hf, hid, counters, tkeys, tg, tclosed, shot_best, n_iter):
    """Run up to n_iter expansions of the search, resuming from `counters` (C_* slots) and the arrays.

    Settings: params (P_* slots), iparams (IP_* slots). Nodes: one row per node in npos, nvel, ng, nf,
    nparent, nu, ndur, nkind (NODE_*), nground; open heap hf / hid; closed set and best g per state bin
    in the hash table tkeys / tg / tclosed; shot_best[0] the cost of the cheapest shot so far; cross and route
    the per-column grids of the heuristic (_child_f). With use_soft,
    every edge also pays the `soft` rate (per second) of the voxels its samples pass through. The loop
    stops early with counters[C_STATUS] set (a SearchStatus) when the search is over; the caller checks
    the clock between chunks.
    """
    vmax = params[P_VMAX]
    amax = params[P_AMAX]
    tau = params[P_TAU]
    rho = params[P_RHO]
    horizon = params[P_HORIZON]
    goal_tol = params[P_GOAL_TOL]
    shot_radius = params[P_SHOT_RADIUS]
    w_heur = params[P_W_HEUR]
    inv_pos = 1.0 / params[P_POS_BIN]
    inv_vel = 1.0 / params[P_VEL_BIN]
    ground_z = params[P_GROUND_Z]
    air_ratio = params[P_AIR_RATIO]
    kmax = params[P_KMAX]
    vmin_curv = params[P_VMIN_CURV]
    check_step = params[P_CHECK_STEP]
    patience = params[P_PATIENCE]
    air_term = int(params[P_AIR_TERM])
    frontier = iparams[IP_FRONTIER] != 0
    allow_flight = iparams[IP_ALLOW_FLIGHT] != 0
    n_check = iparams[IP_N_CHECK]
    max_nodes = iparams[IP_MAX_NODES]
    inv_vox = 1.0 / voxel
    nvb = int(math.ceil(2.0 * vmax * inv_vel)) + 2
    zero3 = np.zeros(3)
    levels = np.array([-amax, -0.5 * amax, 0.0, 0.5 * amax, amax])
    land_mult = np.array([1.0, 2.0, 3.0])  # landing durations in units of tau
    p_end = np.empty(3)
    v_end = np.empty(3)
    # An edge in the air pays air_ratio times the ground rate per second; the parent's cost instead charges
    # its penalty on the frontier node (in f, _child_f) and every second at the ground rate.
    air_cost = rho * (1.0 if frontier else air_ratio)
    size = counters[C_HEAP_SIZE]
    count = counters[C_NODES]
    for _ in range(n_iter):
        # ----- pop the open node of least f. A shot node is pushed with its full cost (h = 0), so popping
        # one means no open node has a lower f.
        if size == 0:
            counters[C_STATUS] = SearchStatus.NO_PATH
            _save(counters, size, count)
            return
        cur, size = heap_pop(hf, hid, size)
        if nkind[cur] == NODE_SHOT:
            counters[C_RESULT] = cur
            counters[C_STATUS] = SearchStatus.REACHED_GOAL
            _save(counters, size, count)
            return
        # ----- close its bin. The heap keeps stale entries (lazy deletion): skip a bin closed before.
        p0 = npos[cur]
        v0 = nvel[cur]
        key0 = _state_key(p0, v0, origin, inv_pos, inv_vel, vmax, nvb)
        slot0 = _slot(tkeys, key0)
        if tkeys[slot0] == key0 and tclosed[slot0]:
            continue
        tkeys[slot0] = key0
        tclosed[slot0] = True
        tg[slot0] = ng[cur]
        counters[C_EXPANDED] += 1
        # ----- stop tests. Patience: a bounded number of expansions after the first shot may find a cheaper one.
        if counters[C_FIRST_SHOT_AT] >= 0 and counters[C_EXPANDED] - counters[C_FIRST_SHOT_AT] > patience:
            counters[C_RESULT] = counters[C_SHOT_NODE]
            counters[C_STATUS] = SearchStatus.REACHED_GOAL
            _save(counters, size, count)
            return
        dstart = math.sqrt((p0[0] - start_p[0]) ** 2 + (p0[1] - start_p[1]) ** 2 + (p0[2] - start_p[2]) ** 2)
        dgoal = math.sqrt((p0[0] - goal_p[0]) ** 2 + (p0[1] - goal_p[1]) ** 2 + (p0[2] - goal_p[2]) ** 2)
        speed0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
        if dgoal <= goal_tol and speed0 * tau <= goal_tol and nground[cur]:
            counters[C_RESULT] = cur
            counters[C_STATUS] = SearchStatus.REACHED_GOAL
            _save(counters, size, count)
            return
        # ----- near the goal, the one-shot cubic. A feasible shot is not the end: it is pushed as a goal node,
        # and the search ends when one is popped, so a slow shot cannot beat a cheaper path found later.
        if dgoal <= shot_radius and count < max_nodes:
            best_c, best_t = _best_shot(p0, v0, goal_p, zero3, rho, tau, n_check, frontier, air_ratio, occ, origin,
                                        inv_vox, cap, use_cap, soft, use_soft, vmax, amax, ground_z, kmax, vmin_curv)
            if best_t > 0.0 and ng[cur] + best_c < shot_best[0]:
                shot_best[0] = ng[cur] + best_c
                counters[C_SHOT_NODE] = count
                if counters[C_FIRST_SHOT_AT] < 0:
                    counters[C_FIRST_SHOT_AT] = counters[C_EXPANDED]
                # f = g (h is 0 at the goal). Not entered in the bin table: it is never expanded.
                g_shot = ng[cur] + best_c
                size = _store_node(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, size, count, goal_p,
                                   zero3, g_shot, g_shot, cur, 0.0, 0.0, 0.0, best_t, NODE_SHOT, goal_p[2] < ground_z)
                count += 1
        # ----- receding horizon: the first expanded node this far from the start ends the search (tested
        # after the shot, so a shot from this node is still stored and counted).
        if dstart >= horizon:
            counters[C_RESULT] = cur
            counters[C_STATUS] = SearchStatus.REACHED_HORIZON
            _save(counters, size, count)
            return
        # ----- children: for each horizontal acceleration, the ordinary primitives, then the landings
        on_ground = nground[cur]
        for ix in range(5):
            for iy in range(5):
                ux = levels[ix]
                uy = levels[iy]
                for iz in range(5):
                    uz = levels[iz]
                    # On the ground only az = 0 (drive) or, when flight is allowed, az > 0 (take off).
                    if on_ground:
                        if uz < 0.0 or (uz > 0.0 and not allow_flight):
                            continue
                    child_ground = on_ground and uz == 0.0
                    if not _hold_acc(p0, v0, ux, uy, uz, tau, 3, vmax, p_end, v_end):
                        continue
                    if child_ground:
                        p_end[2] = 0.0
                        v_end[2] = 0.0
                    elif p_end[2] < ground_z:
                        continue  # an airborne primitive must end airborne; touch-down is a landing edge
                    unorm2 = ux * ux + uy * uy + uz * uz
                    g = ng[cur] + (unorm2 + (rho if child_ground else air_cost)) * tau
                    # Closed set and best-g pruning first: they are cheaper than the collision check. The bin
                    # is dominated when it is closed or was reached before at no greater cost.
                    # This test and the collision check are written out here, not called as helpers: in these
                    # innermost loops numba's inlined helpers with array arguments add reference counting
                    # (measured: the whole search 5 % slower).
                    key = _state_key(p_end, v_end, origin, inv_pos, inv_vel, vmax, nvb)
                    slot = _slot(tkeys, key)
                    if tkeys[slot] == key and (tclosed[slot] or tg[slot] <= g):
                        continue
                    # Collision check; on the floor also the ground speed cap and the curvature limit.
                    reach = 0.0
                    for k in range(3):
                        u = ux if k == 0 else (uy if k == 1 else uz)
                        reach += abs(v0[k]) * tau + 0.5 * abs(u) * tau * tau
                    nsamp = _n_samples(reach, check_step, n_check)
                    ok = True
                    pen = 0.0
                    for s in range(nsamp, 0, -1):  # far end first: it collides most often
                        t = tau * s / nsamp
                        x = p0[0] + v0[0] * t + 0.5 * ux * t * t
                        y = p0[1] + v0[1] * t + 0.5 * uy * t * t
                        z = 0.0 if child_ground else p0[2] + v0[2] * t + 0.5 * uz * t * t
                        if _blocked(occ, origin, inv_vox, x, y, z):
                            ok = False
                            break
                        if use_soft:
                            pen += _soft_at(soft, origin, inv_vox, x, y, z) * (tau / nsamp)
                        if child_ground:
                            vx = v0[0] + ux * t
                            vy = v0[1] + uy * t
                            sp = math.sqrt(vx * vx + vy * vy)
                            if use_cap and sp > _cell_at(cap, origin, inv_vox, x, y) + 1e-9:
                                ok = False
                                break
                            if sp > vmin_curv and abs(vx * uy - vy * ux) > kmax * sp ** 3 + 1e-9:
                                ok = False
                                break
                    if not ok:
                        continue
                    if pen > 0.0:  # the soft cost, known only now: the bin's best g is tested again
                        g += pen
                        if tkeys[slot] == key and tg[slot] <= g:
                            continue
                    f = _child_f(g, p_end, v_end, goal_p, zero3, rho, w_heur, cross, route, origin, inv_vox, surcharge,
                                 air_term, tau, amax, child_ground, frontier)
                    size, count, status = _push_child(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid,
                                                      tkeys, tg, size, count, max_nodes, slot, key, p_end, v_end, g,
                                                      f, cur, ux, uy, uz, tau, NODE_ORDINARY, child_ground)
                    if status != SearchStatus.RUNNING:
                        counters[C_STATUS] = status
                        _save(counters, size, count)
                        return
                if on_ground:
                    continue
                # Landings (air only): the horizontal acceleration held, z a cubic to rest on the floor.
                for il in range(3):
                    tl = tau * land_mult[il]
                    ok, c2, c3, eff_z = _landing_z(p0[2], v0[2], tl, amax)
                    if not ok:
                        continue
                    if not _hold_acc(p0, v0, ux, uy, 0.0, tl, 2, vmax, p_end, v_end):
                        continue
                    p_end[2] = 0.0
                    v_end[2] = 0.0
                    # The ground speed limits apply from touch-down on.
                    sp = math.sqrt(v_end[0] ** 2 + v_end[1] ** 2)
                    if use_cap and sp > _cell_at(cap, origin, inv_vox, p_end[0], p_end[1]) + 1e-9:
                        continue
                    g = ng[cur] + (ux * ux + uy * uy) * tl + eff_z + air_cost * tl
                    key = _state_key(p_end, v_end, origin, inv_pos, inv_vel, vmax, nvb)
                    slot = _slot(tkeys, key)
                    if tkeys[slot] == key and (tclosed[slot] or tg[slot] <= g):
                        continue  # dominated, as for the ordinary primitives
                    # Collision check (far end first), above the floor and within the vertical speed limit.
                    z0 = p0[2]
                    w0 = v0[2]
                    reach = abs(z0) + abs(w0) * tl
                    for k in range(2):
                        reach += abs(v0[k]) * tl + 0.5 * abs(ux if k == 0 else uy) * tl * tl
                    ns = _n_samples(reach, check_step, n_check * int(land_mult[il]))
                    ok = True
                    pen = 0.0
                    for s in range(ns, 0, -1):
                        t = tl * s / ns
                        x = p0[0] + v0[0] * t + 0.5 * ux * t * t
                        y = p0[1] + v0[1] * t + 0.5 * uy * t * t
                        z = z0 + t * (w0 + t * (c2 + t * c3))
                        vz = w0 + t * (2.0 * c2 + 3.0 * t * c3)
                        if z < -1e-9 or abs(vz) > vmax + 1e-9 or _blocked(occ, origin, inv_vox, x, y, max(z, 0.0)):
                            ok = False
                            break
                        if use_soft:
                            pen += _soft_at(soft, origin, inv_vox, x, y, max(z, 0.0)) * (tl / ns)
                    if not ok:
                        continue
                    if pen > 0.0:
                        g += pen
                        if tkeys[slot] == key and tg[slot] <= g:
                            continue
                    f = _child_f(g, p_end, v_end, goal_p, zero3, rho, w_heur, cross, route, origin, inv_vox, surcharge,
                                 air_term, tau, amax, True, frontier)
                    size, count, status = _push_child(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid,
                                                      tkeys, tg, size, count, max_nodes, slot, key, p_end, v_end, g,
                                                      f, cur, ux, uy, 0.0, tl, NODE_LANDING, True)
                    if status != SearchStatus.RUNNING:
                        counters[C_STATUS] = status
                        _save(counters, size, count)
                        return
    _save(counters, size, count)
