"""Kinodynamic hybrid A* for an air-ground robot (the planner's front end).

Algorithm: Fast-Planner's kinodynamic path search (Zhou et al., "Robust and Efficient Quadrotor
Trajectory Generation for Fast Autonomous Flight", RA-L 2019, section III), as extended to
air-ground robots by TABV (Zhang et al. 2022) and AGRNav (Wang et al. 2024, section IV-C):

* state (p, v) of a double integrator, p'' = u; motion primitives hold one of the 125
  accelerations {-a, -a/2, 0, a/2, a}^3 for tau = 0.6 s (docs/facts.md section 4);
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
  start (the goal is then beyond the horizon and the robot replans from there): 10 m by default, twice
  the parents' 5 m (agrnav.paper.PARENT_HORIZON_M), because a 5 m search cannot use what the map
  knows beyond it (docs/decisions.md, "Receding horizon of 10 m").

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
f = g + h + (10 z + 10) when it is airborne (docs/facts.md section 4), so a long flight costs no more
than a short one; `parent_frontier_penalty=True` reproduces that for comparison.

The base heuristic charges every second at the ground rate, so on its own it does not see that a
robot in the air must still come down, nor that one on the ground behind a wall must fly over it:
the search then ends its horizon in the air and stays there (docs/decisions.md). So the heuristic
adds, at the air surcharge (ratio - 1) rho per second, a lower bound on the
air time still ahead (`air_heuristic="crossing"`): `crossing_heights` gives for every column the least
height the robot must fly over on its way to the goal's column (a minimax Dijkstra over the 2D
grid of each column's lowest free height: 0 on the goal's drivable component); an airborne node
adds the bang-bang time up to that height and back to rest on the floor (`air_time_ahead`), a
ground node that must fly adds max(tau, 4 sqrt(h / a)) (up to h and down). Both ignore the
velocity limit and the horizontal motion, so they stay lower bounds (admissible; tested). The
surcharge is added unweighted (f = g + w h + h_air): weighting it would make the search pay the
unavoidable flight early, i.e. take off at once. On a map that is still being explored (unknown
space free) this tight bound makes a receding-horizon search drive along a wall towards its unseen
end rather than fly over it; the simulator therefore defaults to 'none' (sim/methods.py, docs/decisions.md).

Ground edges also respect the car-like curvature limit |v x a| / |v|^3 <= k_max (checked at the
sampled points where |v| > `curvature_min_speed_mps`) and an optional per-cell ground speed cap
(semantic speed compensation, see speed_compensation.py).

Failure is a status (NO_PATH, TIMEOUT, BUDGET), never an exception and never a magic cost. The
search loop runs in numba (search_kernel.py) in chunks of expansions; the wall-clock budget is checked
between chunks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from agrnav import paper
from agrnav.errors import BadArgumentError
from agrnav.paper import FLY_POWER_W, GROUND_POWER_W, GROUND_Z_M, HOVER_POWER_W, MAX_ACC_MPS2, PARENT_NODE_BUDGET
from agrnav.planning import search_kernel as kernel
from agrnav.planning.heuristics import crossing_heights, ground_reach, route_detour_factor_memo, time_effort_heuristic
from agrnav.planning.search_kernel import (  # re-exported: the search's public types and the kernel entry
    AIR_HEURISTICS,
    NODE_LANDING,
    NODE_ORDINARY,
    NODE_SHOT,
    SearchStatus,
    _search_chunk,
    cubic_coeffs,
)

__all__ = ["AIR_HEURISTICS", "FLY_POWER_W", "GROUND_POWER_W", "HOVER_POWER_W", "NODE_LANDING", "NODE_ORDINARY",
           "NODE_SHOT", "Edge", "SearchConfig", "SearchResult", "SearchStatus", "cubic_coeffs", "search",
           "trajectory_cost", "trajectory_costs"]

#: Table 2 of the paper (W).


def _f(default, help_: str):
    return field(default=default, metadata={"help": help_})


@dataclass(frozen=True)
class SearchConfig:
    max_vel_mps: float = _f(paper.MAX_SPEED_MPS, "velocity limit per axis")
    max_acc_mps2: float = _f(MAX_ACC_MPS2, "acceleration limit per axis (primitive levels +-a, +-a/2, 0)")
    tau_s: float = _f(0.6, "duration a primitive's acceleration is held")
    rho: float = _f(10.0, "time weight of the edge cost (|u|^2 + rho) tau")
    horizon_m: float = _f(10.0, "receding horizon: stop at the first node this far from the start (the parents: "
                                "5 m, agrnav.paper.PARENT_HORIZON_M)")
    goal_tolerance_m: float = _f(0.2, "a node this close to the goal, slower than tolerance/tau, ends the search")
    shot_radius_m: float = _f(3.0, "try the one-shot polynomial from nodes within this distance of the goal")
    heuristic_weight: float = _f(2.0, "f = g + w h; 1 is optimal A*, larger is greedier (parent: 5)")
    pos_bin_m: float = _f(0.2, "closed-set bin of position")
    vel_bin_mps: float = _f(1.25, "closed-set bin of velocity")
    check_step_m: float = _f(0.05, "spacing of collision checks on a primitive (half a voxel)")
    ground_z_m: float = _f(GROUND_Z_M, "mode rule: z below this is on the ground")
    air_power_ratio: float = _f(FLY_POWER_W / GROUND_POWER_W,
                                "air time is charged this many times the ground time (fly / ground power)")
    parent_frontier_penalty: bool = _f(False, "parent's cost: 10 z + 10 on the frontier node only, no accumulation")
    air_heuristic: str = _f("crossing", "'crossing': the heuristic adds the least air time still ahead (over the "
                                        "lowest barrier to the goal, then down) at the air surcharge; 'none': a ground "
                                        "node that must fly adds one take-off edge only")
    route_guidance: bool = _f(False, "the heuristic times the detour factor of a route over the map's columns, "
                                     "driving where the floor is free and flying elsewhere "
                                     "(heuristics.route_detour_factor)")
    allow_flight: bool = _f(True, "False restricts the robot to the ground")
    max_curvature_1pm: float = _f(0.5, "ground turning curvature limit (car-like mode)")
    curvature_min_speed_mps: float = _f(0.3, "curvature is only checked above this speed")
    max_nodes: int = _f(PARENT_NODE_BUDGET, "node budget (nodes stored); exhausted -> BUDGET (the parents' pool)")
    time_budget_s: float = _f(0.05, "wall-clock budget of one search")
    shot_patience: int = _f(150, "expansions allowed after the first feasible shot before its best is taken")
    chunk_expansions: int = _f(64, "expansions per numba call between clock checks")


@dataclass(frozen=True)
class Edge:
    """One piece of the searched path: from (p0, v0) over duration_s.

    kind NODE_ORDINARY (0): constant acceleration u; NODE_LANDING (1): landing (x-y constant u, z the
    Hermite cubic to 0); NODE_SHOT (2): the one-shot cubic with coefficients coef [3, 4].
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
        if self.kind == NODE_SHOT:
            c = self.coef
            p = c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3]))
            v = c[:, 1] + s * (2 * c[:, 2] + 3 * s * c[:, 3])
            a = 2 * c[:, 2] + 6 * s * c[:, 3]
            p[:, 2] = np.maximum(p[:, 2], 0.0)  # the check allowed -1e-9: round-off at touch-down
            return p, v, a
        p = self.p0 + self.v0 * s + 0.5 * self.u * s * s
        v = self.v0 + self.u * s
        a = np.broadcast_to(self.u, p.shape).copy()
        if self.kind == NODE_LANDING:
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
    """(params float [kernel.N_PARAMS], iparams int64 [kernel.N_IPARAMS]): the settings of the numba loop, by slot."""
    params = [0.0] * kernel.N_PARAMS
    params[kernel.P_VMAX] = cfg.max_vel_mps
    params[kernel.P_AMAX] = cfg.max_acc_mps2
    params[kernel.P_TAU] = cfg.tau_s
    params[kernel.P_RHO] = cfg.rho
    params[kernel.P_HORIZON] = horizon
    params[kernel.P_GOAL_TOL] = cfg.goal_tolerance_m
    params[kernel.P_SHOT_RADIUS] = cfg.shot_radius_m
    params[kernel.P_W_HEUR] = cfg.heuristic_weight
    params[kernel.P_POS_BIN] = cfg.pos_bin_m
    params[kernel.P_VEL_BIN] = cfg.vel_bin_mps
    params[kernel.P_GROUND_Z] = cfg.ground_z_m
    params[kernel.P_AIR_RATIO] = cfg.air_power_ratio
    params[kernel.P_KMAX] = cfg.max_curvature_1pm
    params[kernel.P_VMIN_CURV] = cfg.curvature_min_speed_mps
    params[kernel.P_CHECK_STEP] = cfg.check_step_m
    params[kernel.P_PATIENCE] = cfg.shot_patience
    params[kernel.P_AIR_TERM] = AIR_HEURISTICS.index(cfg.air_heuristic)
    iparams = [0] * kernel.N_IPARAMS
    iparams[kernel.IP_FRONTIER] = int(cfg.parent_frontier_penalty)
    iparams[kernel.IP_ALLOW_FLIGHT] = int(cfg.allow_flight)
    iparams[kernel.IP_N_CHECK] = n_check
    iparams[kernel.IP_MAX_NODES] = cfg.max_nodes
    return np.array(params, dtype=np.float64), np.array(iparams, dtype=np.int64)


