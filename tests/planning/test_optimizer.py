"""Optimiser: every cost term's analytic gradient against central finite differences, the curvature
formula against circles, the optimiser lowering the cost and clearing obstacles, stretching meeting limits."""

import time

import numpy as np
import pytest
from crafted_maps import ROOM, empty_room

from agrnav.mapping.esdf import EsdfMap
from agrnav.planning.bspline import UniformBspline, fit_bspline
from agrnav.planning.optimizer import OptimizerConfig, cost_terms, menger_curvature, optimize, stretch_knots

TERMS = ["smooth", "collision", "feasibility", "endpoint", "curvature"]


def _field():
    occ = empty_room()
    occ[40:46, 97:103, :10] = True  # a pillar at x ~ -5.7, y ~ 0
    return EsdfMap(ROOM, occ, 2.0).distance


def _eval(q, dist, ground, vmax=1.0, amax=1.0, kmax=0.5, dt=0.2):
    grads = np.zeros((5,) + q.shape)
    c = cost_terms(q, dt, dist, ROOM.origin, 0.1, np.full(q.shape[0] - 1, vmax), amax, 0.4, kmax, ground,
                   np.array([-3.0, 0.5, 0.0]), True, grads)
    return c, grads


@pytest.mark.parametrize("term", range(5))
@pytest.mark.parametrize("seed", range(4))
def test_each_gradient_matches_finite_differences(term, seed):
    rng = np.random.default_rng(seed)
    n = 12
    # A wiggly path past the pillar, on the ground for the first half (so curvature is active).
    x = np.linspace(-7.0, -4.0, n)
    q = np.stack([x, rng.normal(0, 0.35, n), np.where(np.arange(n) < 7, 0.0, rng.uniform(0.3, 0.8, n))], axis=1)
    ground = q[:, 2] < 0.1
    dist = _field()
    c, g = _eval(q, dist, ground)
    assert c[term] > 0, f"{TERMS[term]} inactive in this configuration"
    h = 1e-6
    fd = np.zeros_like(q)
    for i in range(n):
        for k in range(3):
            qp, qm = q.copy(), q.copy()
            qp[i, k] += h
            qm[i, k] -= h
            fd[i, k] = (_eval(qp, dist, ground)[0][term] - _eval(qm, dist, ground)[0][term]) / (2 * h)
    assert np.allclose(g[term], fd, rtol=1e-4, atol=1e-5 * (1 + np.abs(fd).max())), TERMS[term]


def test_curvature_gradient_points_downhill():
    """A small step against the gradient lowers the curvature cost (the parent's sign error would raise it)."""
    t = np.linspace(0, np.pi / 2, 8)
    q = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=1)  # radius 1 m arc: k = 1 > 0.5
    ground = np.ones(8, dtype=bool)
    dist = np.full((4, 4, 4), 5.0, dtype=np.float32)
    grads = np.zeros((5, 8, 3))
    c0 = cost_terms(q, 0.2, dist, np.zeros(3), 1.0, np.full(7, 100.0), 100.0, 0.4, 0.5, ground, np.zeros(3),
                    False, grads)[4]
    q2 = q - 1e-5 * grads[4]
    c1 = cost_terms(q2, 0.2, dist, np.zeros(3), 1.0, np.full(7, 100.0), 100.0, 0.4, 0.5, ground, np.zeros(3),
                    False, grads)[4]
    assert c0 > 0 and c1 < c0


def test_menger_curvature_of_points_on_circles():
    for r in (0.5, 2.0, 7.0):
        t = np.linspace(0, 1.5, 6)
        pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
        assert np.allclose(menger_curvature(pts), 1.0 / r)
    assert np.allclose(menger_curvature(np.array([[0, 0], [1, 0], [2, 0], [2, 0]])), 0.0)


def _straight_through_pillar():
    t = np.linspace(0.0, 4.0, 41)
    x = -8.0 + 0.75 * t
    p = np.stack([x, np.full_like(t, 0.05), np.zeros_like(t)], axis=1)
    v = np.array([0.75, 0, 0])
    return fit_bspline(t, p, 0.2, start_vel=v, end_vel=v)


