"""The hierarchical air-ground planner: search -> B-spline fit -> optimisation -> checked trajectory.

The pipeline of Fast-Planner (Zhou et al. RA-L 2019, sections III-IV) as used by TABV (Zhang et
al. 2022) and AGRNav (Wang et al. 2024, section IV-C): the kinodynamic search (kinodynamic.py)
finds a dynamically feasible path on the inflated map, a uniform cubic B-spline is fitted to it
(bspline.py) and optimised against the ESDF (optimizer.py), then its knot span is stretched until
the limits hold. The result is checked against the inflated map at fine spacing; if the optimised
curve touches an inflated voxel the un-optimised fit is tried, and then the searched path itself,
which is collision-checked by construction, so a returned trajectory never enters the inflated map.

Every failure is a `PlanStatus` with a message, never an exception (docs/bad_inputs.md rows 17-24):
NaN or infinite start / goal / velocity and non-positive limits -> BAD_INPUT; start or goal
outside the grid -> OUT_OF_BOUNDS; start in the inflated map -> START_OCCUPIED; goal in it ->
snapped to the nearest free ground cell within `goal_snap_radius_m` (reported in `snapped_goal`)
or GOAL_OCCUPIED when snapping is off or finds nothing; start == goal at rest -> OK with a
trivial (still) trajectory; time budget <= 0 -> TIMEOUT at once; unreachable -> NO_PATH within the
node and time budgets. Goals are on the ground: a goal below `ground_z_m` is put at z = 0.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from dataclasses import dataclass, field

import numpy as np

from agrnav.config import replace
from agrnav.errors import is_real
from agrnav.paper import PARENT_HORIZON_M
from agrnav.planning.bspline import GROUND_Z_M, UniformBspline, fit_bspline, ground_air_intervals
from agrnav.planning.kinodynamic import SearchConfig, SearchResult, SearchStatus, search, trajectory_costs
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.optimizer import OptimizerConfig, optimize, stretch_knots
from agrnav.planning.speed_compensation import SpeedCompensationConfig, ground_speed_cap, nominal_ground_speed
from agrnav.planning.state import State, goal_point


class PlanStatus(enum.Enum):
    OK = "ok"
    START_OCCUPIED = "start_occupied"
    GOAL_OCCUPIED = "goal_occupied"
    OUT_OF_BOUNDS = "out_of_bounds"
    NO_PATH = "no_path"
    TIMEOUT = "timeout"
    BAD_INPUT = "bad_input"


def _f(default, help_: str):
    return field(default=default, metadata={"help": help_})


@dataclass(frozen=True)
class PlannerConfig:
    search: SearchConfig = field(default_factory=SearchConfig, metadata={"help": "kinodynamic search"})
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig, metadata={"help": "B-spline optimiser"})
    speed: SpeedCompensationConfig = field(default_factory=SpeedCompensationConfig,
                                           metadata={"help": "semantic ground speed table"})
    use_speed_compensation: bool = _f(True, "drive faster than nominal over passable classes under the path "
                                            "(needs ground_class; else the nominal ground speed everywhere)")
    fallback_heuristic_weight: float = _f(5.0, "greedier retry when the first search runs out of nodes or time")
    first_search_share: float = _f(0.5, "share of the remaining budget the first search may use")
    fallback_horizon_m: float | None = _f(PARENT_HORIZON_M, "when the search and its greedy retry run out of nodes "
                                                            "or time, both again with this shorter horizon (null: "
                                                            "no retry)")
    speed_compensation_in_search: bool = _f(False, "also cap the search's ground primitives (slower search)")
    optimize: bool = _f(True, "run the B-spline optimiser (False: fitted search path only)")
    knot_span_s: float = _f(0.2, "B-spline knot span")
    fit_sample_s: float = _f(0.05, "spacing of the search path samples the B-spline is fitted to")
    verify_step_s: float = _f(0.005, "spacing of the final collision check along the trajectory (<= 2.2 cm at "
                                     "the speed limit, a fifth of a voxel)")
    start_escape_m: float = _f(0.5, "a start inside the inflated map but outside every obstacle plans on a map whose "
                                    "inflation within this radius of the start is lifted (0: START_OCCUPIED)")
    snap_goal: bool = _f(True, "move an occupied goal to the nearest free ground cell (else GOAL_OCCUPIED)")
    goal_snap_radius_m: float = _f(1.0, "how far a goal may be moved")
    time_budget_s: float = _f(0.1, "budget of one plan() call (search + optimisation)")
    ground_z_m: float = _f(GROUND_Z_M, "mode rule: z below this is on the ground")
    ground_climb_mps: float = _f(0.1, "a start below ground_z_m climbing slower than this is put on the ground")
    commit_margin: float | None = _f(0.1, "receding-horizon commitment (keeps_current): a periodic replan replaces "
                                           "the trajectory being followed only when its estimated trip cost is this "
                                           "fraction lower (0.1: a tenth); null: always replace (the parents' rule)")
    commit_min_rest_s: float = _f(1.5, "commitment keeps a trajectory only while at least this much of it is left")
    commit_route_guidance: bool = _f(False, "commitment prices the kept trajectory and the new plan beyond their ends "
                                            "with route guidance's detour factor (SearchConfig.route_guidance) even "
                                            "when the search does not use it")


class Trajectory:
    """A time-parametrised path from t = 0 to duration_s: a B-spline or the searched pieces."""

    def __init__(self, spline: UniformBspline | None = None, pieces: SearchResult | None = None,
                 ground_z_m: float = GROUND_Z_M) -> None:
        if (spline is None) == (pieces is None):
            raise ValueError("Trajectory: give exactly one of spline, pieces")
        self.spline = spline
        self.pieces = pieces
        self.ground_z_m = ground_z_m
        self.kind = "bspline" if spline is not None else "pieces"

    @property
    def duration_s(self) -> float:
        return self.spline.duration_s if self.spline is not None else self.pieces.duration_s

    @property
    def control_points(self) -> np.ndarray | None:
        return None if self.spline is None else self.spline.control_points

    def sample(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, v, a) [N, 3] at times t_s (clamped to [0, duration_s])."""
        t = np.clip(np.asarray(t_s, dtype=float).reshape(-1), 0.0, self.duration_s)
        if self.spline is not None:
            return self.spline.sample(t)
        return _sample_pieces(self.pieces, t)

    def is_ground(self, t_s) -> np.ndarray:
        return self.sample(t_s)[0][:, 2] < self.ground_z_m

    def segments(self, step_s: float = 0.01) -> list[tuple[float, float, bool]]:
        """Maximal (t0, t1, is_ground) intervals covering [0, duration_s]."""
        if self.spline is not None:
            return ground_air_intervals(self.spline, self.ground_z_m, step_s)
        n = max(2, int(math.ceil(self.duration_s / step_s)) + 1)
        ts = np.linspace(0.0, self.duration_s, n)
        g = self.is_ground(ts)
        out, t0 = [], 0.0
        for i in range(1, n):
            if g[i] != g[i - 1]:
                out.append((t0, float(ts[i]), bool(g[i - 1])))
                t0 = float(ts[i])
        out.append((t0, self.duration_s, bool(g[-1])))
        return out

    def ground_intervals(self) -> list[tuple[float, float]]:
        return [(a, b) for a, b, g in self.segments() if g]

    def air_intervals(self) -> list[tuple[float, float]]:
        return [(a, b) for a, b, g in self.segments() if not g]

    def state_at(self, t_s: float) -> State:
        """The state to replan from at time t_s along this trajectory."""
        p, v, a = self.sample([t_s])
        return State(p[0], v[0], a[0])