def _goal_column(occ, origin, voxel_m, goal_p, cfg: SearchConfig) -> tuple[int, int, int] | None:
    """(k0, gi, gj): the floor's voxel layer and the goal's column, the cells the per-column grids of the
    heuristic are built from; None when those grids do not apply (the parent's cost, a goal off the floor,
    the floor or the goal outside the grid)."""
    k0 = int(math.floor((0.0 - origin[2]) / voxel_m))
    gi = int(math.floor((goal_p[0] - origin[0]) / voxel_m))
    gj = int(math.floor((goal_p[1] - origin[1]) / voxel_m))
    if (cfg.parent_frontier_penalty or goal_p[2] >= cfg.ground_z_m
            or not (0 <= k0 < occ.shape[2]) or not (0 <= gi < occ.shape[0] and 0 <= gj < occ.shape[1])):
        return None
    return k0, gi, gj


def _crossing_map(occ, origin, voxel_m, goal_p, cfg):
    """(cross float [X,Y] m, surcharge): crossing_heights towards the goal's column, and the air
    surcharge per second of the heuristic (0: no air-time term, e.g. a goal in the air)."""
    cells = _goal_column(occ, origin, voxel_m, goal_p, cfg) if cfg.allow_flight else None
    if cells is None:
        return np.zeros((1, 1)), 0.0
    k0, gi, gj = cells
    surcharge = (cfg.air_power_ratio - 1.0) * cfg.rho
    if cfg.air_heuristic in ("none", "landing"):
        return ground_reach(occ, k0, gi, gj), surcharge
    return crossing_heights(occ, k0, float(voxel_m), gi, gj), surcharge