def test_optimiser_lowers_the_cost_and_clears_the_pillar():
    s = _straight_through_pillar()
    dist = _field()
    res = optimize(s, dist, ROOM.origin, 0.1, OptimizerConfig(time_budget_s=0.0), fix_end=True)
    assert res.cost_after < res.cost_before
    assert 0 < res.evaluations <= 300
    pts = res.spline.control_points
    d = EsdfMap(ROOM, dist < 0, 2.0).query(pts)[0]
    d_before = EsdfMap(ROOM, dist < 0, 2.0).query(s.control_points)[0]
    assert d.min() > d_before.min() + 0.1
    # ground control points stay exactly on the floor; the start state is kept
    assert np.all(pts[res.ground, 2] == 0.0)
    assert np.allclose(pts[:3], np.where(res.ground[:3, None], [1, 1, 0], 1) * s.control_points[:3])


def test_stretching_meets_the_limits():
    rng = np.random.default_rng(0)
    s = UniformBspline(np.cumsum(rng.normal(0, 1.0, (15, 3)), axis=0), 0.2)
    vm = np.full(14, 2.5)
    out, iters = stretch_knots(s, vm, 2.0)
    assert iters >= 1
    assert np.abs(out.velocity_control_points()).max() <= 2.5 + 1e-9
    assert np.abs(out.acceleration_control_points()).max() <= 2.0 + 1e-9
    t = np.linspace(0, out.duration_s, 400)
    assert np.abs(out.evaluate(t, 1)).max() <= 2.5 + 1e-9
    same, zero = stretch_knots(out, vm, 2.0)
    assert zero == 0 and same.dt_s == out.dt_s


# ----- cost values (not only their gradients) against hand computation and an independent oracle ------------

def _costs(q, dt=0.5, dist=None, voxel=0.5, vmax=3.0, amax=3.0, d0=0.4, kmax=0.5, ground=None, end_target=(0, 0, 0),
           use_end=False):
    """cost_terms with a field whose min corner is the origin (a constant 5 m when none is given)."""
    n = q.shape[0]
    origin = np.zeros(3)
    dist = np.full((4, 4, 4), 5.0, dtype=np.float32) if dist is None else dist
    ground = np.zeros(n, dtype=bool) if ground is None else ground
    vm = np.full(n - 1, vmax) if np.isscalar(vmax) else np.asarray(vmax, dtype=float)
    grads = np.zeros((5, n, 3))
    c = cost_terms(np.asarray(q, dtype=float), dt, dist, origin, voxel, vm, amax, d0, kmax, ground,
                   np.asarray(end_target, dtype=float), use_end, grads)
    return c, grads


def _line(xs):
    return np.stack([np.asarray(xs, dtype=float), np.zeros(len(xs)), np.zeros(len(xs))], axis=1)


def test_smoothness_feasibility_and_endpoint_values_by_hand():
    # x = 0 0 0 1 3 7, dt = 0.5: third differences 1 0 1 -> jerk cost 2;
    # V = diff / dt = 0 0 2 4 8 against vmax 3: (16 - 9)^2 + (64 - 9)^2 = 3074;
    # A = diff2 / dt^2 = 0 4 4 8 against amax 3: 2 (16 - 9)^2 + (64 - 9)^2 = 3123;
    # p(T) = (1 + 4 * 3 + 7) / 6 = 10/3 against 6: (8/3)^2.
    q = _line([0, 0, 0, 1, 3, 7])
    c, _ = _costs(q, end_target=[6.0, 0.0, 0.0], use_end=True)
    assert c.tolist() == pytest.approx([2.0, 0.0, 3074.0 + 3123.0, 64.0 / 9.0, 0.0], rel=1e-12)
    # without the end term the endpoint cost is 0, whatever the target
    assert _costs(q, end_target=[6.0, 0.0, 0.0], use_end=False)[0][3] == 0.0


