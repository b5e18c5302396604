"""Kinodynamic hybrid A* for an air-ground robot (the planner's front end).

Algorithm: Fast-Planner's kinodynamic path search (Zhou et al., "Robust and Efficient Quadrotor
Trajectory Generation for Fast Autonomous Flight", RA-L 2019, section III), as extended to
air-ground robots by TABV (Zhang et al. 2022) and AGRNav (Wang et al. 2024, section IV-C):

* state (p, v) of a double integrator, p'' = u; motion primitives hold one of the 125
  accelerations {-a, -a/2, 0, a/2, a}^3 for tau = 0.6 s (FACTS.md section 4);
* edge cost (|u|^2 + rho) tau, rho = 10 (the time weight of the "minimum time plus effort" cost);
* heuristic: the closed-form minimum of  J(T) = rho T + int_0^T |u|^2 dt  over the arrival time T
  of the unconstrained double integrator from (p0, v0) to (p1, v1). Per axis the minimum-effort
  control is linear in t and (with dp = p1 - p0) the effort is
      12 dp^2 / T^3 - 12 dp (v0 + v1) / T^2 + 4 (v0^2 + v0 v1 + v1^2) / T ,
  so dJ/dT = 0 is the quartic  rho T^4 - 4 c T^2 + 24 b T - 36 a = 0  with
  a = |dp|^2, b = dp . (v0 + v1), c = |v0|^2 + v0 . v1 + |v1|^2. Its positive roots are found by
  bracketing between the critical points of the quartic (roots of a depressed cubic, in closed
  form) and bisection; J is evaluated at each and the least is the heuristic. It ignores the
  bounds and obstacles and charges every second at the lowest (ground) rate, so it never
  overestimates the cost of a feasible path (admissible; tested against brute force);
* near the goal a one-shot trajectory (per axis the cubic of minimum effort, at the T above) is
  tried and accepted when collision free and within the limits;
* receding horizon: the search ends at the first expanded node farther than `horizon_m` from the
  start (the goal is then beyond the horizon and the robot replans from there).

Air-ground extension (the energy-saving part). On the ground the robot drives: z = 0 and vz = 0
exactly, only the 25 horizontal accelerations with az = 0 keep it there, az > 0 takes off. In the
air all 125 are allowed but an ordinary primitive must end airborne (z >= `ground_z_m`, the mode
rule z < 0.1 m = ground); touching down uses a landing primitive: the horizontal acceleration held
and a vertical cubic from (z, vz) to (0, 0) over T in {1, 2, 3} x tau, accepted when its vertical
acceleration stays within the limit and it stays above the floor. The energy-aware cost charges air
time at the power ratio of flying to driving (Table 2: 987.61 W / 197.52 W = 5.0) over the whole
path: an edge that starts or ends airborne costs (|u|^2 + rho * 5.0) tau, a ground edge
(|u|^2 + rho) tau, so the time term is proportional to the energy spent (the effort term is not
scaled: it shapes smoothness, not energy). The parents charge instead only the frontier node,
f = g + h + (10 z + 10) when it is airborne (FACTS.md section 4), so a long flight costs no more
than a short one; `parent_frontier_penalty=True` reproduces that for comparison.

The base heuristic charges every second at the ground rate, so on its own it does not see that a
robot in the air must still come down, nor that one on the ground behind a wall must fly over it:
the search then ends its horizon in the air and stays there (measured: 9 m of flight past a 1 m
wall). So the heuristic adds, at the air surcharge (ratio - 1) rho per second, a lower bound on the
air time still ahead (`air_heuristic="crossing"`): `crossing_heights` gives for every column the least
height the robot must fly over on its way to the goal's column (a minimax Dijkstra over the 2D
grid of each column's lowest free height: 0 on the goal's drivable component); an airborne node
adds the bang-bang time up to that height and back to rest on the floor (`air_time_ahead`), a
ground node that must fly adds max(tau, 4 sqrt(h / a)) (up to h and down). Both ignore the
velocity limit and the horizontal motion, so they stay lower bounds (admissible; tested). The
surcharge is added unweighted (f = g + w h + h_air): weighting it would make the search pay the
unavoidable flight early, i.e. take off at once. On a map that is still being explored (unknown
space free) this tight bound makes a receding-horizon search drive along a wall towards its unseen
end rather than fly over it; the simulator therefore defaults to 'none' (sim/methods.py, README).

Ground edges also respect the car-like curvature limit |v x a| / |v|^3 <= k_max (checked at the
sampled points where |v| > `curvature_min_speed_mps`) and an optional per-cell ground speed cap
(semantic speed compensation, see speed_compensation.py).

Failure is a status (NO_PATH, TIMEOUT, BUDGET), never an exception and never a magic cost. The
search loop runs in numba in chunks of expansions; the wall-clock budget is checked between chunks.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.planning.heuristics import (
    air_time_ahead,
    crossing_heights,
    ground_reach,
    min_effort,
    time_effort_heuristic,
)
from agrnav.planning.minheap import heap_pop, heap_push

#: Table 2 of the paper (W).
FLY_POWER_W = 987.61
HOVER_POWER_W = 532.07
GROUND_POWER_W = 197.52


def _f(default, help_: str):
    return field(default=default, metadata={"help": help_})


@dataclass(frozen=True)
class SearchConfig:
    max_vel_mps: float = _f(2.5, "velocity limit per axis")
    max_acc_mps2: float = _f(2.0, "acceleration limit per axis (primitive levels +-a, +-a/2, 0)")
    tau_s: float = _f(0.6, "duration a primitive's acceleration is held")
    rho: float = _f(10.0, "time weight of the edge cost (|u|^2 + rho) tau")
    horizon_m: float = _f(5.0, "receding horizon: stop at the first node this far from the start")
    goal_tolerance_m: float = _f(0.2, "a node this close to the goal, slower than tolerance/tau, ends the search")
    shot_radius_m: float = _f(3.0, "try the one-shot polynomial from nodes within this distance of the goal")
    heuristic_weight: float = _f(2.0, "f = g + w h; 1 is optimal A*, larger is greedier (parent: 5)")
    pos_bin_m: float = _f(0.2, "closed-set bin of position")
    vel_bin_mps: float = _f(1.25, "closed-set bin of velocity")
    check_step_m: float = _f(0.05, "spacing of collision checks on a primitive (half a voxel)")
    ground_z_m: float = _f(0.1, "mode rule: z below this is on the ground")
    air_power_ratio: float = _f(FLY_POWER_W / GROUND_POWER_W,
                                "air time is charged this many times the ground time (fly / ground power)")
    parent_frontier_penalty: bool = _f(False, "parent's cost: 10 z + 10 on the frontier node only, no accumulation")
    air_heuristic: str = _f("crossing", "'crossing': the heuristic adds the least air time still ahead (over the "
                                        "lowest barrier to the goal, then down) at the air surcharge; 'none': a ground "
                                        "node that must fly adds one take-off edge only")
    allow_flight: bool = _f(True, "False restricts the robot to the ground")
    max_curvature_1pm: float = _f(0.5, "ground turning curvature limit (car-like mode)")
    curvature_min_speed_mps: float = _f(0.3, "curvature is only checked above this speed")
    max_nodes: int = _f(30000, "node budget (nodes stored); exhausted -> BUDGET")
    time_budget_s: float = _f(0.05, "wall-clock budget of one search")
    shot_patience: int = _f(150, "expansions allowed after the first feasible shot before its best is taken")
    chunk_expansions: int = _f(64, "expansions per numba call between clock checks")


#: Values of SearchConfig.air_heuristic (the index is the code the numba loop sees).
AIR_HEURISTICS = ("none", "crossing")
AIR_NONE = AIR_HEURISTICS.index("none")
AIR_CROSSING = AIR_HEURISTICS.index("crossing")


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


# ----- one-shot ------------------------------------------------------------------------------------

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


# ----- map look-ups ----------------------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _blocked(occ, origin, inv_vox, x, y, z):
    """True outside the grid, below the floor, or in an inflated-occupied voxel."""
    if z < 0.0:
        return True
    fi = (x - origin[0]) * inv_vox
    fj = (y - origin[1]) * inv_vox
    fk = (z - origin[2]) * inv_vox
    if fi < 0.0 or fj < 0.0 or fk < 0.0:
        return True
    i = int(fi)
    j = int(fj)
    k = int(fk)
    if i >= occ.shape[0] or j >= occ.shape[1] or k >= occ.shape[2]:
        return True
    return occ[i, j, k]


@numba.njit(cache=True, inline="always")
def _cell_at(grid2d, origin, inv_vox, x, y):
    """The value of the x-y cell holding (x, y) in a per-column grid [X, Y] (clamped to its edges)."""
    i = min(max(int((x - origin[0]) * inv_vox), 0), grid2d.shape[0] - 1)
    j = min(max(int((y - origin[1]) * inv_vox), 0), grid2d.shape[1] - 1)
    return grid2d[i, j]


@numba.njit(cache=True, inline="always")
def _air_ahead_cost(cross, origin, inv_vox, surcharge, air_term, tau, amax, x, y, z, vz, on_ground):
    """Heuristic surcharge for the air time a node still needs (module doc); inf: cannot reach the goal."""
    if surcharge <= 0.0:
        return 0.0
    c = _cell_at(cross, origin, inv_vox, x, y)
    if c == np.inf:
        return np.inf
    if on_ground:
        if c <= 0.0:
            return 0.0
        return surcharge * (max(tau, 4.0 * math.sqrt(c / amax)) if air_term == AIR_CROSSING else tau)
    return surcharge * air_time_ahead(z, vz, c, amax) if air_term == AIR_CROSSING else 0.0


@numba.njit(cache=True)
def _state_key(p, v, origin, inv_pos, inv_vel, vmax, nvb):
    ix = int(math.floor((p[0] - origin[0]) * inv_pos))
    iy = int(math.floor((p[1] - origin[1]) * inv_pos))
    iz = int(math.floor((p[2] - origin[2]) * inv_pos))
    ivx = int(math.floor((v[0] + vmax) * inv_vel))
    ivy = int(math.floor((v[1] + vmax) * inv_vel))
    ivz = int(math.floor((v[2] + vmax) * inv_vel))
    # 16 bits per position bin (positive after the origin shift), 7 per velocity bin.
    return (((((ix & 0xFFFF) * 65536 + (iy & 0xFFFF)) * 65536 + (iz & 0xFFFF)) * nvb + ivx) * nvb + ivy) * nvb + ivz


# ----- the search core (numba) ---------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _slot(tkeys, key):
    """Open-addressing slot of `key` in tkeys (-1 = empty): where it is, or the empty slot to put it."""
    mask = tkeys.size - 1
    h = key * 2654435761
    h = (h ^ (h >> 17)) & mask
    while tkeys[h] != -1 and tkeys[h] != key:
        h = (h + 1) & mask
    return h


@numba.njit(cache=True)
def _check_shot(coef, t_total, occ, origin, inv_vox, vmax, amax, n_check, ground_z, kmax, vmin_curv, cap, use_cap):
    """(ok, airborne fraction) of the one-shot cubic: collision, floor, velocity, acceleration, curvature."""
    # Acceleration is linear in time: its extremes are at the ends.
    for k in range(3):
        if abs(2.0 * coef[k, 2]) > amax + 1e-9 or abs(2.0 * coef[k, 2] + 6.0 * coef[k, 3] * t_total) > amax + 1e-9:
            return False, 0.0
    n_air = 0
    for s in range(n_check + 1):
        t = t_total * s / n_check
        x = coef[0, 0] + t * (coef[0, 1] + t * (coef[0, 2] + t * coef[0, 3]))
        y = coef[1, 0] + t * (coef[1, 1] + t * (coef[1, 2] + t * coef[1, 3]))
        z = coef[2, 0] + t * (coef[2, 1] + t * (coef[2, 2] + t * coef[2, 3]))
        if z < -1e-9 or _blocked(occ, origin, inv_vox, x, y, max(z, 0.0)):
            return False, 0.0
        vx = coef[0, 1] + t * (2.0 * coef[0, 2] + 3.0 * t * coef[0, 3])
        vy = coef[1, 1] + t * (2.0 * coef[1, 2] + 3.0 * t * coef[1, 3])
        vz = coef[2, 1] + t * (2.0 * coef[2, 2] + 3.0 * t * coef[2, 3])
        if abs(vx) > vmax + 1e-9 or abs(vy) > vmax + 1e-9 or abs(vz) > vmax + 1e-9:
            return False, 0.0
        if z >= ground_z:
            n_air += 1
        else:
            sp = math.sqrt(vx * vx + vy * vy)
            if use_cap and sp > _cell_at(cap, origin, inv_vox, x, y) + 1e-9:
                return False, 0.0
            if z < 1e-6 and sp > vmin_curv:
                ax = 2.0 * coef[0, 2] + 6.0 * t * coef[0, 3]
                ay = 2.0 * coef[1, 2] + 6.0 * t * coef[1, 3]
                if abs(vx * ay - vy * ax) > kmax * sp ** 3 + 1e-9:
                    return False, 0.0
    return True, n_air / (n_check + 1.0)


@numba.njit(cache=True, inline="always")
def _node_f(g, p, v, goal_p, zero3, rho, w_heur, cross, origin, inv_vox, surcharge, air_term, tau, amax, on_ground):
    """f = g + w h + h_air of a new node (inf: it cannot reach the goal). The air-time surcharge is a cost
    every path still has to pay: added unweighted, or the weighted search would rather pay it early (take
    off at once); the plain take-off edge of 'none' stays inside the weighted heuristic, as it always was."""
    h, _t = time_effort_heuristic(p, v, goal_p, zero3, rho)
    h_air = _air_ahead_cost(cross, origin, inv_vox, surcharge, air_term, tau, amax, p[0], p[1], p[2], v[2], on_ground)
    if h_air == np.inf:
        return np.inf
    return g + w_heur * h + (h_air if air_term == AIR_CROSSING else w_heur * h_air)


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


@numba.njit(cache=True)
def _search_chunk(occ, origin, voxel, cap, use_cap, cross, surcharge,
                  start_p, goal_p, params, iparams,
                  npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground,
                  hf, hid, counters, tkeys, tg, tclosed, shot_best, n_iter):
    """Run up to n_iter expansions. counters = [heap size, node count, expansions, result node, status,
    best goal node, expansions at the first shot].

    params = [vmax, amax, tau, rho, horizon, goal_tol, shot_radius, w_heur, pos_bin, vel_bin,
              ground_z, air_ratio, kmax, vmin_curv, check_step, patience, air_term];
    iparams = [frontier_penalty, allow_flight, n_check, max_nodes].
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
    land_mult = np.array([1.0, 2.0, 3.0])
    p_end = np.empty(3)
    v_end = np.empty(3)
    air_cost = rho * (1.0 if frontier else air_ratio)
    size = counters[C_HEAP_SIZE]
    count = counters[C_NODES]
    for _ in range(n_iter):
        if size == 0:
            counters[C_HEAP_SIZE] = size
            counters[C_NODES] = count
            counters[C_STATUS] = SearchStatus.NO_PATH
            return
        cur, size = heap_pop(hf, hid, size)
        if nkind[cur] == NODE_SHOT:
            counters[C_RESULT] = cur
            counters[C_STATUS] = SearchStatus.REACHED_GOAL
            counters[C_HEAP_SIZE] = size
            counters[C_NODES] = count
            return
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
        # Patience: a bounded number of expansions after the first shot may find a cheaper one.
        if counters[C_FIRST_SHOT_AT] >= 0 and counters[C_EXPANDED] - counters[C_FIRST_SHOT_AT] > patience:
            counters[C_RESULT] = counters[C_SHOT_NODE]
            counters[C_STATUS] = SearchStatus.REACHED_GOAL
            counters[C_HEAP_SIZE] = size
            counters[C_NODES] = count
            return
        dstart = math.sqrt((p0[0] - start_p[0]) ** 2 + (p0[1] - start_p[1]) ** 2 + (p0[2] - start_p[2]) ** 2)
        dgoal = math.sqrt((p0[0] - goal_p[0]) ** 2 + (p0[1] - goal_p[1]) ** 2 + (p0[2] - goal_p[2]) ** 2)
        speed0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
        if dgoal <= goal_tol and speed0 * tau <= goal_tol and nground[cur]:
            counters[C_RESULT] = cur
            counters[C_STATUS] = SearchStatus.REACHED_GOAL
            counters[C_HEAP_SIZE] = size
            counters[C_NODES] = count
            return
        if dgoal <= shot_radius and count < max_nodes:
            jopt, topt = time_effort_heuristic(p0, v0, goal_p, zero3, rho)
            # The time-optimal T of the heuristic often asks for more than the acceleration limit,
            # so slower shots (1.5, 2, 3 x T*) are tried too. A feasible shot is not the end: it is
            # pushed as a goal node with its full cost (h = 0), and the search ends when a goal
            # node is popped, so a slow shot cannot beat a cheaper path found later.
            best_c = np.inf
            best_t = 0.0
            for mult in range(4):
                if topt <= 0.0:
                    break
                t_shot = topt * (1.0 if mult == 0 else (1.5 if mult == 1 else (2.0 if mult == 2 else 3.0)))
                coef = cubic_coeffs(p0, v0, goal_p, zero3, t_shot)
                ns = max(4, int(math.ceil(n_check * t_shot / tau)))
                ok, frac = _check_shot(coef, t_shot, occ, origin, inv_vox, vmax, amax, ns, ground_z, kmax,
                                       vmin_curv, cap, use_cap)
                if ok:
                    rate = rho if frontier else rho * (1.0 + (air_ratio - 1.0) * frac)
                    c_shot = min_effort(p0, v0, goal_p, zero3, t_shot) + rate * t_shot
                    if c_shot < best_c:
                        best_c = c_shot
                        best_t = t_shot
            if best_t > 0.0 and ng[cur] + best_c < shot_best[0]:
                shot_best[0] = ng[cur] + best_c
                n = count
                counters[C_SHOT_NODE] = n
                if counters[C_FIRST_SHOT_AT] < 0:
                    counters[C_FIRST_SHOT_AT] = counters[C_EXPANDED]
                count += 1
                g_shot = ng[cur] + best_c
                size = _store_node(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, size, n, goal_p,
                                   zero3, g_shot, g_shot, cur, 0.0, 0.0, 0.0, best_t, NODE_SHOT, goal_p[2] < ground_z)
        if dstart >= horizon:
            counters[C_RESULT] = cur
            counters[C_STATUS] = SearchStatus.REACHED_HORIZON
            counters[C_HEAP_SIZE] = size
            counters[C_NODES] = count
            return
        on_ground = nground[cur]
        for ix in range(5):
            for iy in range(5):
                ux = levels[ix]
                uy = levels[iy]
                # ----- ordinary primitives (constant acceleration over tau) -----
                for iz in range(5):
                    uz = levels[iz]
                    if on_ground:
                        if uz < 0.0 or (uz > 0.0 and not allow_flight):
                            continue
                    child_ground = on_ground and uz == 0.0
                    ok = True
                    for k in range(3):
                        u = ux if k == 0 else (uy if k == 1 else uz)
                        v_end[k] = v0[k] + u * tau
                        p_end[k] = p0[k] + v0[k] * tau + 0.5 * u * tau * tau
                        if abs(v_end[k]) > vmax + 1e-9:
                            ok = False
                    if not ok:
                        continue
                    if child_ground:
                        p_end[2] = 0.0
                        v_end[2] = 0.0
                    elif p_end[2] < ground_z:
                        continue  # an airborne primitive must end airborne; touch-down is a landing edge
                    unorm2 = ux * ux + uy * uy + uz * uz
                    g = ng[cur] + (unorm2 + (rho if child_ground and on_ground else air_cost)) * tau
                    # Closed set and best-g pruning first: they are cheaper than the collision check.
                    key = _state_key(p_end, v_end, origin, inv_pos, inv_vel, vmax, nvb)
                    slot = _slot(tkeys, key)
                    if tkeys[slot] == key and (tclosed[slot] or tg[slot] <= g):
                        continue
                    # Samples no farther apart than check_step along the primitive (a bound on the
                    # distance it covers), so slow primitives cost few look-ups.
                    reach = 0.0
                    for k in range(3):
                        u = ux if k == 0 else (uy if k == 1 else uz)
                        reach += abs(v0[k]) * tau + 0.5 * abs(u) * tau * tau
                    nsamp = min(n_check, max(2, int(math.ceil(reach / check_step))))
                    for s in range(nsamp, 0, -1):  # far end first: it collides most often
                        t = tau * s / nsamp
                        x = p0[0] + v0[0] * t + 0.5 * ux * t * t
                        y = p0[1] + v0[1] * t + 0.5 * uy * t * t
                        z = 0.0 if child_ground else p0[2] + v0[2] * t + 0.5 * uz * t * t
                        if _blocked(occ, origin, inv_vox, x, y, z):
                            ok = False
                            break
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
                    if count >= max_nodes:
                        counters[C_HEAP_SIZE] = size
                        counters[C_NODES] = count
                        counters[C_STATUS] = SearchStatus.BUDGET
                        return
                    tkeys[slot] = key
                    tg[slot] = g
                    f = _node_f(g, p_end, v_end, goal_p, zero3, rho, w_heur, cross, origin, inv_vox, surcharge,
                                air_term, tau, amax, child_ground)
                    if f == np.inf:
                        continue
                    if frontier and not child_ground:
                        f += 10.0 * p_end[2] + 10.0
                    size = _store_node(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, size, count,
                                       p_end, v_end, g, f, cur, ux, uy, uz, tau, NODE_ORDINARY, child_ground)
                    count += 1
                # ----- landing primitives (air only): vertical cubic to (z, vz) = (0, 0) -----
                if on_ground:
                    continue
                for il in range(3):
                    tl = tau * land_mult[il]
                    z0 = p0[2]
                    w0 = v0[2]
                    # Hermite cubic z(s) = z0 + w0 s + c2 s^2 + c3 s^3 with z(T) = 0, z'(T) = 0.
                    d = -z0 - w0 * tl
                    e = -w0
                    c2 = (3.0 * d - e * tl) / (tl * tl)
                    c3 = (e * tl - 2.0 * d) / (tl * tl * tl)
                    a_start = 2.0 * c2
                    a_stop = 2.0 * c2 + 6.0 * c3 * tl
                    if abs(a_start) > amax + 1e-9 or abs(a_stop) > amax + 1e-9:
                        continue
                    ok = True
                    for k in range(2):
                        u = ux if k == 0 else uy
                        v_end[k] = v0[k] + u * tl
                        p_end[k] = p0[k] + v0[k] * tl + 0.5 * u * tl * tl
                        if abs(v_end[k]) > vmax + 1e-9:
                            ok = False
                    if not ok:
                        continue
                    p_end[2] = 0.0
                    v_end[2] = 0.0
                    # The ground speed limits apply from touch-down on.
                    sp = math.sqrt(v_end[0] ** 2 + v_end[1] ** 2)
                    if use_cap and sp > _cell_at(cap, origin, inv_vox, p_end[0], p_end[1]) + 1e-9:
                        continue
                    # int (2 c2 + 6 c3 s)^2 ds over [0, T], with a linear: T (a0^2 + a0 a1 + a1^2) / 3.
                    eff_z = tl * (a_start * a_start + a_start * a_stop + a_stop * a_stop) / 3.0
                    g = ng[cur] + (ux * ux + uy * uy) * tl + eff_z + air_cost * tl
                    key = _state_key(p_end, v_end, origin, inv_pos, inv_vel, vmax, nvb)
                    slot = _slot(tkeys, key)
                    if tkeys[slot] == key and (tclosed[slot] or tg[slot] <= g):
                        continue
                    reach = abs(z0) + abs(w0) * tl
                    for k in range(2):
                        reach += abs(v0[k]) * tl + 0.5 * abs(ux if k == 0 else uy) * tl * tl
                    ns = min(n_check * int(land_mult[il]), max(2, int(math.ceil(reach / check_step))))
                    for s in range(ns, 0, -1):
                        t = tl * s / ns
                        x = p0[0] + v0[0] * t + 0.5 * ux * t * t
                        y = p0[1] + v0[1] * t + 0.5 * uy * t * t
                        z = z0 + t * (w0 + t * (c2 + t * c3))
                        vz = w0 + t * (2.0 * c2 + 3.0 * t * c3)
                        if z < -1e-9 or abs(vz) > vmax + 1e-9 or _blocked(occ, origin, inv_vox, x, y, max(z, 0.0)):
                            ok = False
                            break
                    if not ok:
                        continue
                    if count >= max_nodes:
                        counters[C_HEAP_SIZE] = size
                        counters[C_NODES] = count
                        counters[C_STATUS] = SearchStatus.BUDGET
                        return
                    tkeys[slot] = key
                    tg[slot] = g
                    f = _node_f(g, p_end, v_end, goal_p, zero3, rho, w_heur, cross, origin, inv_vox, surcharge,
                                air_term, tau, amax, True)
                    if f == np.inf:
                        continue
                    size = _store_node(npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, size, count,
                                       p_end, v_end, g, f, cur, ux, uy, 0.0, tl, NODE_LANDING, True)
                    count += 1
    counters[C_HEAP_SIZE] = size
    counters[C_NODES] = count


