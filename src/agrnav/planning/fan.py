"""Fan et al. 2019 baseline: grid A* with an aerial cost, then greedy motion primitives, no smoothing.

After D. D. Fan, R. Thakker, T. Bartlett et al., "Autonomous Hybrid Ground/Aerial Mobility in
Unknown Environments", IROS 2019, as summarised in docs/facts.md section 4: a global grid A* whose
cells above the ground cost more (so it drives where it can and flies where it must), then, at
each step, a set of motion primitives is rolled out from the current state and the one that ends
closest to a local target about 5 m ahead along the A* path, minus a clearance bonus, is executed
directly. There is no trajectory optimisation: the executed trajectory is the chain of primitives
(piecewise constant acceleration, C1), returned as a `Trajectory` of pieces.

Choices made here (the paper leaves them open): A* runs on the planning map's own cells
(`astar_pool` = 1; a coarser max-pooled grid closes every passage one or two free voxels wide)
with full 26-connectivity, pure vertical moves included (the vehicle takes off and climbs in
place), without corner cutting (a diagonal move needs every cell of the box it spans free, so the
path's straight segments stay in free cells and can be followed), and with no margin beyond the
map's inflation (`astar_margin_cells` = 0: the inflation is already the body radius plus a voxel;
a margin on top sealed the 3 m corridor, whose 0.9 m gaps keep 0.1 m of free space after
inflation). A move into a cell whose bottom is above the ground layer costs `aerial_cost` times
its length plus `height_cost` per metre of height (Euclidean heuristic, admissible since every
move costs at least its length). The primitives are the 125 accelerations {-a, -a/2, 0, a/2, a}^3
held `step_s` (0.4 s), rejected when they collide with the inflated map (samples at most half a
voxel apart; a sample within 1 mm of a free cell's face counts as free on either side, so that a
state on an accepted trajectory is always a valid start) or break the velocity limit; standing
still at rest is not a primitive (it would be a fixed point of the deterministic greedy chain); on
the ground az = 0 or take-off, and an airborne primitive reaching z < 0.1 m lands with the same
vertical cubic as the hybrid A*, over the shortest of 1, 2 or 3 steps that keeps the acceleration
limit (one step alone cannot land a robot hovering just above the threshold). The local target is
the farthest point within `local_target_m` along the A* path that the robot sees along a free
straight line (a target hidden past a wall or a corner rewards driving into the obstacle). Score =
|p_end - target| - clearance_weight * min(ESDF along it, clearance_cap_m) + path_weight *
(distance of p_end from the A* path) + near the goal a speed term that makes it brake; within
`brake_radius_m` of the goal the minimum-effort cubic to the goal at rest (the same one-shot as the
hybrid A*) ends the plan once it is feasible and collision free. Local minima: a chain that runs
all `max_steps` primitives and gains less than `stuck_progress_m` along the A* path cannot follow
it there (typically a passage one cell wide that the primitive lattice cannot line up with); the
A* then avoids `stuck_avoid_m` of its path ahead of the robot for as long as the goal stays the
same, and the chain is rolled out again along the new path (marks that would seal every way are
dropped).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from agrnav.paper import GROUND_Z_M, MAX_ACC_MPS2, MAX_SPEED_MPS, PARENT_HORIZON_M
from agrnav.planning.fan_grid import _densify, _free, _min_clearance, _pool, astar
from agrnav.planning.heuristics import time_effort_heuristic
from agrnav.planning.kinodynamic import Edge, SearchResult, SearchStatus, cubic_coeffs
from agrnav.planning.map_view import PlanningMap
from agrnav.planning.planner import PlannerConfig, PlanResult, PlanStatus, Trajectory, snap_to_free_ground
from agrnav.planning.state import State, goal_point

#: Landing durations, in steps (as the hybrid A*'s landing primitives, agrnav.planning.kinodynamic).
LANDING_MULTIPLES = (1, 2, 3)


def _f(default, help_: str):
    return field(default=default, metadata={"help": help_})


@dataclass(frozen=True)
class FanConfig:
    max_vel_mps: float = _f(MAX_SPEED_MPS, "velocity limit per axis")
    max_acc_mps2: float = _f(MAX_ACC_MPS2, "acceleration limit per axis")
    astar_pool: int = _f(1, "A* runs on the map max-pooled by this factor (1: the map's own cells)")
    astar_margin_cells: int = _f(0, "A* keeps this many (pooled) cells away from the inflated map")
    aerial_cost: float = _f(5.0, "length multiplier of A* moves into cells above the ground layer")
    height_cost: float = _f(1.0, "extra A* cost per metre of height of the cell entered")
    local_target_m: float = _f(5.0, "the local target lies this far ahead along the A* path")
    step_s: float = _f(0.4, "duration of one executed motion primitive")
    clearance_weight: float = _f(0.5, "weight of the clearance bonus in the primitive score")
    clearance_cap_m: float = _f(1.0, "clearance above this earns no more bonus")
    path_weight: float = _f(1.0, "weight of the distance from the A* path in the primitive score")
    brake_radius_m: float = _f(2.0, "within this distance of the goal the score also penalises speed")
    goal_tolerance_m: float = _f(0.3, "the plan ends this close to the goal")
    horizon_m: float = _f(PARENT_HORIZON_M, "the plan ends after this much travel (receding horizon)")
    max_steps: int = _f(60, "most primitives in one plan")
    time_budget_s: float = _f(1.0, "budget of one plan() call")
    verify_step_m: float = _f(0.01, "spacing of the final check of the chained primitives against the inflated map "
                                    "(m); the chain is cut before the first primitive that clips it")
    ground_z_m: float = _f(GROUND_Z_M, "mode rule: z below this is on the ground")
    stuck_progress_m: float = _f(0.5, "a chain of max_steps primitives that gains less than this along the A* path "
                                       "is stuck: the A* then avoids the stretch ahead and is run again (0: off)")
    stuck_avoid_m: float = _f(0.5, "length of the A* path stretch ahead of a stuck chain that the A* avoids")
    reuse_global_path: bool = _f(True, "keep the last A* path while the goal is the same and the path is still free "
                                       "(A* only when it is blocked); False: A* on every plan")


class FanPlanner:
    """Same plan() signature and PlanResult as Planner."""

    def __init__(self, cfg: FanConfig | None = None) -> None:
        self.cfg = cfg or FanConfig()
        levels = np.array([-1.0, -0.5, 0.0, 0.5, 1.0]) * self.cfg.max_acc_mps2
        self._controls = np.array(np.meshgrid(levels, levels, levels, indexing="ij")).reshape(3, -1).T
        self._last_path: tuple[np.ndarray, np.ndarray] | None = None  # (goal, path) of the last A*
        # cells the A* avoids (where the primitives could not follow its path), and their goal
        self._avoid: np.ndarray | None = None
        self._avoid_goal: np.ndarray | None = None

    @property
    def horizon_m(self) -> float:
        """The receding horizon (FanConfig.horizon_m): how far ahead a plan reaches."""
        return float(self.cfg.horizon_m)

    def global_path(self, p0, goal, pmap: PlanningMap, deadline: float | None = None) -> np.ndarray | None:
        """The A* path as world points [M, 3] (cell centres; the ground layer at z = 0), empty when
        there is none, None when the wall clock passed `deadline` (a time.perf_counter() value) first."""
        cfg = self.cfg
        g = pmap.grid
        f = max(1, int(cfg.astar_pool))
        blocked = _pool(pmap.occupied_inflated, f)
        if cfg.astar_margin_cells > 0:
            # A margin so the path climbs before an obstacle, not at its face where no primitive
            # from a driving robot can follow it.
            blocked = ndimage.binary_dilation(blocked, iterations=int(cfg.astar_margin_cells))
        cell = g.voxel_m * f
        k_ground = int(math.floor((0.0 - g.origin_m[2]) / cell))
        to_cell = lambda p: np.clip(np.floor((np.asarray(p) - g.origin) / cell).astype(np.int64), 0,
                                    np.asarray(blocked.shape) - 1)
        s, t = to_cell(p0), to_cell(goal)
        s[2] = max(s[2], k_ground)
        t[2] = max(t[2], k_ground)
        blocked[tuple(s)] = False  # the robot's own and the goal's coarse cells may hold a pooled obstacle
        blocked[tuple(t)] = False
        args = (s, t, float(cfg.aerial_cost), float(cfg.height_cost), float(cell), k_ground, int(blocked.size),
                deadline)
        cells = np.empty((0, 3), dtype=np.int64)
        if self._avoid is not None and self._avoid.shape == pmap.grid.shape:
            # the stretches where the primitives could not follow an earlier path (see plan)
            avoid = _pool(self._avoid, f)
            avoid[tuple(s)] = avoid[tuple(t)] = False
            cells = astar(blocked | avoid, *args)
            if cells is None:
                return None
            if cells.shape[0] == 0:
                self._avoid = None  # they seal every way: forget them rather than give up
        if cells.shape[0] == 0:
            cells = astar(blocked, *args)
        if cells is None:
            return None
        if cells.shape[0] == 0:
            return np.zeros((0, 3))
        pts = g.origin + (cells + 0.5) * cell
        pts[cells[:, 2] == k_ground, 2] = 0.0
        pts[0], pts[-1] = p0, goal
        return pts

    @staticmethod
    def local_target(path: np.ndarray, p: np.ndarray, ahead_m: float, pmap: PlanningMap | None = None,
                     sample_m: float = 0.025) -> np.ndarray:
        """The point ahead_m of path length beyond the path point nearest to p (the end if shorter).

        With `pmap`, the target is pulled back along the path to the farthest point within ahead_m
        that p sees along a free straight segment (the path point nearest p when none does). A
        target hidden behind an obstacle (past a low wall the path climbs over, around a corner)
        makes the distance-to-target score reward driving into the obstacle instead of following
        the path up or around it, and the greedy choice stalls at its face.
        """
        i = int(np.argmin(np.linalg.norm(path - p, axis=1)))
        seg = np.linalg.norm(np.diff(path[i:], axis=0), axis=1)
        acc = np.concatenate([[0.0], np.cumsum(seg)])
        if pmap is None:
            if acc[-1] <= ahead_m:
                return path[-1].copy()
            j = int(np.searchsorted(acc, ahead_m))
            w = (ahead_m - acc[j - 1]) / max(seg[j - 1], 1e-12)
            return path[i + j - 1] + w * (path[i + j] - path[i + j - 1])
        if len(seg) == 0:
            return path[-1].copy()
        # candidate targets every 2 sample_m of path length up to ahead_m, farthest first; each
        # sight line sampled at most sample_m apart, all tested in one call
        s = np.arange(0.0, min(ahead_m, acc[-1]) + 1e-9, 2.0 * sample_m)[::-1]
        j = np.clip(np.searchsorted(acc, s, side="right") - 1, 0, len(seg) - 1)
        w = np.clip((s - acc[j]) / np.maximum(seg[j], 1e-12), 0.0, 1.0)
        cand = path[i + j] + w[:, None] * (path[i + j + 1] - path[i + j])
        n = max(2, int(np.ceil(np.linalg.norm(cand - p, axis=1).max() / sample_m)) + 1)
        lines = p + np.linspace(0.0, 1.0, n)[None, :, None] * (cand - p)[:, None, :]
        seen = pmap.is_free(lines.reshape(-1, 3)).reshape(len(cand), n).all(axis=1)
        return cand[int(np.argmax(seen))].copy() if seen.any() else path[i].copy()

    def _rollout(self, p, v, on_ground, pmap):
        """Candidate primitives from (p, v): list of (Edge, end p, end v, samples [S,3], ground_end)."""
        cfg = self.cfg
        tau = cfg.step_s
        u = self._controls
        if on_ground:
            u = u[u[:, 2] >= 0.0]
        # collision samples at most half a voxel apart at the speed limit (between coarser samples a
        # primitive cut the corner of an inflated obstacle)
        n_s = max(8, int(math.ceil(tau * math.sqrt(3.0) * cfg.max_vel_mps / (0.5 * pmap.grid.voxel_m))))
        s = np.linspace(0.0, tau, n_s + 1)[1:]
        pe = p + v * tau + 0.5 * u * tau * tau
        ve = v + u * tau
        ok = np.all(np.abs(ve) <= cfg.max_vel_mps + 1e-9, axis=1)
        # Standing still from rest is no motion primitive: it would win whenever every move costs a
        # little clearance or path deviation before it gains distance, and being deterministic the
        # greedy chain would then repeat it to the step limit (a plan that ends where it started).
        ok &= ~(np.all(ve == 0.0, axis=1) & np.all(pe == p, axis=1))
        # Ordinary primitives (constant acceleration; on the ground z stays 0) sampled all at once;
        # the few landings (airborne, ending below the mode threshold) one by one.
        idx = np.flatnonzero(ok)
        uu = u[idx].copy()
        ground_end = np.zeros(idx.size, dtype=bool)
        if on_ground:
            ground_end = uu[:, 2] == 0.0
        vv0 = np.broadcast_to(v, uu.shape).copy()
        vv0[ground_end, 2] = 0.0
        uu[ground_end, 2] = 0.0
        landing = ~ground_end & (pe[idx, 2] < cfg.ground_z_m)
        if on_ground:
            idx, uu, vv0, ground_end = idx[~landing], uu[~landing], vv0[~landing], ground_end[~landing]
            landing = np.zeros(idx.size, dtype=bool)
        ss = s[None, :, None]
        pts_all = p + vv0[:, None, :] * ss + 0.5 * uu[:, None, :] * ss * ss  # [K, S, 3], as Edge.sample
        vel_all = vv0[:, None, :] + uu[:, None, :] * ss
        edges = [None] * idx.size
        keep = np.ones(idx.size, dtype=bool)
        for r in np.flatnonzero(landing):
            e = self._landing(p, v, uu[r], n_s, pmap)
            if e is None:
                keep[r] = False
                continue
            pp, vv, _aa = e.sample(s * (e.duration_s / tau))  # S samples for the score; checked densely already
            pts_all[r], vel_all[r], edges[r] = pp, vv, e
        # Keep a way out: the straight braking path from the end state must be free too.
        v_end = vel_all[:, -1, :]
        t_stop = np.abs(v_end).max(axis=1) / cfg.max_acc_mps2
        brake = pts_all[:, -1:, :] + v_end[:, None, :] * (t_stop[:, None] * np.array([0.25, 0.5]))[:, :, None]
        every = np.concatenate([pts_all, brake], axis=1)  # [K, S + 2, 3]
        free = _free(pmap, every.reshape(-1, 3)).reshape(every.shape[:2]).all(axis=1)
        out = []
        for r in np.flatnonzero(keep & free):
            e = edges[r]
            if e is None:
                e = Edge(p.copy(), vv0[r].copy(), uu[r].copy(), tau, 0)
            out.append((e, pts_all[r, -1].copy(), vel_all[r, -1].copy(), pts_all[r], bool(ground_end[r] or landing[r])))
        return out

    def _landing(self, p, v, u, n_s: int, pmap: PlanningMap) -> Edge | None:
        """The landing that holds the horizontal acceleration u[:2]: the vertical Hermite cubic from
        (z, vz) to (0, 0) over the shortest T in LANDING_MULTIPLES x step_s whose vertical
        acceleration stays within the limit, which stays above the floor and within the speed limit,
        and whose samples (n_s per step_s) are free; None when no T is feasible.

        The hybrid A* lands the same way (agrnav.planning.kinodynamic). With T = step_s alone
        a robot hovering at rest just above the mode threshold could not land at all (from rest the
        cubic needs 6 z / T^2 <= a_max, z <= 5 cm at 0.4 s), and neither could it sink: every
        descending primitive ends below the threshold and so is a landing. It then skimmed the
        floor at 0.12 m in flight, or hovered there when a ground-only passage lay ahead, until the
        episode stalled.
        """
        cfg = self.cfg
        z0, w0 = float(p[2]), float(v[2])
        for mult in LANDING_MULTIPLES:
            t = cfg.step_s * mult
            d = -z0 - w0 * t
            c2, c3 = (3.0 * d + w0 * t) / t ** 2, (-w0 * t - 2.0 * d) / t ** 3
            if max(abs(2.0 * c2), abs(2.0 * c2 + 6.0 * c3 * t)) > cfg.max_acc_mps2 + 1e-9:
                continue
            e = Edge(p.copy(), v.copy(), np.array([u[0], u[1], 0.0]), t, 1)
            ss = np.linspace(0.0, t, n_s * mult + 1)[1:]
            pp, vv, _aa = e.sample(ss)
            z = z0 + ss * (w0 + ss * (c2 + ss * c3))  # unclamped (sample clamps at the floor)
            if z.min() < -1e-9 or np.abs(vv).max() > cfg.max_vel_mps + 1e-9 or not _free(pmap, pp).all():
                continue
            return e
        return None

    def _chain(self, p, v, on_ground, goal, path, pmap, t_begin, budget):
        """The greedy chain of primitives along `path` from (p, v).

        Returns (kind, edges, p_end, v_end, message, (dense path, arc lengths, best index)), kind
        "ok", "stuck" (the step limit with less than stuck_progress_m gained along the path) or
        "fail" (message = (status, text): nothing to execute).
        """
        cfg = self.cfg
        g = pmap.grid
        dist = pmap.distance
        origin = g.origin
        edges: list[Edge] = []
        start_p = p.copy()
        status_msg = "step limit"
        dense = _densify(path, 0.1)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        i0 = best = int(np.argmin(np.linalg.norm(dense - p, axis=1)))
        for _step in range(cfg.max_steps):
            shot = self._final_shot(p, v, goal, pmap) if np.linalg.norm(p - goal) < cfg.brake_radius_m else None
            if shot is not None:
                edges.append(shot)
                p, v = goal.copy(), np.zeros(3)
                status_msg = "goal reached"
                break
            if time.perf_counter() - t_begin > budget:
                if not edges:
                    return "fail", edges, p, v, (PlanStatus.TIMEOUT, f"time budget {budget:.4f} s exhausted"), None
                status_msg = "time budget: partial plan"
                break
            target = self.local_target(path, p, cfg.local_target_m, pmap)
            cands = self._rollout(p, v, on_ground, pmap)
            if not cands:
                if not edges:
                    return "fail", edges, p, v, (PlanStatus.NO_PATH, "every motion primitive collides"), None
                status_msg = "stuck: every primitive collides"
                break
            ends = np.array([c[1] for c in cands])
            clear = np.array([_min_clearance(dist, origin, g.voxel_m, np.ascontiguousarray(c[3])).min()
                              for c in cands])
            score = np.linalg.norm(ends - target, axis=1) - cfg.clearance_weight * np.minimum(clear,
                                                                                              cfg.clearance_cap_m)
            # Keep to the A* path: without this the greedy choice heads for a target beyond a wall
            # on the ground and stalls at the wall instead of climbing where the path climbs.
            d_path = np.linalg.norm(ends[:, None, :] - dense[None, :, :], axis=2)
            score = score + cfg.path_weight * np.min(d_path, axis=1)
            dgoal = np.linalg.norm(ends - goal, axis=1)
            near = dgoal < cfg.brake_radius_m
            speeds = np.linalg.norm(np.array([c[2] for c in cands]), axis=1)
            score = score + np.where(near, 0.5 * speeds * (1.0 - dgoal / cfg.brake_radius_m), 0.0)
            k = int(np.argmin(score))
            e, p, v, _pts, on_ground = cands[k]
            best = max(best, int(np.argmin(d_path[k])))
            if on_ground:
                p[2], v[2] = 0.0, 0.0
            edges.append(e)
            if np.linalg.norm(p - goal) <= cfg.goal_tolerance_m:
                status_msg = "goal reached"
                break
            if np.linalg.norm(p - start_p) >= cfg.horizon_m:
                status_msg = "horizon reached"
                break
        stuck = status_msg == "step limit" and arc[best] - arc[i0] < cfg.stuck_progress_m
        return ("stuck" if stuck else "ok"), edges, p, v, status_msg, (dense, arc, best)

    def _verified(self, edges, pmap: PlanningMap) -> int:
        """How many leading primitives of the chain are free at `verify_step_m` spacing (the same
        face tolerance as the chain's own checks): the main planner's final check, so an executed
        trajectory never clips the inflated map between the chain's coarser samples."""
        step = float(self.cfg.verify_step_m)
        for i, e in enumerate(edges):
            n = max(2, int(math.ceil(e.duration_s * math.sqrt(3.0) * self.cfg.max_vel_mps / step)) + 1)
            pts = e.sample(np.linspace(0.0, e.duration_s, n))[0]
            if not _free(pmap, pts).all():
                return i
        return len(edges)

    def _avoid_ahead(self, where, pmap: PlanningMap) -> None:
        """Mark the cells of the A* path from its point `best` (the farthest the chain got) to
        stuck_avoid_m beyond it as cells the A* avoids while the goal stays the same."""
        dense, arc, best = where
        ahead = dense[(arc >= arc[best]) & (arc <= arc[best] + self.cfg.stuck_avoid_m)]
        if self._avoid is None or self._avoid.shape != pmap.grid.shape:
            self._avoid = np.zeros(pmap.grid.shape, dtype=bool)
        ijk = pmap.grid.world_to_index(ahead)
        self._avoid[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True

    def _reusable_path(self, goal, pmap: PlanningMap) -> np.ndarray | None:
        """The last A* path, when it led to this goal and every point along it (5 cm apart) is still free."""
        if not self.cfg.reuse_global_path or self._last_path is None:
            return None
        last_goal, path = self._last_path
        if not np.array_equal(last_goal, goal):
            return None
        return path if pmap.is_free(_densify(path, 0.05)).all() else None

    def _final_shot(self, p, v, goal, pmap) -> Edge | None:
        """The minimum-effort cubic to the goal at rest, at T* x {1, 1.5, 2, 3}, if feasible and free."""
        cfg = self.cfg
        _j, t_opt = time_effort_heuristic(p, v, goal, np.zeros(3), 10.0)
        if t_opt <= 0:
            return None
        for mult in (1.0, 1.5, 2.0, 3.0):
            t = t_opt * mult
            e = Edge(p.copy(), v.copy(), np.zeros(3), t, 2, cubic_coeffs(p, v, goal, np.zeros(3), t))
            pts, vv, aa = e.sample(np.linspace(0.0, t, max(8, int(t / 0.02))))
            if np.abs(vv).max() <= cfg.max_vel_mps + 1e-9 and np.abs(aa).max() <= cfg.max_acc_mps2 + 1e-9 \
                    and pts[:, 2].min() >= -1e-9 and _free(pmap, pts).all():
                return e
        return None

    def plan(self, start: State, goal_m, pmap: PlanningMap, time_budget_s: float | None = None) -> PlanResult:
        t_begin = time.perf_counter()
        cfg = self.cfg
        timings = {"search": 0.0, "optimize": 0.0, "total": 0.0}

        def done(status, traj=None, msg="", snapped=None, nodes=0):
            timings["total"] = time.perf_counter() - t_begin
            return PlanResult(status, traj, timings, msg, snapped, nodes)

        for name in ("max_vel_mps", "max_acc_mps2", "step_s", "local_target_m", "horizon_m", "verify_step_m"):
            val = getattr(cfg, name)
            if not (math.isfinite(val) and val > 0):
                return done(PlanStatus.BAD_INPUT, msg=f"FanConfig.{name}: expected a finite number > 0, found {val!r}")
        if not isinstance(start, State) or not start.is_finite():
            return done(PlanStatus.BAD_INPUT, msg="start: expected a State with finite p, v, a")
        goal = goal_point(goal_m)
        if goal is None:
            return done(PlanStatus.BAD_INPUT, msg=f"goal_m: expected 3 finite numbers, found {goal_m!r}")
        budget = cfg.time_budget_s if time_budget_s is None else float(time_budget_s)
        if not (budget > 0):
            return done(PlanStatus.TIMEOUT, msg=f"time budget {budget} s leaves no time to plan")
        goal = goal.copy()
        if goal[2] < cfg.ground_z_m:
            goal[2] = 0.0
        p = np.array(start.p_m)
        v = np.clip(start.v_mps, -cfg.max_vel_mps, cfg.max_vel_mps)
        on_ground = p[2] < cfg.ground_z_m and abs(v[2]) < 1e-3
        if on_ground:
            p[2], v[2] = 0.0, 0.0
        g = pmap.grid
        for name, q in (("start", p), ("goal", goal)):
            if not (g.contains_point(q) and q[2] >= 0.0):
                return done(PlanStatus.OUT_OF_BOUNDS, msg=f"{name} {q.tolist()} outside the map")
        if not _free(pmap, p):  # a start on the face of a free cell is free (see _free)
            return done(PlanStatus.START_OCCUPIED, msg=f"start {p.tolist()} is inside the inflated map")
        snapped = None
        if not pmap.is_free(goal):
            snapped = snap_to_free_ground(pmap, goal, PlannerConfig().goal_snap_radius_m)
            if snapped is None:
                return done(PlanStatus.GOAL_OCCUPIED, msg=f"goal {goal.tolist()} is inside the inflated map")
            goal = snapped
        if np.linalg.norm(goal - p) < cfg.goal_tolerance_m and np.linalg.norm(v) < 1e-6:
            still = Edge(p.copy(), np.zeros(3), np.zeros(3), cfg.step_s, 0)
            res = SearchResult(SearchStatus.REACHED_GOAL, (still,), 0.0, 0, 0, 0.0, (p.copy(), np.zeros(3)))
            return done(PlanStatus.OK, Trajectory(pieces=res), "within the goal tolerance: stay", snapped)
        if self._avoid_goal is None or not np.array_equal(self._avoid_goal, goal):
            self._avoid, self._avoid_goal = None, goal.copy()
        path = self._reusable_path(goal, pmap)
        if path is None:
            path = self.global_path(p, goal, pmap, deadline=t_begin + budget)
            if path is None:
                return done(PlanStatus.TIMEOUT, msg=f"time budget {budget:.4f} s exhausted in the grid A*",
                            snapped=snapped)
            self._last_path = (goal.copy(), path) if path.shape[0] else None
        timings["search"] = time.perf_counter() - t_begin
        if path.shape[0] == 0:
            return done(PlanStatus.NO_PATH, msg="grid A*: the goal is not connected to the start", snapped=snapped)
        chain = self._chain(p, v, on_ground, goal, path, pmap, t_begin, budget)
        rerouted = False
        if chain[0] == "stuck" and self.cfg.stuck_progress_m > 0:
            # A local minimum of the greedy choice: in max_steps primitives the robot gained less
            # than stuck_progress_m along the A* path (a passage one cell wide that the primitive
            # lattice cannot enter, a target it cannot approach). The A* path is not followable
            # there, so the A* avoids that stretch from now on (for this goal) and the chain is
            # rolled out again along the new path: the hierarchical planner's own recovery.
            self._avoid_ahead(chain[5], pmap)
            new = self.global_path(p, goal, pmap, deadline=t_begin + budget)
            if new is not None and new.shape[0]:
                self._last_path = (goal.copy(), new)
                path = new
                chain = self._chain(p, v, on_ground, goal, path, pmap, t_begin, budget)
                rerouted = True
        kind, edges, p, v, status_msg = chain[:5]
        if kind == "fail":
            return done(status_msg[0], msg=status_msg[1], snapped=snapped)
        n_ok = self._verified(edges, pmap)
        if n_ok == 0:
            return done(PlanStatus.NO_PATH, msg="fan: the first primitive clips the inflated map between its samples",
                        snapped=snapped)
        if n_ok < len(edges):
            edges = edges[:n_ok]
            pe, ve, _ = edges[-1].sample(np.array([edges[-1].duration_s]))
            p, v = pe[0], ve[0]
            status_msg += f" (cut after {n_ok} primitives: the next clips the inflated map between its samples)"
        res = SearchResult(SearchStatus.REACHED_GOAL, tuple(edges), 0.0, len(edges), len(edges),
                           time.perf_counter() - t_begin, (p.copy(), v.copy()))
        note = " (A* re-routed past a stretch the primitives could not follow)" if rerouted else ""
        return done(PlanStatus.OK, Trajectory(pieces=res), f"fan: {status_msg}{note}", snapped, len(edges))
