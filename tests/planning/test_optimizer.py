"""Optimiser: every cost term's analytic gradient against central finite differences, the curvature
formula against circles, the optimiser lowering the cost and clearing obstacles, stretching meeting limits."""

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