def test_velocity_and_acceleration_penalties_separately_by_hand():
    # One velocity control point over the limit (V = 4 against vmax 3.5 per segment, others far under),
    # acceleration under a generous amax: (16 - 12.25)^2 = 14.0625.
    q = _line([0, 0.5, 1.0, 3.0, 3.5, 4.0])
    c, _ = _costs(q, vmax=[3.5, 3.5, 3.5, 3.5, 3.5], amax=100.0)
    assert c[2] == pytest.approx((16.0 - 12.25) ** 2, rel=1e-12)
    # The per-segment limit is used: raising only segment 2's limit to 5 m/s clears the penalty.
    c, _ = _costs(q, vmax=[3.5, 3.5, 5.0, 3.5, 3.5], amax=100.0)
    assert c[2] == 0.0
    # Acceleration alone (V limit generous): A = diff2 / dt^2 = 0 6 -6 0 m/s^2, amax 5: 2 (36 - 25)^2.
    c, _ = _costs(q, vmax=100.0, amax=5.0)
    assert c[2] == pytest.approx(2 * (36.0 - 25.0) ** 2, rel=1e-12)
    # An excess below 1 (m/s)^2 still counts: V = 4 against vmax sqrt(15.5) gives (0.5)^2.
    c, _ = _costs(q, vmax=np.sqrt(15.5), amax=100.0)
    assert c[2] == pytest.approx(0.25, rel=1e-9)
    # and likewise for the acceleration: A = +-6 against amax sqrt(35.5) gives 2 (0.5)^2.
    c, _ = _costs(q, vmax=100.0, amax=np.sqrt(35.5))
    assert c[2] == pytest.approx(0.5, rel=1e-9)


def test_curvature_penalty_of_a_ground_polygon_by_hand():
    # Unit steps (1,0), (0,1), (-1,0), (0,1): three right-angle corners (two left turns, one right turn),
    # each of Menger curvature 2 |a x b| / (|a| |b| |a + b|) = sqrt(2).
    q = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 2, 0]], dtype=float)
    ground = np.ones(5, dtype=bool)
    c, g = _costs(q, vmax=100.0, amax=100.0, ground=ground, kmax=0.5)
    assert c[4] == pytest.approx(3 * (np.sqrt(2) - 0.5) ** 2, rel=1e-12)
    assert c[0] > 0 and c[1] == 0 and c[2] == 0
    # Below kmax there is no penalty; an air point breaks the corners it belongs to.
    assert _costs(q, vmax=100.0, amax=100.0, ground=ground, kmax=1.5)[0][4] == 0.0
    air = ground.copy()
    air[2] = False  # corners at points 1, 2 and 3 all use point 2
    assert _costs(q, vmax=100.0, amax=100.0, ground=air, kmax=0.5)[0][4] == 0.0
    # Curvature acts in x-y only: the gradient has no z component.
    assert np.all(g[4][:, 2] == 0.0)


def test_curvature_gradient_of_left_and_right_turns_matches_finite_differences():
    """One left and one right turn on their own: the sign s of a x b enters the gradient."""
    for turn in (1.0, -1.0):
        q = np.array([[0, 0, 0], [1, 0, 0], [1.6, 0.8 * turn, 0]], dtype=float)
        ground = np.ones(3, dtype=bool)
        c, g = _costs(q, vmax=100.0, amax=100.0, ground=ground, kmax=0.1)
        assert c[4] > 0
        fd = np.zeros_like(q)
        h = 1e-6
        for i in range(3):
            for k in range(2):
                qp, qm = q.copy(), q.copy()
                qp[i, k] += h
                qm[i, k] -= h
                fd[i, k] = (_costs(qp, vmax=100.0, amax=100.0, ground=ground, kmax=0.1)[0][4]
                            - _costs(qm, vmax=100.0, amax=100.0, ground=ground, kmax=0.1)[0][4]) / (2 * h)
        assert np.allclose(g[4], fd, rtol=1e-5, atol=1e-7), turn