def _sample_pieces(res: SearchResult, t: np.ndarray):
    starts = np.cumsum([0.0] + [e.duration_s for e in res.edges])
    idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(res.edges) - 1)
    p = np.empty((t.size, 3))
    v = np.empty((t.size, 3))
    a = np.empty((t.size, 3))
    for i, e in enumerate(res.edges):
        m = idx == i
        if m.any():
            p[m], v[m], a[m] = e.sample(np.clip(t[m] - starts[i], 0.0, e.duration_s))
    return p, v, a


@dataclass(frozen=True)
class PlanResult:
    status: PlanStatus
    trajectory: Trajectory | None
    timings_s: dict
    message: str = ""
    snapped_goal: np.ndarray | None = None
    search_nodes: int = 0

    @property
    def ok(self) -> bool:
        return self.status == PlanStatus.OK


def limits_bad(cfg: PlannerConfig) -> str | None:
    """The first vehicle limit or time step of `cfg` that is not a finite number > 0, named; None when
    all are (the planner answers BAD_INPUT otherwise; the benchmark refuses such a config up front)."""
    for owner, names in ((cfg.search, ("max_vel_mps", "max_acc_mps2", "tau_s", "rho", "horizon_m")),
                         (cfg.optimizer, ("max_vel_mps", "max_acc_mps2")), (cfg, ("knot_span_s", "fit_sample_s",
                                                                                   "verify_step_s"))):
        for n in names:
            v = getattr(owner, n)
            if not (is_real(v) and math.isfinite(v) and v > 0):
                return f"{type(owner).__name__}.{n}: expected a finite number > 0, found {v!r}"
    h = cfg.fallback_horizon_m
    if h is not None and not (is_real(h) and math.isfinite(h) and h > 0):
        return f"PlannerConfig.fallback_horizon_m: expected null or a finite number > 0, found {h!r}"
    m = cfg.commit_margin
    if m is not None and not (is_real(m) and 0 <= m < 1):
        return f"PlannerConfig.commit_margin: expected null or a number in [0, 1), found {m!r}"
    r = cfg.commit_min_rest_s
    if not (is_real(r) and math.isfinite(r) and r >= 0):
        return f"PlannerConfig.commit_min_rest_s: expected a finite number >= 0, found {r!r}"
    return None