# ----- Python shell ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Edge:
    """One piece of the searched path: from (p0, v0) over duration_s.

    kind 0: constant acceleration u; kind 1: landing (x-y constant u, z the Hermite cubic to 0);
    kind 2: the one-shot cubic with coefficients coef [3, 4].
    """

    p0: np.ndarray
    v0: np.ndarray
    u: np.ndarray
    duration_s: float
    kind: int
    coef: np.ndarray | None = None

    def sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, v, a) [N, 3] at local times s in [0, duration_s]."""
        s = np.asarray(s, dtype=float)[:, None]
        if self.kind == 2:
            c = self.coef
            p = c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3]))
            v = c[:, 1] + s * (2 * c[:, 2] + 3 * s * c[:, 3])
            a = 2 * c[:, 2] + 6 * s * c[:, 3]
            p[:, 2] = np.maximum(p[:, 2], 0.0)  # the check allowed -1e-9: round-off at touch-down
            return p, v, a
        p = self.p0 + self.v0 * s + 0.5 * self.u * s * s
        v = self.v0 + self.u * s
        a = np.broadcast_to(self.u, p.shape).copy()
        if self.kind == 1:
            t = self.duration_s
            z0, w0 = self.p0[2], self.v0[2]
            d, e = -z0 - w0 * t, -w0
            c2, c3 = (3 * d - e * t) / t ** 2, (e * t - 2 * d) / t ** 3
            ss = s[:, 0]
            p[:, 2] = np.maximum(z0 + ss * (w0 + ss * (c2 + ss * c3)), 0.0)
            v[:, 2] = w0 + ss * (2 * c2 + 3 * ss * c3)
            a[:, 2] = 2 * c2 + 6 * ss * c3
        elif self.p0[2] == 0.0 and self.v0[2] == 0.0 and self.u[2] == 0.0:
            p[:, 2] = 0.0
        return p, v, a


@dataclass(frozen=True)
class SearchResult:
    status: SearchStatus
    edges: tuple[Edge, ...]
    cost: float
    nodes_expanded: int
    nodes_stored: int
    time_s: float
    end_state: tuple[np.ndarray, np.ndarray] | None
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status in (SearchStatus.REACHED_GOAL, SearchStatus.REACHED_HORIZON)

    @property
    def duration_s(self) -> float:
        return float(sum(e.duration_s for e in self.edges))

    def sample(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t [N], p [N,3], v [N,3], a [N,3]) along the whole path at spacing <= dt_s, end included."""
        total = self.duration_s
        if not self.edges or total <= 0:
            p = self.end_state[0] if self.end_state else np.zeros(3)
            return np.zeros(1), p[None].copy(), np.zeros((1, 3)), np.zeros((1, 3))
        n = max(2, int(math.ceil(total / dt_s)) + 1)
        ts = np.linspace(0.0, total, n)
        p = np.empty((n, 3))
        v = np.empty((n, 3))
        a = np.empty((n, 3))
        t0 = 0.0
        starts = np.cumsum([0.0] + [e.duration_s for e in self.edges])
        idx = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(self.edges) - 1)
        for i, e in enumerate(self.edges):
            m = idx == i
            if m.any():
                t0 = starts[i]
                p[m], v[m], a[m] = e.sample(np.clip(ts[m] - t0, 0.0, e.duration_s))
        return ts, p, v, a