def _route_map(occ, origin, voxel_m, goal_p, cfg: SearchConfig) -> np.ndarray:
    """Route guidance's detour factor per column (heuristics.route_detour_factor_memo), which the kernel multiplies
    the straight-line heuristic by (kernel._child_f), or a 1 x 1 placeholder of 0 (off, or no _goal_column)."""
    cells = _goal_column(occ, origin, voxel_m, goal_p, cfg) if cfg.route_guidance else None
    if cells is None:
        return np.zeros((1, 1))
    k0, gi, gj = cells
    return route_detour_factor_memo(occ, k0, float(voxel_m), gi, gj, cfg.rho, cfg.max_vel_mps, cfg.max_acc_mps2,
                                    cfg.air_power_ratio if cfg.allow_flight else None)


def _start_state(start_p, start_v, cfg: SearchConfig) -> tuple[np.ndarray, np.ndarray, bool]:
    """(p, v, on_ground): a start below ground_z_m with |vz| small is put on the floor exactly."""
    sp = np.array(start_p, dtype=float).reshape(3)
    sv = np.array(start_v, dtype=float).reshape(3)
    on_ground = sp[2] < cfg.ground_z_m and abs(sv[2]) < 1e-3
    if on_ground:
        sp[2] = 0.0
        sv[2] = 0.0
    return sp, sv, on_ground