def _linear_field(coef, const, shape=(12, 12, 8), voxel=0.5):
    """A distance field linear in x, y, z on the voxel centres (origin 0): trilinear reads it exactly."""
    c = (np.indices(shape).transpose(1, 2, 3, 0) + 0.5) * voxel
    return (c @ np.asarray(coef, dtype=float) + const).astype(np.float32)


def test_collision_penalty_and_its_gradient_in_a_linear_field():
    coef = np.array([0.1, -0.05, 0.08])
    dist = _linear_field(coef, 0.2)
    rng = np.random.default_rng(5)
    q = np.stack([rng.uniform(1, 4, 10), rng.uniform(1, 4, 10), rng.uniform(0.5, 1.5, 10)], axis=1)
    c, g = _costs(q, dist=dist, vmax=100.0, amax=100.0, d0=0.4)
    d = q @ coef + 0.2
    near = d < 0.4
    assert 0 < near.sum() < 10  # some points inside the clearance, some outside
    assert c[1] == pytest.approx(np.sum((d[near] - 0.4) ** 2), rel=1e-5)
    expect = np.where(near[:, None], 2.0 * (d - 0.4)[:, None] * coef[None, :], 0.0)
    assert np.allclose(g[1], expect, rtol=1e-4, atol=1e-7)  # every axis, z included


def _oracle(q, dt, dfun, vmax, amax, d0, kmax, ground, end_target, use_end):
    """The module doc's cost written independently (array differences, curvature as 4 area / (a b c))."""
    jerk = np.diff(q, 3, axis=0)
    d = dfun(q)
    v = np.diff(q, axis=0) / dt
    a = np.diff(q, 2, axis=0) / dt ** 2
    ev = v ** 2 - np.asarray(vmax)[:, None] ** 2
    ea = a ** 2 - amax ** 2
    end = (q[-3] + 4 * q[-2] + q[-1]) / 6 - end_target
    curv = 0.0
    for i in range(1, q.shape[0] - 1):
        if ground[i - 1] and ground[i] and ground[i + 1]:
            p0, p1, p2 = q[i - 1, :2], q[i, :2], q[i + 1, :2]
            u, w = p1 - p0, p2 - p0
            area2 = abs(u[0] * w[1] - u[1] * w[0])
            k = 2 * area2 / (np.linalg.norm(p1 - p0) * np.linalg.norm(p2 - p1) * np.linalg.norm(p2 - p0))
            curv += (k - kmax) ** 2 if k > kmax else 0.0
    return np.array([np.sum(jerk ** 2), np.sum(np.where(d < d0, (d - d0) ** 2, 0.0)),
                     np.sum(np.where(ev > 0, ev ** 2, 0.0)) + np.sum(np.where(ea > 0, ea ** 2, 0.0)),
                     np.sum(end ** 2) if use_end else 0.0, curv])


@pytest.mark.parametrize("seed", range(6))
def test_cost_terms_equal_an_independent_oracle(seed):
    rng = np.random.default_rng(100 + seed)
    n = 9
    coef = np.array([0.12, 0.07, -0.1])
    dist = _linear_field(coef, 0.1)
    q = np.stack([np.linspace(1.0, 4.5, n) + rng.normal(0, 0.3, n), rng.uniform(1.0, 4.5, n),
                  np.where(np.arange(n) < 5, 0.0, rng.uniform(0.4, 1.5, n))], axis=1)
    ground = q[:, 2] == 0.0
    # ground points sit below the first z centre: the field clamps z there (d of the clamped point)
    dfun = lambda p: np.c_[p[:, :2], np.maximum(p[:, 2], 0.25)] @ coef + 0.1
    vmax = rng.uniform(0.8, 3.0, n - 1)
    dt = rng.uniform(0.15, 0.6)
    target = rng.uniform(0, 4, 3)
    c, _ = _costs(q, dt=dt, dist=dist, vmax=vmax, amax=1.3, d0=0.45, kmax=0.4, ground=ground,
                  end_target=target, use_end=True)
    want = _oracle(q, dt, dfun, vmax, 1.3, 0.45, 0.4, ground, target, True)
    assert (want > 0).all(), "every term active"
    assert np.allclose(c, want, rtol=1e-5, atol=1e-9)