def _check_config(cfg: SearchConfig) -> None:
    if cfg.air_heuristic not in AIR_HEURISTICS:
        raise BadArgumentError(f"SearchConfig.air_heuristic: expected one of {AIR_HEURISTICS}, found "
                               f"{cfg.air_heuristic!r}")
    for name in ("max_vel_mps", "max_acc_mps2", "tau_s", "horizon_m", "pos_bin_m", "vel_bin_mps", "check_step_m"):
        val = getattr(cfg, name)
        if not (math.isfinite(val) and val > 0):
            raise BadArgumentError(f"SearchConfig.{name}: expected a finite number > 0, found {val!r}")
    if not (math.isfinite(cfg.rho) and cfg.rho > 0):
        raise BadArgumentError(f"SearchConfig.rho: expected a finite number > 0, found {cfg.rho!r}")
    if cfg.max_nodes < 1:
        raise BadArgumentError(f"SearchConfig.max_nodes: expected >= 1, found {cfg.max_nodes}")


def _kernel_params(cfg: SearchConfig, horizon: float, n_check: int) -> tuple[np.ndarray, np.ndarray]:
    """(params float [N_PARAMS], iparams int64 [N_IPARAMS]): the settings of the numba loop, by slot."""
    params = np.empty(N_PARAMS)
    params[P_VMAX] = cfg.max_vel_mps
    params[P_AMAX] = cfg.max_acc_mps2
    params[P_TAU] = cfg.tau_s
    params[P_RHO] = cfg.rho
    params[P_HORIZON] = horizon
    params[P_GOAL_TOL] = cfg.goal_tolerance_m
    params[P_SHOT_RADIUS] = cfg.shot_radius_m
    params[P_W_HEUR] = cfg.heuristic_weight
    params[P_POS_BIN] = cfg.pos_bin_m
    params[P_VEL_BIN] = cfg.vel_bin_mps
    params[P_GROUND_Z] = cfg.ground_z_m
    params[P_AIR_RATIO] = cfg.air_power_ratio
    params[P_KMAX] = cfg.max_curvature_1pm
    params[P_VMIN_CURV] = cfg.curvature_min_speed_mps
    params[P_CHECK_STEP] = cfg.check_step_m
    params[P_PATIENCE] = cfg.shot_patience
    params[P_AIR_TERM] = AIR_HEURISTICS.index(cfg.air_heuristic)
    iparams = np.empty(N_IPARAMS, dtype=np.int64)
    iparams[IP_FRONTIER] = int(cfg.parent_frontier_penalty)
    iparams[IP_ALLOW_FLIGHT] = int(cfg.allow_flight)
    iparams[IP_N_CHECK] = n_check
    iparams[IP_MAX_NODES] = cfg.max_nodes
    return params, iparams


