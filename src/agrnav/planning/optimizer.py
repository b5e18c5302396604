"""B-spline trajectory optimisation (the planner's back end) and knot-span stretching.

Cost of the control points Q_0 .. Q_{N-1} (Fast-Planner, Zhou et al. RA-L 2019, section IV-B;
TABV; AGRNav adds the ground curvature term; weights from docs/facts.md section 4):

    J = ls * sum_i |Q_i+3 - 3 Q_i+2 + 3 Q_i+1 - Q_i|^2                 (smoothness: jerk of the control polygon)
      + lc * sum_i (d(Q_i) - d0)^2            for d(Q_i) < d0           (collision: ESDF distance, d0 = 0.4 m)
      + lf * sum_i,axis (V^2 - vmax_i^2)^2    for V^2 > vmax_i^2        (V = (Q_i+1 - Q_i) / dt)
           + sum_i,axis (A^2 - amax^2)^2      for A^2 > amax^2          (A = (Q_i+2 - 2 Q_i+1 + Q_i) / dt^2)
      + le * |p(T) - p_goal|^2,  p(T) = (Q_N-3 + 4 Q_N-2 + Q_N-1) / 6   (endpoint, when the end is free)
      + lk * sum_i (k_i - kmax)^2             for k_i > kmax, on ground control points
                                               (kmax = 0.5 1/m, lk = 0.005)

The feasibility term is the parents' squared excess of the squared speed per axis. Curvature k_i is
the Menger curvature of three consecutive ground control points in x-y (the inverse radius of the
circle through them), k = 2 |a x b| / (|a| |b| |a + b|) with a = Q_i - Q_i-1, b = Q_i+1 - Q_i. Its
gradient (derived here, checked against finite differences; the parent's curvature gradient
points uphill, docs/facts.md section 4) is, with s = sign(a x b) and N = |a||b||c|, c = a + b:

    dk/da = 2 s (b_y, -b_x) / N - k (a / |a|^2 + c / |c|^2)
    dk/db = 2 s (-a_y, a_x) / N - k (b / |b|^2 + c / |c|^2)
    dk/dQ_i-1 = -dk/da,  dk/dQ_i = dk/da - dk/db,  dk/dQ_i+1 = dk/db.

The first three control points (the start position, velocity and acceleration) are fixed; so are
the last three when the path ends at the goal at rest (then the endpoint term is zero). Ground
control points (|z| <= 0.01 m in the initial fit) are bounded to z in [-0.01, 0.01] and snapped to
z = 0 afterwards, so a ground segment lies exactly on the floor. Solver: NLopt LD_LBFGS with an
evaluation budget (300) and a time budget (5 ms); cost and gradient in numba.

Knot-span stretching (Fast-Planner's time adjustment): with r = max(max |V| / vmax, sqrt(max |A| /
amax)) over the control points, the span is stretched by min(r, 1.1) up to three times; if the
limits still fail, one last stretch by the full r makes them hold (uniform time scaling divides V
by r and A by r^2, and the convex hull bounds the curve by its control points). Either way the
result meets the limits; `stretch_iterations` reports how many stretches were applied.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import nlopt
import numba
import numpy as np

from agrnav.mapping.esdf import trilinear
from agrnav.paper import MAX_ACC_MPS2, MAX_SPEED_MPS
from agrnav.planning.bspline import UniformBspline


def _f(default, help_: str):
    return field(default=default, metadata={"help": help_})


#: Time kept back from NLopt's share of the budget for the final cost and the knot stretching.
POST_RESERVE_S = 0.0008


@dataclass(frozen=True)
class OptimizerConfig:
    lambda_smooth: float = _f(10.0, "weight of the control-polygon jerk")
    lambda_collision: float = _f(5.0, "weight of (d - d0)^2 where the ESDF d < d0")
    lambda_feasibility: float = _f(1e-5, "weight of the squared excess of v^2, a^2 per axis")
    lambda_endpoint: float = _f(0.01, "weight of the squared end-position error (free end only)")
    lambda_curvature: float = _f(0.005, "weight of (k - kmax)^2 on ground control points")
    clearance_m: float = _f(0.4, "d0: the collision cost is active below this ESDF distance")
    max_curvature_1pm: float = _f(0.5, "kmax of the ground (car-like) mode")
    max_vel_mps: float = _f(MAX_SPEED_MPS, "velocity limit per axis")
    max_acc_mps2: float = _f(MAX_ACC_MPS2, "acceleration limit per axis")
    ground_z_bound_m: float = _f(0.01, "control points with |z| <= this in the fit are ground points and keep it")
    max_evaluations: int = _f(300, "NLopt evaluation budget")
    time_budget_s: float = _f(0.005, "time budget of the whole optimisation, set-up and knot stretching included "
                                     "(0 = none)")
    max_stretch_ratio: float = _f(1.1, "largest knot-span stretch per iteration")
    max_stretch_iterations: int = _f(3, "stretches of at most max_stretch_ratio before the exact one")


# ----- cost and gradient (numba) -------------------------------------------------------------------

@numba.njit(cache=True)
def _curvature_grad(a0, a1, b0, b1):
    """Menger curvature k of the polygon corner with edges a, b (x-y) and dk/da, dk/db; k = -1 if degenerate."""
    c0 = a0 + b0
    c1 = a1 + b1
    la = math.sqrt(a0 * a0 + a1 * a1)
    lb = math.sqrt(b0 * b0 + b1 * b1)
    lc = math.sqrt(c0 * c0 + c1 * c1)
    if la < 1e-6 or lb < 1e-6 or lc < 1e-6:
        return -1.0, 0.0, 0.0, 0.0, 0.0
    cr = a0 * b1 - a1 * b0
    s = 1.0 if cr >= 0 else -1.0
    n = la * lb * lc
    k = 2.0 * abs(cr) / n
    da0 = 2.0 * s * b1 / n - k * (a0 / (la * la) + c0 / (lc * lc))
    da1 = -2.0 * s * b0 / n - k * (a1 / (la * la) + c1 / (lc * lc))
    db0 = -2.0 * s * a1 / n - k * (b0 / (lb * lb) + c0 / (lc * lc))
    db1 = 2.0 * s * a0 / n - k * (b1 / (lb * lb) + c1 / (lc * lc))
    return k, da0, da1, db0, db1


@numba.njit(cache=True)
def cost_terms(q, dt, dist, origin, voxel, vmax_seg, amax, d0, kmax, ground, end_target, use_end, grads):
    """Per-term costs [5] (smooth, collision, feasibility, endpoint, curvature) and gradients.

    q float [N, 3]; vmax_seg [N-1] the velocity limit of each velocity control point; ground bool [N];
    grads float [5, N, 3] is overwritten with each term's gradient (unweighted).
    """
    n = q.shape[0]
    costs = np.zeros(5)
    grads[:] = 0.0
    # smoothness
    for i in range(n - 3):
        for k in range(3):
            j = q[i + 3, k] - 3.0 * q[i + 2, k] + 3.0 * q[i + 1, k] - q[i, k]
            costs[0] += j * j
            grads[0, i + 3, k] += 2.0 * j
            grads[0, i + 2, k] -= 6.0 * j
            grads[0, i + 1, k] += 6.0 * j
            grads[0, i, k] -= 2.0 * j
    # collision
    for i in range(n):
        d, gx, gy, gz = trilinear(dist, origin, voxel, q[i])
        if d < d0:
            e = d - d0
            costs[1] += e * e
            grads[1, i, 0] += 2.0 * e * gx
            grads[1, i, 1] += 2.0 * e * gy
            grads[1, i, 2] += 2.0 * e * gz
    # feasibility
    inv_dt = 1.0 / dt
    inv_dt2 = inv_dt * inv_dt
    for i in range(n - 1):
        vm2 = vmax_seg[i] * vmax_seg[i]
        for k in range(3):
            v = (q[i + 1, k] - q[i, k]) * inv_dt
            ex = v * v - vm2
            if ex > 0.0:
                costs[2] += ex * ex
                g = 2.0 * ex * 2.0 * v * inv_dt
                grads[2, i + 1, k] += g
                grads[2, i, k] -= g
    am2 = amax * amax
    for i in range(n - 2):
        for k in range(3):
            a = (q[i + 2, k] - 2.0 * q[i + 1, k] + q[i, k]) * inv_dt2
            ex = a * a - am2
            if ex > 0.0:
                costs[2] += ex * ex
                g = 2.0 * ex * 2.0 * a * inv_dt2
                grads[2, i + 2, k] += g
                grads[2, i + 1, k] -= 2.0 * g
                grads[2, i, k] += g
    # endpoint
    if use_end:
        for k in range(3):
            e = (q[n - 3, k] + 4.0 * q[n - 2, k] + q[n - 1, k]) / 6.0 - end_target[k]
            costs[3] += e * e
            grads[3, n - 3, k] += 2.0 * e / 6.0
            grads[3, n - 2, k] += 2.0 * e * 4.0 / 6.0
            grads[3, n - 1, k] += 2.0 * e / 6.0
    # curvature of ground corners
    for i in range(1, n - 1):
        if not (ground[i - 1] and ground[i] and ground[i + 1]):
            continue
        kk, da0, da1, db0, db1 = _curvature_grad(q[i, 0] - q[i - 1, 0], q[i, 1] - q[i - 1, 1],
                                                 q[i + 1, 0] - q[i, 0], q[i + 1, 1] - q[i, 1])
        if kk > kmax:
            e = kk - kmax
            costs[4] += e * e
            g = 2.0 * e
            grads[4, i - 1, 0] -= g * da0
            grads[4, i - 1, 1] -= g * da1
            grads[4, i, 0] += g * (da0 - db0)
            grads[4, i, 1] += g * (da1 - db1)
            grads[4, i + 1, 0] += g * db0
            grads[4, i + 1, 1] += g * db1
    return costs


def menger_curvature(points_xy: np.ndarray) -> np.ndarray:
    """Curvature [M-2] at the interior points of a 2-D polygon [M, 2] (0 where degenerate)."""
    p = np.asarray(points_xy, dtype=float)
    out = np.zeros(max(p.shape[0] - 2, 0))
    for i in range(1, p.shape[0] - 1):
        a = p[i] - p[i - 1]
        b = p[i + 1] - p[i]
        out[i - 1] = max(0.0, _curvature_grad(a[0], a[1], b[0], b[1])[0])
    return out


# ----- the optimiser --------------------------------------------------------------------------------

@dataclass(frozen=True)
class OptimizeResult:
    spline: UniformBspline
    ground: np.ndarray           # bool [N]: ground control points (z snapped to 0)
    cost_before: float
    cost_after: float
    evaluations: int
    nlopt_code: int
    stretch_iterations: int
    time_s: float


def _limits_ratio(spline: UniformBspline, vmax_seg: np.ndarray, amax: float) -> float:
    v = np.abs(spline.velocity_control_points()).max(axis=1)
    a = np.abs(spline.acceleration_control_points()).max() if spline.control_points.shape[0] > 2 else 0.0
    return float(max((v / vmax_seg).max(initial=0.0), math.sqrt(a / amax)))


def stretch_knots(spline: UniformBspline, vmax_seg: np.ndarray, amax: float,
                  max_ratio: float = 1.1, max_iterations: int = 3) -> tuple[UniformBspline, int]:
    """Stretch the knot span until the velocity / acceleration control points meet the limits (module doc)."""
    iters = 0
    for _ in range(max_iterations):
        r = _limits_ratio(spline, vmax_seg, amax)
        if r <= 1.0 + 1e-9:
            return spline, iters
        spline = spline.with_dt(spline.dt_s * min(r, max_ratio))
        iters += 1
    r = _limits_ratio(spline, vmax_seg, amax)
    if r > 1.0 + 1e-9:
        spline = spline.with_dt(spline.dt_s * r * (1.0 + 1e-9))
        iters += 1
    return spline, iters


@numba.njit(cache=True)
def _weighted_cost(x, idx, q, dt, dist, origin, voxel, vmax_seg, amax, d0, kmax, ground, end_target, use_end,
                   weights, grads, grad_out):
    """NLopt's objective in one compiled call: put the free variables x into q[idx], evaluate every
    term, return the weighted cost and write its gradient over the free points into grad_out."""
    m = idx.size
    for r in range(m):
        for k in range(3):
            q[idx[r], k] = x[3 * r + k]
    c = cost_terms(q, dt, dist, origin, voxel, vmax_seg, amax, d0, kmax, ground, end_target, use_end, grads)
    total = 0.0
    for t in range(5):
        total += weights[t] * c[t]
    if grad_out.size > 0:
        for r in range(m):
            for k in range(3):
                g = 0.0
                for t in range(5):
                    g += weights[t] * grads[t, idx[r], k]
                grad_out[3 * r + k] = g
    return total


def optimize(spline: UniformBspline, distance: np.ndarray, origin_m, voxel_m: float,
             cfg: OptimizerConfig = OptimizerConfig(), fix_end: bool = True, end_target_m=None,
             vmax_seg: np.ndarray | None = None, z_max_m: float = math.inf) -> OptimizeResult:
    """Optimise the control points of `spline` against the ESDF `distance` (float [X,Y,Z] at voxel centres).

    `vmax_seg` [N-1]: per velocity control point limit (semantic ground speed); default cfg.max_vel_mps.
    The result meets the velocity and acceleration limits (after stretching).
    """
    t0 = time.perf_counter()
    q0 = np.array(spline.control_points, dtype=float)
    n = q0.shape[0]
    dt = spline.dt_s
    dist = np.ascontiguousarray(distance, dtype=np.float32)
    origin = np.asarray(origin_m, dtype=float).reshape(3)
    # Ground points are those the fitted path puts on the floor (|z| within the bound), not every
    # point below the mode threshold: a take-off's first air points must stay free to rise.
    ground = np.abs(q0[:, 2]) <= cfg.ground_z_bound_m
    vm = np.full(n - 1, cfg.max_vel_mps) if vmax_seg is None else np.asarray(vmax_seg, dtype=float).reshape(n - 1)
    end_t = q0[-2] if end_target_m is None else np.asarray(end_target_m, dtype=float).reshape(3)
    free = np.ones(n, dtype=bool)
    free[:3] = False
    if fix_end:
        free[-3:] = False
    weights = np.array([cfg.lambda_smooth, cfg.lambda_collision, cfg.lambda_feasibility,
                        cfg.lambda_endpoint if not fix_end else 0.0, cfg.lambda_curvature])
    grads = np.zeros((5, n, 3))
    q = q0.copy()
    q[ground, 2] = 0.0
    idx = np.flatnonzero(free)
    counter = [0]
    best = [math.inf, None]

    def total(qq):
        c = cost_terms(qq, dt, dist, origin, float(voxel_m), vm, cfg.max_acc_mps2, cfg.clearance_m,
                       cfg.max_curvature_1pm, ground, end_t, not fix_end, grads)
        # Summed term by term in a fixed order, not by a BLAS dot: the same bits on every CPU.
        cost, grad = 0.0, np.zeros_like(grads[0])
        for w_i, c_i, g_i in zip(weights, c, grads):
            cost += float(w_i) * float(c_i)
            grad += w_i * g_i
        return cost, grad

    cost_before = total(q)[0]
    if idx.size == 0:
        final = UniformBspline(q, dt)
        final, iters = stretch_knots(final, vm, cfg.max_acc_mps2, cfg.max_stretch_ratio, cfg.max_stretch_iterations)
        return OptimizeResult(final, ground, cost_before, cost_before, 0, 0, iters, time.perf_counter() - t0)

    vox = float(voxel_m)
    use_end = not fix_end

    def fun(x, grad):
        counter[0] += 1
        c = _weighted_cost(x, idx, q, dt, dist, origin, vox, vm, cfg.max_acc_mps2, cfg.clearance_m,
                           cfg.max_curvature_1pm, ground, end_t, use_end, weights, grads, grad)
        if c < best[0]:
            best[0], best[1] = c, x.copy()
        return c

    lo = np.full((idx.size, 3), -np.inf)
    hi = np.full((idx.size, 3), np.inf)
    lo[:, 2] = -cfg.ground_z_bound_m
    hi[:, 2] = z_max_m
    g_free = ground[idx]
    hi[g_free, 2] = cfg.ground_z_bound_m
    opt = nlopt.opt(nlopt.LD_LBFGS, idx.size * 3)
    opt.set_min_objective(fun)
    opt.set_lower_bounds(lo.reshape(-1))
    opt.set_upper_bounds(hi.reshape(-1))
    opt.set_maxeval(int(cfg.max_evaluations))
    if cfg.time_budget_s > 0:
        # The budget covers the whole call: NLopt gets what the set-up left, less the time the final
        # cost and the knot stretching take after it (POST_RESERVE_S, docs/decisions.md).
        left = cfg.time_budget_s - (time.perf_counter() - t0) - POST_RESERVE_S
        opt.set_maxtime(max(left, 0.1 * cfg.time_budget_s))
    opt.set_ftol_rel(1e-6)
    x0 = np.clip(q[idx].reshape(-1), lo.reshape(-1), hi.reshape(-1))
    try:
        opt.optimize(x0)
        code = int(opt.last_optimize_result())
    except Exception:  # noqa: BLE001 - any NLopt failure (round-off, "generic failure") keeps the best point
        # LBFGS gives up on round-off or a line-search failure near a minimum; the best point
        # evaluated so far is still an improvement (or x0), so the back end goes on with it.
        code = -1
    best_x = x0 if best[1] is None else best[1]
    q[idx] = np.asarray(best_x).reshape(-1, 3)
    q[ground, 2] = 0.0
    cost_after = total(q)[0]
    if not np.isfinite(cost_after) or cost_after > cost_before:
        q = q0.copy()
        q[ground, 2] = 0.0
        cost_after = cost_before
    final, iters = stretch_knots(UniformBspline(q, dt), vm, cfg.max_acc_mps2, cfg.max_stretch_ratio,
                                 cfg.max_stretch_iterations)
    return OptimizeResult(final, ground, cost_before, cost_after, counter[0], code, iters, time.perf_counter() - t0)