def trajectory_is_free(traj: Trajectory, pmap: PlanningMap, step_s: float) -> bool:
    n = max(2, int(math.ceil(traj.duration_s / step_s)) + 1)
    p = traj.sample(np.linspace(0.0, traj.duration_s, n))[0]
    return bool(pmap.is_free(p).all())


def ground_curvature_ok(traj: Trajectory, kmax: float, min_speed_mps: float, step_s: float,
                        tolerance: float = 0.1) -> bool:
    """Whether |v x a| / |v|^3 <= kmax (1 + tolerance) wherever the robot drives faster than min_speed_mps."""
    n = max(2, int(math.ceil(traj.duration_s / step_s)) + 1)
    p, v, a = traj.sample(np.linspace(0.0, traj.duration_s, n))
    sp = np.linalg.norm(v[:, :2], axis=1)
    m = (p[:, 2] < traj.ground_z_m) & (sp > min_speed_mps)
    if not m.any():
        return True
    k = np.abs(v[m, 0] * a[m, 1] - v[m, 1] * a[m, 0]) / sp[m] ** 3
    return bool(k.max() <= kmax * (1.0 + tolerance))


def escape_map(pmap: PlanningMap, start_m: np.ndarray, radius_m: float) -> PlanningMap | None:
    """`pmap` with the inflation lifted within `radius_m` of `start_m` (voxels that are inflated but not
    obstacles: ESDF distance > 0 at their centre), or None when the start is inside an obstacle or still
    blocked. A robot that was brought within the inflation margin of an obstacle (one seen only when it
    was that close, or a prediction proved wrong) is physically free; without this it could never plan
    again and froze (START_OCCUPIED) until the episode ended. Only the start's neighbourhood is lifted:
    the rest of the trajectory keeps the full margin."""
    g = pmap.grid
    ijk = g.world_to_index(np.asarray(start_m, dtype=float)[None])[0]
    if not g.contains_index(ijk[None])[0] or pmap.distance[tuple(ijk)] <= 0.0:
        return None
    r = int(math.ceil(radius_m / g.voxel_m))
    lo = np.maximum(ijk - r, 0)
    hi = np.minimum(ijk + r + 1, np.asarray(g.shape))
    box = tuple(slice(a, b) for a, b in zip(lo, hi))
    centres = [g.axis_centers_m(a)[lo[a]:hi[a]] - start_m[a] for a in range(3)]
    d2 = centres[0][:, None, None] ** 2 + centres[1][None, :, None] ** 2 + centres[2][None, None, :] ** 2
    occ = pmap.occupied_inflated.copy()
    occ[box] &= ~((d2 <= radius_m ** 2) & (pmap.distance[box] > 0.0))
    out = dataclasses.replace(pmap, occupied_inflated=occ)
    return out if out.is_free(start_m) else None