def _crossing_map(occ, origin, voxel_m, goal_p, cfg):
    """(cross float [X,Y] m, surcharge): crossing_heights towards the goal's column, and the air
    surcharge per second of the heuristic (0: no air-time term, e.g. a goal in the air)."""
    k0 = int(math.floor((0.0 - origin[2]) / voxel_m))
    gi = int(math.floor((goal_p[0] - origin[0]) / voxel_m))
    gj = int(math.floor((goal_p[1] - origin[1]) / voxel_m))
    if (cfg.parent_frontier_penalty or not cfg.allow_flight or goal_p[2] >= cfg.ground_z_m
            or not (0 <= k0 < occ.shape[2]) or not (0 <= gi < occ.shape[0] and 0 <= gj < occ.shape[1])):
        return np.zeros((1, 1)), 0.0
    surcharge = (cfg.air_power_ratio - 1.0) * cfg.rho
    if cfg.air_heuristic == "none":
        return ground_reach(occ, k0, gi, gj), surcharge
    return crossing_heights(occ, k0, float(voxel_m), gi, gj), surcharge


def search(start_p, start_v, goal_p, occupied_inflated: np.ndarray, origin_m, voxel_m: float,
           cfg: SearchConfig = SearchConfig(), ground_speed_cap: np.ndarray | None = None,
           time_budget_s: float | None = None) -> SearchResult:
    """Kinodynamic search from (start_p, start_v) towards goal_p (arrive at rest).

    `occupied_inflated` bool [X,Y,Z] over the grid at `origin_m` / `voxel_m`; `ground_speed_cap`
    float [X,Y] (m/s) caps the horizontal speed on the ground per cell. A start with z < ground_z_m
    and |vz| small is taken as on the ground and put at z = 0, vz = 0 exactly.
    """
    t_begin = time.perf_counter()
    _check_config(cfg)
    budget = cfg.time_budget_s if time_budget_s is None else float(time_budget_s)
    sp = np.array(start_p, dtype=float).reshape(3)
    sv = np.array(start_v, dtype=float).reshape(3)
    gp = np.array(goal_p, dtype=float).reshape(3)
    occ = np.ascontiguousarray(occupied_inflated, dtype=np.bool_)
    origin = np.asarray(origin_m, dtype=float).reshape(3)
    start_ground = sp[2] < cfg.ground_z_m and abs(sv[2]) < 1e-3
    if start_ground:
        sp[2] = 0.0
        sv[2] = 0.0
    if not (budget > 0):
        return SearchResult(SearchStatus.TIMEOUT, (), math.inf, 0, 0, time.perf_counter() - t_begin, None,
                            f"time budget {budget} s leaves no time to search")
    cap_arr = np.zeros((1, 1)) if ground_speed_cap is None else np.ascontiguousarray(ground_speed_cap, dtype=float)
    # Upper bound on the samples per primitive: the farthest a primitive can go (per-axis limits).
    n_check = max(2, int(math.ceil(math.sqrt(3.0) * cfg.max_vel_mps * cfg.tau_s / cfg.check_step_m)))
    cap_n = cfg.max_nodes + 1
    npos = np.empty((cap_n, 3))
    nvel = np.empty((cap_n, 3))
    ng = np.empty(cap_n)
    nf = np.empty(cap_n)
    nparent = np.full(cap_n, -1, dtype=np.int64)
    nu = np.zeros((cap_n, 3))
    ndur = np.zeros(cap_n)
    nkind = np.zeros(cap_n, dtype=np.int64)
    nground = np.zeros(cap_n, dtype=np.bool_)
    hf = np.empty(cap_n)
    hid = np.empty(cap_n, dtype=np.int64)
    npos[0] = sp
    nvel[0] = sv
    ng[0] = 0.0
    h0, _ = time_effort_heuristic(sp, sv, gp, np.zeros(3), cfg.rho)
    nf[0] = cfg.heuristic_weight * h0
    nground[0] = start_ground
    hf[0] = nf[0]
    hid[0] = 0
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    counters[C_HEAP_SIZE] = 1
    counters[C_NODES] = 1
    counters[C_EXPANDED] = 0
    counters[C_RESULT] = -1
    counters[C_STATUS] = SearchStatus.RUNNING
    counters[C_SHOT_NODE] = -1
    counters[C_FIRST_SHOT_AT] = -1
    # Hash table of the closed set and best g per state bin (open addressing, load <= 1/2).
    tsize = 1 << int(math.ceil(math.log2(2 * (cfg.max_nodes + 2))))
    tkeys = np.full(tsize, -1, dtype=np.int64)
    tg = np.empty(tsize)
    tclosed = np.zeros(tsize, dtype=np.bool_)
    shot_best = np.array([np.inf])
    # The horizon only ends the search when the goal lies beyond it; a goal inside it must be reached.
    horizon = cfg.horizon_m if np.linalg.norm(gp - sp) > cfg.horizon_m else math.inf
    params, iparams = _kernel_params(cfg, horizon, n_check)
    cross, surcharge = _crossing_map(occ, origin, float(voxel_m), gp, cfg)
    status = SearchStatus.RUNNING
    while True:
        _search_chunk(occ, origin, float(voxel_m), cap_arr, ground_speed_cap is not None, cross, surcharge,
                      sp, gp, params, iparams,
                      npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid, counters, tkeys, tg, tclosed,
                      shot_best, cfg.chunk_expansions)
        if counters[C_STATUS] != SearchStatus.RUNNING:
            status = SearchStatus(int(counters[C_STATUS]))
            break
        if time.perf_counter() - t_begin > budget:
            status = SearchStatus.TIMEOUT
            break
    if status in (SearchStatus.NO_PATH, SearchStatus.BUDGET, SearchStatus.TIMEOUT) and counters[C_SHOT_NODE] >= 0:
        # A feasible shot was found before the budget ran out: it is a valid (if not best) path.
        status = SearchStatus.REACHED_GOAL
        counters[C_RESULT] = counters[C_SHOT_NODE]
    elapsed = time.perf_counter() - t_begin
    expanded, stored = int(counters[C_EXPANDED]), int(counters[C_NODES])
    if status not in (SearchStatus.REACHED_GOAL, SearchStatus.REACHED_HORIZON):
        msg = {SearchStatus.NO_PATH: "open set exhausted: no collision-free path within the limits",
               SearchStatus.BUDGET: f"node budget {cfg.max_nodes} exhausted",
               SearchStatus.TIMEOUT: f"time budget {budget:.4f} s exhausted"}[status]
        return SearchResult(status, (), math.inf, expanded, stored, elapsed, None, msg)
    end = int(counters[C_RESULT])
    chain = []
    n = end
    while n > 0:
        chain.append(n)
        n = int(nparent[n])
    chain.reverse()
    edges = []
    for n in chain:
        par = int(nparent[n])
        if nkind[n] == NODE_SHOT:
            coef = cubic_coeffs(npos[par], nvel[par], gp, np.zeros(3), float(ndur[n]))
            edges.append(Edge(npos[par].copy(), nvel[par].copy(), np.zeros(3), float(ndur[n]), NODE_SHOT, coef))
        else:
            edges.append(Edge(npos[par].copy(), nvel[par].copy(), nu[n].copy(), float(ndur[n]), int(nkind[n])))
    cost = float(ng[end])
    end_p, end_v = npos[end].copy(), nvel[end].copy()
    return SearchResult(status, tuple(edges), cost, expanded, stored, elapsed, (end_p, end_v),
                        "goal reached" if status == SearchStatus.REACHED_GOAL else "horizon reached")