def _new_nodes(cfg: SearchConfig, sp, sv, gp, start_ground) -> tuple[np.ndarray, ...]:
    """The kernel's node arrays and open heap, with the start as node 0 on the heap:
    (npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid), room for max_nodes + 1."""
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
    return npos, nvel, ng, nf, nparent, nu, ndur, nkind, nground, hf, hid


def _new_counters() -> np.ndarray:
    """The kernel's counters for a fresh search: the start node stored and on the heap, nothing found yet."""
    counters = [0] * kernel.N_COUNTERS
    counters[kernel.C_HEAP_SIZE] = 1
    counters[kernel.C_NODES] = 1
    counters[kernel.C_EXPANDED] = 0
    counters[kernel.C_RESULT] = -1
    counters[kernel.C_STATUS] = SearchStatus.RUNNING.value
    counters[kernel.C_SHOT_NODE] = -1
    counters[kernel.C_FIRST_SHOT_AT] = -1
    return np.array(counters, dtype=np.int64)


def _new_closed_table(max_nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(keys, best g, closed) of the hash table over state bins: open addressing, a power of two at least
    twice the most keys it can get (max_nodes + 2), so probes stay short."""
    tsize = 1 << int(math.ceil(math.log2(2 * (max_nodes + 2))))
    return np.full(tsize, -1, dtype=np.int64), np.empty(tsize), np.zeros(tsize, dtype=np.bool_)


def _path_edges(end: int, nodes: tuple[np.ndarray, ...], gp) -> list[Edge]:
    """The edges from the start (node 0) to node `end`, following the parent links."""
    npos, nvel, _ng, _nf, nparent, nu, ndur, nkind = nodes[:8]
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
            # The shot's coefficients are not stored: they follow from the parent state, the goal and T.
            coef = cubic_coeffs(npos[par], nvel[par], gp, np.zeros(3), float(ndur[n]))
            edges.append(Edge(npos[par].copy(), nvel[par].copy(), np.zeros(3), float(ndur[n]), NODE_SHOT, coef))
        else:
            edges.append(Edge(npos[par].copy(), nvel[par].copy(), nu[n].copy(), float(ndur[n]), int(nkind[n])))
    return edges


def soft_cost_array(soft_cost, shape, where: str = "search.soft_cost") -> np.ndarray:
    """`soft_cost` as the search reads it: checked (shape, finite, >= 0; errors name `where`) and C-contiguous
    float32 (one compiled kernel; no copy when it is so already), or a 1 x 1 x 1 placeholder when None.
    PlanningMap.soft_cost is checked by the same rule."""
    if soft_cost is None:
        return np.zeros((1, 1, 1), dtype=np.float32)
    soft = np.ascontiguousarray(soft_cost, dtype=np.float32)
    if soft.shape != tuple(shape):
        raise BadArgumentError(f"{where}: expected shape {tuple(shape)}, found {soft.shape}")
    bad = ~(np.isfinite(soft) & (soft >= 0))
    if bad.any():
        raise BadArgumentError(f"{where}: expected finite values >= 0, found {soft[bad].ravel()[0]!r}")
    return soft


def search(start_p, start_v, goal_p, occupied_inflated: np.ndarray, origin_m, voxel_m: float,
           cfg: SearchConfig = SearchConfig(), ground_speed_cap: np.ndarray | None = None,
           time_budget_s: float | None = None, soft_cost: np.ndarray | None = None) -> SearchResult:
    """Kinodynamic search from (start_p, start_v) towards goal_p (arrive at rest).

    `occupied_inflated` bool [X,Y,Z] over the grid at `origin_m` / `voxel_m`; `ground_speed_cap`
    float [X,Y] (m/s) caps the horizontal speed on the ground per cell; `soft_cost` float [X,Y,Z] >= 0
    is a cost per second that every edge (primitive, landing, shot) pays while its collision samples lie
    in a voxel (free voxels only; blocked ones stay walls). A start with z < ground_z_m and |vz| small is
    taken as on the ground and put at z = 0, vz = 0 exactly.
    """
    t_begin = time.perf_counter()
    _check_config(cfg)
    budget = cfg.time_budget_s if time_budget_s is None else float(time_budget_s)
    sp, sv, start_ground = _start_state(start_p, start_v, cfg)
    gp = np.array(goal_p, dtype=float).reshape(3)
    occ = np.ascontiguousarray(occupied_inflated, dtype=np.bool_)
    origin = np.asarray(origin_m, dtype=float).reshape(3)
    if not (budget > 0):
        return SearchResult(SearchStatus.TIMEOUT, (), math.inf, 0, 0, time.perf_counter() - t_begin, None,
                            f"time budget {budget} s leaves no time to search")
    cap_arr = np.zeros((1, 1)) if ground_speed_cap is None else np.ascontiguousarray(ground_speed_cap, dtype=float)
    soft = soft_cost_array(soft_cost, occ.shape)
    # Upper bound on the samples per primitive: the farthest a primitive can go (per-axis limits).
    n_check = max(2, int(math.ceil(math.sqrt(3.0) * cfg.max_vel_mps * cfg.tau_s / cfg.check_step_m)))
    nodes = _new_nodes(cfg, sp, sv, gp, start_ground)
    counters = _new_counters()
    tkeys, tg, tclosed = _new_closed_table(cfg.max_nodes)
    shot_best = np.array([np.inf])
    # The horizon only ends the search when the goal lies beyond it; a goal inside it must be reached.
    horizon = cfg.horizon_m if np.linalg.norm(gp - sp) > cfg.horizon_m else math.inf
    params, iparams = _kernel_params(cfg, horizon, n_check)
    cross, surcharge = _crossing_map(occ, origin, float(voxel_m), gp, cfg)
    route = _route_map(occ, origin, float(voxel_m), gp, cfg)
    status = SearchStatus.RUNNING
    while True:
        _search_chunk(occ, origin, float(voxel_m), cap_arr, ground_speed_cap is not None, soft, soft_cost is not None,
                      cross, route, surcharge,
                      sp, gp, params, iparams, *nodes, counters, tkeys, tg, tclosed, shot_best, cfg.chunk_expansions)
        code = int(counters[kernel.C_STATUS])  # a Python int: numpy compares with an IntEnum slowly (3 us)
        if code != SearchStatus.RUNNING:
            status = SearchStatus(code)
            break
        if time.perf_counter() - t_begin > budget:
            status = SearchStatus.TIMEOUT
            break
    if status in (SearchStatus.NO_PATH, SearchStatus.BUDGET, SearchStatus.TIMEOUT) and \
            counters[kernel.C_SHOT_NODE] >= 0:
        # A feasible shot was found before the budget ran out: it is a valid (if not best) path.
        status = SearchStatus.REACHED_GOAL
        counters[kernel.C_RESULT] = counters[kernel.C_SHOT_NODE]
    elapsed = time.perf_counter() - t_begin
    expanded, stored = int(counters[kernel.C_EXPANDED]), int(counters[kernel.C_NODES])
    if status not in (SearchStatus.REACHED_GOAL, SearchStatus.REACHED_HORIZON):
        msg = {SearchStatus.NO_PATH: "open set exhausted: no collision-free path within the limits",
               SearchStatus.BUDGET: f"node budget {cfg.max_nodes} exhausted",
               SearchStatus.TIMEOUT: f"time budget {budget:.4f} s exhausted"}[status]
        return SearchResult(status, (), math.inf, expanded, stored, elapsed, None, msg)
    end = int(counters[kernel.C_RESULT])
    npos, nvel, ng = nodes[:3]
    return SearchResult(status, tuple(_path_edges(end, nodes, gp)), float(ng[end]), expanded, stored, elapsed,
                        (npos[end].copy(), nvel[end].copy()),
                        "goal reached" if status == SearchStatus.REACHED_GOAL else "horizon reached")


def trajectory_cost(p, v, a, dt_s: float, goal_p, occupied_inflated: np.ndarray, origin_m, voxel_m: float,
                    cfg: SearchConfig = SearchConfig(), soft_cost: np.ndarray | None = None) -> float:
    """The search's estimate of the whole trip along a sampled trajectory: f = g + h of its end.

    `p`, `v`, `a` float [N, 3] at times 0, dt_s, ..., (N - 1) dt_s. g charges each of the N - 1
    intervals as a search edge is charged: (|a|^2 + time rate + soft cost) dt, the time rate rho on
    the ground (z < ground_z_m at the interval's start) and the air rate of `search` in the air
    (rho * air_power_ratio; rho with the parent's frontier cost). h is the search's own f of the end
    state as a node, unweighted (w = 1, kernel._child_f): the time-effort heuristic to rest at the
    goal, the air-time term of `cfg.air_heuristic` on this map, and the parent's frontier penalty
    when that cost is asked for. It is the yardstick on which the receding-horizon loop compares the
    rest of the trajectory it follows with a new plan (Planner.keeps_current); inf when the end
    cannot reach the goal on this map.
    """
    return trajectory_costs([(p, v, a)], dt_s, goal_p, occupied_inflated, origin_m, voxel_m, cfg, soft_cost)[0]


def trajectory_costs(trajectories, dt_s: float, goal_p, occupied_inflated: np.ndarray, origin_m, voxel_m: float,
                     cfg: SearchConfig = SearchConfig(), soft_cost: np.ndarray | None = None) -> list[float]:
    """`trajectory_cost` of each (p, v, a) in `trajectories` on one map: the map's part (the air-time
    term's column grid, the soft-cost check) is computed once for all."""
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise BadArgumentError(f"trajectory_cost: dt_s: expected a finite number > 0, found {dt_s!r}")
    _check_config(cfg)
    gp = np.array(goal_p, dtype=float).reshape(3)
    occ = np.ascontiguousarray(occupied_inflated, dtype=np.bool_)
    origin = np.asarray(origin_m, dtype=float).reshape(3)
    inv_vox = 1.0 / float(voxel_m)
    soft = None if soft_cost is None else soft_cost_array(soft_cost, occ.shape, "trajectory_cost: soft_cost")
    cross, surcharge = _crossing_map(occ, origin, float(voxel_m), gp, cfg)
    route = _route_map(occ, origin, float(voxel_m), gp, cfg)
    air_rate = cfg.rho * (1.0 if cfg.parent_frontier_penalty else cfg.air_power_ratio)  # as the kernel's air_cost
    costs = []
    for p, v, a in trajectories:
        p = np.asarray(p, dtype=float).reshape(-1, 3)
        v = np.asarray(v, dtype=float).reshape(-1, 3)
        a = np.asarray(a, dtype=float).reshape(-1, 3)
        if not (len(p) == len(v) == len(a) >= 1):
            raise BadArgumentError(f"trajectory_cost: expected p, v, a of one length >= 1, found {len(p)}, "
                                   f"{len(v)}, {len(a)}")
        head = slice(0, len(p) - 1)
        rate = np.where(p[head, 2] < cfg.ground_z_m, cfg.rho, air_rate)
        g = float(np.sum((np.einsum("ij,ij->i", a[head], a[head]) + rate) * dt_s))
        if soft is not None:  # the kernel's look-up (indices clamped to the grid)
            g += sum(float(kernel._soft_at(soft, origin, inv_vox, x, y, z)) for x, y, z in p[head]) * dt_s
        end_p, end_v, on_ground = _start_state(p[-1], v[-1], cfg)
        costs.append(float(kernel._child_f(g, end_p, end_v, gp, np.zeros(3), cfg.rho, 1.0, cross, route, origin,
                                           inv_vox, surcharge, AIR_HEURISTICS.index(cfg.air_heuristic), cfg.tau_s,
                                           cfg.max_acc_mps2, on_ground, cfg.parent_frontier_penalty)))
    return costs
