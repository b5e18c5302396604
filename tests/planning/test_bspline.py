"""B-spline: analytic values, derivatives against finite differences, fitting round trips, bad inputs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.planning.bspline import UniformBspline, allocate_times, fit_bspline, fit_waypoints, ground_air_intervals


def _random_spline(seed, n=8, dt=0.2):
    rng = np.random.default_rng(seed)
    return UniformBspline(rng.normal(size=(n, 3)), dt)


def test_knot_values_match_the_basis_at_u0():
    q = np.arange(18, dtype=float).reshape(6, 3) ** 2
    s = UniformBspline(q, 0.5)
    for j in range(s.num_segments):
        p = s.evaluate([j * 0.5])[0]
        assert np.allclose(p, (q[j] + 4 * q[j + 1] + q[j + 2]) / 6)
    assert np.allclose(s.evaluate([s.duration_s])[0], (q[-3] + 4 * q[-2] + q[-1]) / 6)


def test_linear_control_points_give_constant_velocity():
    q = np.outer(np.arange(7.0), [1.0, -2.0, 0.5])
    s = UniformBspline(q, 0.25)
    t = np.linspace(0, s.duration_s, 33)
    assert np.allclose(s.evaluate(t, 1), [4.0, -8.0, 2.0])
    assert np.allclose(s.evaluate(t, 2), 0.0, atol=1e-9)


@given(st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_derivatives_match_finite_differences(seed):
    s = _random_spline(seed)
    t = np.random.default_rng(seed).uniform(0.01, s.duration_s - 0.01, 10)
    h = 1e-6
    for k in (1, 2, 3):
        fd = (s.evaluate(t + h, k - 1) - s.evaluate(t - h, k - 1)) / (2 * h)
        assert np.allclose(s.evaluate(t, k), fd, atol=1e-4 * (1 + np.abs(fd).max()))


def test_curve_is_c2_across_knots():
    s = _random_spline(3)
    for j in range(1, s.num_segments):
        t = j * s.dt_s
        for k in (0, 1, 2):
            assert np.allclose(s.evaluate([t - 1e-9], k), s.evaluate([t + 1e-9], k), atol=1e-5)


def test_convex_hull_bounds_velocity():
    s = _random_spline(5, n=12)
    vmax = np.abs(s.velocity_control_points()).max(axis=0)
    amax = np.abs(s.acceleration_control_points()).max(axis=0)
    t = np.linspace(0, s.duration_s, 500)
    assert np.all(np.abs(s.evaluate(t, 1)) <= vmax + 1e-9)
    assert np.all(np.abs(s.evaluate(t, 2)) <= amax + 1e-9)


def test_fit_reproduces_a_cubic_path_and_boundary_derivatives():
    t = np.linspace(0, 2.0, 41)
    p = np.stack([t ** 2 - t ** 3 / 3, 0.5 * t, np.zeros_like(t)], axis=1)
    v0, v1 = np.array([0, 0.5, 0]), np.array([0, 0.5, 0])
    s = fit_bspline(t, p, 0.2, start_vel=v0, start_acc=[2, 0, 0], end_vel=v1, end_acc=[-2, 0, 0])
    assert s.duration_s == pytest.approx(2.0)
    assert np.allclose(s.evaluate(t), p, atol=2e-3)
    assert np.allclose(s.evaluate([0.0], 1)[0], v0, atol=1e-3)
    assert np.allclose(s.evaluate([2.0], 1)[0], v1, atol=1e-3)
    assert np.allclose(s.evaluate([0.0], 2)[0], [2, 0, 0], atol=0.05)


def test_fit_shrinks_dt_to_whole_segments():
    t = np.array([0.0, 0.5])
    s = fit_bspline(t, np.array([[0, 0, 0], [1, 0, 0.0]]), 0.2)
    assert s.num_segments == 3 and s.dt_s == pytest.approx(0.5 / 3)


def test_repeated_waypoints_and_still_robot():
    pts = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    times = allocate_times(pts, 1.0)
    assert np.all(np.isfinite(times)) and times[-1] == pytest.approx(2.0)
    s = fit_waypoints(pts, 1.0, 0.2)
    assert np.allclose(s.evaluate([0.0])[0], [0, 0, 0], atol=1e-3)
    assert np.allclose(s.evaluate([s.duration_s])[0], [2, 0, 0], atol=1e-3)
    still = fit_waypoints(np.zeros((3, 3)), 1.0, 0.2)
    assert np.allclose(still.evaluate(np.linspace(0, still.duration_s, 5)), 0.0)


@pytest.mark.parametrize("q,dt", [(np.zeros((3, 3)), 0.2), (np.zeros((5, 3)), 0.0), (np.zeros((5, 3)), -1.0),
                                  (np.zeros((5, 2)), 0.2), (np.full((5, 3), np.nan), 0.2)])
def test_structural_errors(q, dt):
    with pytest.raises(BadArgumentError):
        UniformBspline(q, dt)


def test_fit_rejects_bad_times():
    with pytest.raises(BadArgumentError):
        fit_bspline([0.0, 0.0], np.zeros((2, 3)), 0.2)
    with pytest.raises(BadArgumentError):
        fit_bspline([0.0, 1.0], np.zeros((3, 3)), 0.2)


def test_ground_air_split_of_a_hop():
    t = np.linspace(0, 4.0, 81)
    z = np.where((t > 1) & (t < 3), 0.5 * np.sin((t - 1) * np.pi / 2), 0.0)
    s = fit_bspline(t, np.stack([t, 0 * t, z], axis=1), 0.2)
    iv = ground_air_intervals(s)
    assert [g for _, _, g in iv] == [True, False, True]
    assert iv[0][0] == 0.0 and iv[-1][1] == pytest.approx(s.duration_s)
    t_up, t_down = iv[1][0], iv[1][1]
    assert s.evaluate([t_up])[0, 2] == pytest.approx(0.1, abs=1e-6)
    assert s.evaluate([t_down])[0, 2] == pytest.approx(0.1, abs=1e-6)


@pytest.mark.parametrize("n,dt", [(4, 0.2), (7, 0.2), (12, 0.35)])
def test_uniform_bspline_equals_scipys_bspline_and_its_derivatives(n, dt):
    """Oracle: scipy.interpolate.BSpline with the uniform knot vector (j - 3) dt, degree 3."""
    from scipy.interpolate import BSpline



    rng = np.random.default_rng(n)
    q = rng.normal(size=(n, 3))
    ours = UniformBspline(q, dt)
    ref = BSpline((np.arange(n + 4) - 3) * dt, q, 3, extrapolate=False)
    t = np.linspace(0.0, ours.duration_s, 97)
    for d in range(4):
        np.testing.assert_allclose(ours.evaluate(t[:-1], d), ref(t[:-1], nu=d), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ours.evaluate(t[-1:], 0), ref(t[-1:] - 1e-12), atol=1e-9)


def test_control_points_are_a_read_only_copy():
    q = np.arange(15, dtype=float).reshape(5, 3)
    s = UniformBspline(q, 0.2)
    q[0, 0] = 99.0  # the caller's array is copied, not kept
    assert s.control_points[0, 0] == 0.0
    with pytest.raises(ValueError):
        s.control_points[1, 1] = 5.0
    assert not s.with_dt(0.3).control_points.flags.writeable


def test_boundary_rows_weigh_ten_by_default():
    """The default boundary_weight is 10: a path the spline cannot follow exactly is fitted the same
    way with the default as with 10 passed explicitly, and differently with another weight."""
    t = np.linspace(0.0, 2.0, 21)
    p = np.stack([t ** 3, np.sin(3 * t), np.zeros_like(t)], axis=1)
    v = np.array([1.0, 0.5, 0.0])
    default = fit_bspline(t, p, 0.2, start_vel=v)
    ten = fit_bspline(t, p, 0.2, start_vel=v, boundary_weight=10.0)
    other = fit_bspline(t, p, 0.2, start_vel=v, boundary_weight=20.0)
    assert np.array_equal(default.control_points, ten.control_points)
    assert not np.allclose(default.control_points, other.control_points)


def test_derivative_control_points_are_the_curve_at_the_knots():
    """The acceleration curve is the linear B-spline of the acceleration control points (it passes
    through them at the knots); the velocity at knot j is the mean of velocity points j and j + 1."""
    s = _random_spline(7, n=9, dt=0.4)
    knots = s.dt_s * np.arange(s.num_segments + 1)
    acc = s.acceleration_control_points()
    vel = s.velocity_control_points()
    assert acc.shape == (7, 3) and vel.shape == (8, 3)
    np.testing.assert_allclose(s.evaluate(knots, 2), acc, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s.evaluate(knots, 1), 0.5 * (vel[:-1] + vel[1:]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(acc, np.diff(s.control_points, 2, axis=0) / 0.16, rtol=1e-12)


def test_fit_of_a_path_that_starts_away_from_the_origin_and_at_a_later_time():
    t = np.linspace(5.0, 7.0, 21)
    p = np.stack([3.0 + (t - 5.0), -2.0 + 0.5 * (t - 5.0) ** 2, np.full_like(t, 1.5)], axis=1)
    s = fit_bspline(t, p, 0.2, start_vel=[1.0, 0.0, 0.0], start_acc=[0.0, 1.0, 0.0], end_vel=[1.0, 2.0, 0.0],
                    end_acc=[0.0, 1.0, 0.0])
    assert s.duration_s == pytest.approx(2.0) and s.num_segments == 10
    assert np.allclose(s.evaluate([0.0])[0], p[0], atol=1e-3)
    assert np.allclose(s.evaluate([2.0])[0], p[-1], atol=1e-3)
    assert np.allclose(s.evaluate(t - 5.0), p, atol=5e-3)


def test_fit_accepts_a_repeated_time_and_refuses_a_decreasing_one():
    """A sample repeated in time (a stop sampled twice) is accepted: times need only never decrease."""
    t = np.array([0.0, 0.5, 0.5, 1.0])
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float)
    s = fit_bspline(t, p, 0.2)
    ref = fit_bspline(np.delete(t, 2), np.delete(p, 2, axis=0), 0.2)
    np.testing.assert_allclose(s.control_points, ref.control_points, rtol=1e-12, atol=1e-12)
    with pytest.raises(BadArgumentError, match="increasing"):
        fit_bspline([0.0, 0.6, 0.5, 1.0], p, 0.2)


@pytest.mark.parametrize("v", [0.0, -1.0, float("nan"), float("inf")])
def test_allocate_times_refuses_a_bad_speed(v):
    with pytest.raises(BadArgumentError, match="max_vel_mps"):
        allocate_times(np.zeros((3, 3)), v)
    with pytest.raises(BadArgumentError, match="max_vel_mps"):
        fit_waypoints(np.array([[0, 0, 0], [1, 0, 0.0]]), v, 0.2)


def test_two_waypoints_give_a_rest_to_rest_move():
    s = fit_waypoints(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), 1.0, 0.2)
    assert s.duration_s == pytest.approx(2.0)
    assert np.allclose(s.evaluate([0.0])[0], [0, 0, 0], atol=2e-3)
    assert np.allclose(s.evaluate([2.0])[0], [2, 0, 0], atol=2e-3)
    assert np.allclose(s.evaluate([0.0, 2.0], 1), 0.0, atol=1e-2)  # at rest at both ends (least squares)
    assert np.allclose(s.evaluate([1.0])[0], [1, 0, 0], atol=0.05)  # half way at half time


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 60), st.floats(0.05, 0.5), st.integers(0, 2**31 - 1))
def test_the_fits_own_least_squares_equals_lapacks(nseg, dt, seed):
    """fit_bspline solves its least squares by the normal equations in plain loops (the same bits on every
    CPU); on the fit's own matrices it agrees with LAPACK's SVD-based lstsq to round-off."""
    from agrnav.planning.bspline import _least_squares

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, nseg * dt, 4 * nseg + 2)
    p = np.cumsum(rng.normal(size=(t.size, 3)) * dt, axis=0)
    captured = {}
    import agrnav.planning.bspline as bs

    def spy(a, b):
        captured["a"], captured["b"] = a.copy(), b.copy()
        return _least_squares(a, b)

    bs._least_squares, orig = spy, bs._least_squares
    try:
        fit = fit_bspline(t, p, dt, start_vel=rng.normal(size=3), end_vel=rng.normal(size=3))
    finally:
        bs._least_squares = orig
    want, *_ = np.linalg.lstsq(captured["a"], captured["b"], rcond=None)
    np.testing.assert_allclose(fit.control_points, want, rtol=0, atol=1e-9 * (1 + np.abs(want).max()))