def test_default_weights_and_limits_are_the_parents():
    """docs/facts.md section 4: 10 smoothness, 5 collision below 0.4 m, 1e-5 feasibility (2.5 m/s, 2.0 m/s^2),
    0.01 endpoint, 0.005 curvature above 0.5 1/m, ground points within 0.01 m, 300 evaluations or 5 ms,
    stretches of at most 1.1 for at most 3 rounds."""
    c = OptimizerConfig()
    assert (c.lambda_smooth, c.lambda_collision, c.lambda_feasibility, c.lambda_endpoint, c.lambda_curvature) == \
        (10.0, 5.0, 1e-5, 0.01, 0.005)
    assert (c.clearance_m, c.max_curvature_1pm, c.max_vel_mps, c.max_acc_mps2, c.ground_z_bound_m) == \
        (0.4, 0.5, 2.5, 2.0, 0.01)
    assert (c.max_evaluations, c.time_budget_s, c.max_stretch_ratio, c.max_stretch_iterations) == (300, 0.005, 1.1, 3)


def test_menger_curvature_short_input_and_degenerate_threshold():
    assert menger_curvature(np.zeros((2, 2))).shape == (0,)
    assert menger_curvature(np.zeros((0, 2))).shape == (0,)
    # Edges of 1e-6 m are still a corner (curvature 2 |a x b| / (|a| |b| |a + b|) = sqrt(2) / 1e-6);
    # only shorter ones count as degenerate (curvature 0).
    e = 1e-6
    assert menger_curvature(np.array([[0, 0], [e, 0], [e, e]]))[0] == pytest.approx(np.sqrt(2) / e, rel=1e-9)
    assert menger_curvature(np.array([[0, 0], [0.5 * e, 0], [0.5 * e, 0.5 * e]]))[0] == 0.0


# ----- knot stretching and the optimiser's bookkeeping ---------------------------------------------------

def test_stretching_in_capped_steps_then_one_exact_stretch():
    # 0.6 m per 0.2 s span: 3 m/s against 2 m/s, so the ratio is 1.5. Three capped stretches (1.1^3 = 1.331)
    # do not reach it; the fourth stretches by the remaining ratio exactly.
    s = UniformBspline(_line(0.6 * np.arange(8)), 0.2)
    vm = np.full(7, 2.0)
    out, iters = stretch_knots(s, vm, 2.0)
    assert iters == 4
    assert out.dt_s == pytest.approx(0.2 * 1.5, rel=1e-8)
    assert np.abs(out.velocity_control_points()).max() <= 2.0
    # a ratio under the cap: one stretch by exactly that ratio
    out, iters = stretch_knots(s, np.full(7, 2.9), 2.0)
    assert iters == 1 and out.dt_s == pytest.approx(0.2 * 3.0 / 2.9, rel=1e-12)
    # with more rounds allowed: four capped stretches (1.1^4 = 1.4641), then one by the rest (about 1.0245)
    out, iters = stretch_knots(s, vm, 2.0, max_ratio=1.1, max_iterations=6)
    assert iters == 5 and out.dt_s == pytest.approx(0.2 * 1.5, rel=1e-12)


def test_reported_costs_are_the_weighted_terms_and_a_free_end_counts_its_endpoint():
    s = _straight_through_pillar()
    dist = _field()
    cfg = OptimizerConfig(time_budget_s=0.0)
    target = np.array([-4.0, 0.6, 0.0])
    res = optimize(s, dist, ROOM.origin, 0.1, cfg, fix_end=False, end_target_m=target)
    w = np.array([cfg.lambda_smooth, cfg.lambda_collision, cfg.lambda_feasibility, cfg.lambda_endpoint,
                  cfg.lambda_curvature])
    q0 = np.array(s.control_points)
    ground = np.abs(q0[:, 2]) <= cfg.ground_z_bound_m
    q0[ground, 2] = 0.0
    grads = np.zeros((5,) + q0.shape)
    c0 = cost_terms(q0, s.dt_s, dist, ROOM.origin, 0.1, np.full(q0.shape[0] - 1, cfg.max_vel_mps), cfg.max_acc_mps2,
                    cfg.clearance_m, cfg.max_curvature_1pm, ground, target, True, grads)
    assert c0[3] > 0 and res.cost_before == pytest.approx(float(w @ c0), rel=1e-12)
    assert res.cost_after < res.cost_before
    # the free end moved towards the target
    end = lambda q: (q[-3] + 4 * q[-2] + q[-1]) / 6
    assert np.linalg.norm(end(res.spline.control_points) - target) < np.linalg.norm(end(q0) - target)