def snap_to_free_ground(pmap: PlanningMap, goal_m: np.ndarray, radius_m: float) -> np.ndarray | None:
    """The nearest free ground point (z = 0, a voxel centre in x-y) within radius_m of goal_m, or None."""
    g = pmap.grid
    k0 = int(math.floor((0.0 - g.origin_m[2]) / g.voxel_m))
    if not (0 <= k0 < g.shape[2]):
        return None
    r = int(math.ceil(radius_m / g.voxel_m))
    ij = g.world_to_index(goal_m)[:2]
    lo = np.maximum(ij - r, 0)
    hi = np.minimum(ij + r + 1, np.asarray(g.shape[:2]))
    if np.any(hi <= lo):
        return None
    free = ~pmap.occupied_inflated[lo[0]:hi[0], lo[1]:hi[1], k0]
    if not free.any():
        return None
    ii, jj = np.nonzero(free)
    xy = np.stack([g.axis_centers_m(0)[ii + lo[0]], g.axis_centers_m(1)[jj + lo[1]]], axis=1)
    d = np.linalg.norm(xy - goal_m[:2], axis=1)
    best = int(np.argmin(d))
    if d[best] > radius_m:
        return None
    return np.array([xy[best, 0], xy[best, 1], 0.0])


class Planner:
    """plan(start, goal, map) -> PlanResult; see the module docstring for the statuses."""

    def __init__(self, cfg: PlannerConfig | None = None) -> None:
        self.cfg = cfg or PlannerConfig()

    @property
    def horizon_m(self) -> float:
        """The receding horizon of the first search (SearchConfig.horizon_m): how far ahead a plan reaches."""
        return float(self.cfg.search.horizon_m)

    def replan(self, trajectory: Trajectory, t_now_s: float, goal_m, pmap: PlanningMap,
               time_budget_s: float | None = None) -> PlanResult:
        """Plan again from the state of `trajectory` at t_now_s (the receding-horizon loop)."""
        return self.plan(trajectory.state_at(t_now_s), goal_m, pmap, time_budget_s)

    def keeps_current(self, rest, new, dt_s: float, goal_m, pmap: PlanningMap) -> bool:
        """Commitment of the receding-horizon loop: keep following `rest` instead of taking `new`?

        `rest` (what is left of the trajectory being followed) and `new` (a fresh plan from the same
        reference state) are (p, v, a) arrays [N, 3] sampled `dt_s` apart; `new` was planned on `pmap`. True
        when `commit_margin` is set, at least `commit_min_rest_s` of `rest` is left, every sample of it is
        free on `pmap` (the map the new plan was made on: what was learnt since, e.g. unseen space
        above the body, counts against the old trajectory as against the new one), and the new plan's
        estimated trip cost (kinodynamic.trajectory_cost: its edges' cost plus the unweighted heuristic
        of its end, on this map) is not `commit_margin` below the rest's. Between near-equal ways
        (two gaps beside one box) a loop that always takes the newest plan can switch every second
        and never pass either (docs/decisions.md, "Receding-horizon commitment"); the margin makes
        it switch only for a clearly cheaper way, e.g. one that new map data opened. With
        `commit_route_guidance` both ends are priced with the route's detour factor (the detour a long wall
        forces beyond the horizon, which the straight-line heuristic does not see; docs/decisions.md, "Route
        guidance"), whether or not the search itself is guided by it.
        """
        cfg = self.cfg
        if cfg.commit_margin is None or (len(rest[0]) - 1) * dt_s < cfg.commit_min_rest_s:
            return False
        rest_p = np.asarray(rest[0], dtype=float).reshape(-1, 3)
        if not np.all(pmap.is_free(rest_p)):
            return False
        goal = goal_point(goal_m)
        if goal is None:
            return False
        if goal[2] < cfg.ground_z_m:
            goal = np.array([goal[0], goal[1], 0.0])
        grid = pmap.grid
        scfg = replace(cfg.search, route_guidance=True) if cfg.commit_route_guidance else cfg.search
        j_rest, j_new = trajectory_costs((rest, new), dt_s, goal, pmap.occupied_inflated, grid.origin, grid.voxel_m,
                                         scfg, pmap.soft_cost)
        return not (j_new < (1.0 - cfg.commit_margin) * j_rest)

    def plan(self, start: State, goal_m, pmap: PlanningMap, time_budget_s: float | None = None) -> PlanResult:
        t_begin = time.perf_counter()
        cfg = self.cfg
        timings = {"search": 0.0, "optimize": 0.0, "total": 0.0}

        def done(status, traj=None, msg="", snapped=None, nodes=0):
            timings["total"] = time.perf_counter() - t_begin
            return PlanResult(status, traj, timings, msg, snapped, nodes)

        bad = limits_bad(cfg)
        if bad:
            return done(PlanStatus.BAD_INPUT, msg=bad)
        if not isinstance(start, State):
            return done(PlanStatus.BAD_INPUT, msg=f"start: expected a State, found {type(start).__name__}")
        if not start.is_finite():
            return done(PlanStatus.BAD_INPUT, msg=f"start: expected finite p, v, a, found {start.p_m}, "
                                                  f"{start.v_mps}, {start.a_mps2}")
        goal = goal_point(goal_m)
        if goal is None:
            return done(PlanStatus.BAD_INPUT, msg=f"goal_m: expected 3 finite numbers, found {goal_m!r}")
        budget = cfg.time_budget_s if time_budget_s is None else float(time_budget_s)
        if not (budget > 0):  # also catches NaN
            return done(PlanStatus.TIMEOUT, msg=f"time budget {budget} s leaves no time to plan")
        goal = goal.copy()
        if goal[2] < cfg.ground_z_m:
            goal[2] = 0.0
        p0 = np.array(start.p_m)
        v0 = np.clip(start.v_mps, -cfg.search.max_vel_mps, cfg.search.max_vel_mps)  # docs/bad_inputs.md row 22
        a0 = np.clip(start.a_mps2, -cfg.search.max_acc_mps2, cfg.search.max_acc_mps2)
        # A state below the mode threshold that is not climbing is on the ground: the B-spline's
        # touch-down leaves a small vz, and taking that as airborne would force a new take-off
        # (an airborne start's primitives must end above ground_z_m).
        on_ground = p0[2] < cfg.ground_z_m and v0[2] < cfg.ground_climb_mps
        if on_ground:
            p0[2], v0[2], a0[2] = 0.0, 0.0, 0.0
        grid = pmap.grid
        for name, p in (("start", p0), ("goal", goal)):
            if not (grid.contains_point(p) and p[2] >= 0.0):
                return done(PlanStatus.OUT_OF_BOUNDS, msg=f"{name} {p.tolist()} outside the map "
                                                          f"[{grid.origin.tolist()}, {grid.max_m.tolist()})")
        escaped = ""
        if not pmap.is_free(p0):
            lifted = escape_map(pmap, p0, cfg.start_escape_m) if cfg.start_escape_m > 0 else None
            if lifted is None:
                return done(PlanStatus.START_OCCUPIED, msg=f"start {p0.tolist()} is inside the inflated map")
            pmap, escaped = lifted, f" (start in the inflated map: inflation lifted within {cfg.start_escape_m} m)"
        snapped = None
        if not pmap.is_free(goal):
            snapped = snap_to_free_ground(pmap, goal, cfg.goal_snap_radius_m) if cfg.snap_goal else None
            if snapped is None:
                return done(PlanStatus.GOAL_OCCUPIED, msg=f"goal {goal.tolist()} is inside the inflated map"
                            + (f" and no free ground cell lies within {cfg.goal_snap_radius_m} m" if cfg.snap_goal
                               else ""))
            goal = snapped
        if np.linalg.norm(goal - p0) < 1e-6 and np.linalg.norm(v0) < 1e-6:
            still = UniformBspline(np.repeat(p0[None], 4, axis=0), cfg.knot_span_s)
            return done(PlanStatus.OK, Trajectory(still, ground_z_m=cfg.ground_z_m), "start == goal: stay",
                        snapped)

        # Every method drives at the nominal ground speed; semantics may only raise it (section III).
        if cfg.use_speed_compensation and pmap.ground_class is not None:
            cap = ground_speed_cap(pmap.ground_class, cfg.search.max_vel_mps, cfg.speed)
        else:
            cap = np.full(grid.shape[:2], nominal_ground_speed(cfg.search.max_vel_mps, cfg.speed))
        t_search = time.perf_counter()
        remaining = budget - (t_search - t_begin)
        # By default the caps act in the back end only (per ground control point, then stretching):
        # capping the search's primitives too makes it explore far more nodes (the heuristic cannot
        # know the caps), for paths the back end slows down anyway.
        search_cap = cap if cfg.speed_compensation_in_search else None
        res = self._search(p0, v0, goal, pmap, grid, search_cap, remaining, budget, t_begin)
        timings["search"] = time.perf_counter() - t_search
        if not res.ok:
            status = PlanStatus.TIMEOUT if res.status == SearchStatus.TIMEOUT else PlanStatus.NO_PATH
            return done(status, msg=res.message, snapped=snapped, nodes=res.nodes_expanded)
        if not res.edges:  # already within the goal tolerance at rest
            still = UniformBspline(np.repeat(p0[None], 4, axis=0), cfg.knot_span_s)
            return done(PlanStatus.OK, Trajectory(still, ground_z_m=cfg.ground_z_m), "within the goal tolerance",
                        snapped, res.nodes_expanded)

        t_opt = time.perf_counter()
        traj, how = self._back_end(res, p0, v0, a0, pmap, cap, budget - (t_opt - t_begin))
        timings["optimize"] = time.perf_counter() - t_opt
        return done(PlanStatus.OK, traj, f"{res.message}; {how}{escaped}", snapped, res.nodes_expanded)

    def _search(self, p0, v0, goal, pmap: PlanningMap, grid, search_cap, remaining_s: float, budget: float,
                t_begin: float) -> SearchResult:
        """The front end: the search in its share of the remaining time and, when it ran out of nodes or time,
        one greedier retry (`fallback_heuristic_weight`) in what is left of the budget; when both ran out, the
        pair again with the shorter `fallback_horizon_m` (a longer horizon has more to search before it may
        stop: behind a full-width barrier on a known map it must find the whole flight)."""
        cfg = self.cfg
        horizons = [cfg.search.horizon_m]
        if cfg.fallback_horizon_m is not None and cfg.fallback_horizon_m < cfg.search.horizon_m:
            horizons.append(cfg.fallback_horizon_m)
        expanded, spent, res = 0, 0.0, None
        for i, horizon in enumerate(horizons):
            scfg = cfg.search if i == 0 else replace(cfg.search, horizon_m=horizon)
            share = cfg.first_search_share if i == 0 else cfg.first_search_share * 0.5
            left = budget - (time.perf_counter() - t_begin) if i > 0 else remaining_s
            res = search(p0, v0, goal, pmap.occupied_inflated, grid.origin, grid.voxel_m, scfg,
                         ground_speed_cap=search_cap, time_budget_s=left * share, soft_cost=pmap.soft_cost)
            expanded, spent = expanded + res.nodes_expanded, spent + res.time_s
            note = "" if i == 0 else f" (horizon {horizon:g} m)"
            if res.status in (SearchStatus.BUDGET, SearchStatus.TIMEOUT) and \
                    cfg.fallback_heuristic_weight > scfg.heuristic_weight:
                # The accumulated air cost makes the near-optimal search explore every cheap ground state
                # before it accepts a flight; a greedier weight finds a (costlier) flight quickly.
                left = budget - (time.perf_counter() - t_begin)
                if i + 1 < len(horizons):
                    left *= 0.5  # half of what is left stays for the shorter horizon
                retry = search(p0, v0, goal, pmap.occupied_inflated, grid.origin, grid.voxel_m,
                               replace(scfg, heuristic_weight=cfg.fallback_heuristic_weight),
                               ground_speed_cap=search_cap, time_budget_s=left, soft_cost=pmap.soft_cost)
                expanded, spent = expanded + retry.nodes_expanded, spent + retry.time_s
                res, note = retry, note + f" (greedy retry, w = {cfg.fallback_heuristic_weight})"
            if res.ok or res.status not in (SearchStatus.BUDGET, SearchStatus.TIMEOUT):
                break
        return SearchResult(res.status, res.edges, res.cost, expanded, res.nodes_stored, spent, res.end_state,
                            res.message + note)

    def _back_end(self, res: SearchResult, p0, v0, a0, pmap: PlanningMap, cap, remaining_s: float):
        cfg = self.cfg
        ts, ps, vs, accs = res.sample(cfg.fit_sample_s)
        # Boundary accelerations are the searched path's own: a double integrator may jump in
        # acceleration at the start, and forcing the robot's current one on the C2 spline would
        # bend the first knot spans far beyond the limits.
        fit = fit_bspline(ts, ps, cfg.knot_span_s, start_vel=v0, start_acc=accs[0], end_vel=vs[-1], end_acc=accs[-1])
        candidates = []
        n = fit.control_points.shape[0]
        vmax_seg = np.full(n - 1, cfg.optimizer.max_vel_mps)
        if cap is not None:
            q = fit.control_points
            mid = 0.5 * (q[1:] + q[:-1])
            ij = np.clip(pmap.grid.world_to_index(mid)[:, :2], 0, np.asarray(cap.shape) - 1)
            on_floor = np.abs(q[:, 2]) <= cfg.optimizer.ground_z_bound_m
            ground_v = on_floor[1:] & on_floor[:-1]
            vmax_seg = np.where(ground_v, np.minimum(vmax_seg, cap[ij[:, 0], ij[:, 1]]), vmax_seg)
        if cfg.optimize and remaining_s > 0:
            opt_cfg = cfg.optimizer
            if opt_cfg.time_budget_s > 0 and opt_cfg.time_budget_s > remaining_s:
                opt_cfg = replace(opt_cfg, time_budget_s=max(remaining_s, 1e-4))
            out = optimize(fit, pmap.distance, pmap.grid.origin, pmap.grid.voxel_m, opt_cfg,
                           fix_end=res.status == SearchStatus.REACHED_GOAL, end_target_m=res.end_state[0],
                           vmax_seg=vmax_seg, z_max_m=float(pmap.grid.max_m[2]) - pmap.grid.voxel_m)
            candidates.append((out.spline, "optimised B-spline"))
        plain = fit.control_points.copy()
        plain[np.abs(plain[:, 2]) <= cfg.optimizer.ground_z_bound_m, 2] = 0.0
        stretched, _ = stretch_knots(UniformBspline(plain, fit.dt_s), vmax_seg, cfg.optimizer.max_acc_mps2,
                                     cfg.optimizer.max_stretch_ratio, cfg.optimizer.max_stretch_iterations)
        label = "fitted B-spline (the optimised one was rejected)" if candidates else "fitted B-spline"
        candidates.append((stretched, label))
        kmax = cfg.search.max_curvature_1pm
        for spline, how in candidates:
            traj = Trajectory(spline, ground_z_m=cfg.ground_z_m)
            # The curvature term is soft (weight 0.005): a spline that still turns tighter than the
            # car-like limit on the ground is rejected like one that collides.
            if trajectory_is_free(traj, pmap, cfg.verify_step_s) and \
                    ground_curvature_ok(traj, kmax, cfg.search.curvature_min_speed_mps, cfg.verify_step_s):
                return traj, how
        return Trajectory(pieces=res, ground_z_m=cfg.ground_z_m), \
            "searched path (the B-splines collided or broke the curvature limit)"