def test_all_points_fixed_is_returned_as_is_and_one_free_point_is_optimised():
    dist = _field()
    cfg = OptimizerConfig(time_budget_s=0.0)
    # six control points with a fixed start and a fixed end: nothing is free
    q6 = np.array([[-6.5, 0.05 * k, 0.0] for k in range(6)]) + np.array([[0.1 * k, 0, 0] for k in range(6)])
    t0 = time.perf_counter()
    res = optimize(UniformBspline(q6, 0.2), dist, ROOM.origin, 0.1, cfg, fix_end=True)
    assert 0.0 < res.time_s <= time.perf_counter() - t0
    assert res.evaluations == 0 and res.cost_after == res.cost_before
    assert np.array_equal(res.spline.control_points, q6)
    # seven: the middle point is free, starts next to the pillar and is pushed away from it
    q7 = np.array([[-6.3 + 0.1 * k, 0.0, 0.5] for k in range(7)])
    res = optimize(UniformBspline(q7, 0.2), dist, ROOM.origin, 0.1, cfg, fix_end=True)
    assert res.evaluations > 0 and res.cost_after < res.cost_before
    moved = np.flatnonzero(np.any(res.spline.control_points != q7, axis=1))
    assert moved.tolist() == [3]


def test_time_is_the_wall_time_of_the_call():
    s = _straight_through_pillar()
    dist = _field()
    t0 = time.perf_counter()
    res = optimize(s, dist, ROOM.origin, 0.1, OptimizerConfig(time_budget_s=0.0))
    wall = time.perf_counter() - t0
    assert 0.0 < res.time_s <= wall


def test_a_tie_keeps_the_optimised_point_within_the_bounds():
    """With every weight 0 every point costs the same: the result is the start point clipped into the
    bounds (z <= z_max_m), not the unbounded input."""
    q = np.array([[-8.0 + 0.3 * k, 0.0, 1.0] for k in range(9)])
    zero = OptimizerConfig(lambda_smooth=0.0, lambda_collision=0.0, lambda_feasibility=0.0, lambda_endpoint=0.0,
                           lambda_curvature=0.0, time_budget_s=0.0)
    res = optimize(UniformBspline(q, 0.2), _field(), ROOM.origin, 0.1, zero, fix_end=True, z_max_m=0.7)
    assert res.cost_after == res.cost_before == 0.0
    z = res.spline.control_points[:, 2]
    assert np.all(z[3:-3] == 0.7) and np.all(z[:3] == 1.0) and np.all(z[-3:] == 1.0)


def test_free_points_stay_under_z_max_while_the_pillar_pushes_them_up():
    """A flight 0.1 m over the pillar's top: the collision term lifts it (to about 1.4 m without a cap);
    with z_max_m = 1.15 no control point goes higher, and the cost still falls."""
    q = np.array([[-7.5 + 0.25 * k, 0.0, 1.1] for k in range(15)])
    s = UniformBspline(q, 0.2)
    cfg = OptimizerConfig(time_budget_s=0.0)
    free = optimize(s, _field(), ROOM.origin, 0.1, cfg)
    capped = optimize(s, _field(), ROOM.origin, 0.1, cfg, z_max_m=1.15)
    assert free.spline.control_points[:, 2].max() > 1.3
    assert capped.spline.control_points[:, 2].max() <= 1.15
    assert capped.cost_after < capped.cost_before
