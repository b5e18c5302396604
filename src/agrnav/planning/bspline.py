"""Uniform cubic B-splines: evaluation, fitting to a sampled path, ground / air split.

The parents' back end (Fast-Planner, Zhou et al. RA-L 2019, section IV; TABV; AGRNav) represents
the trajectory as a uniform cubic B-spline with knot span dt (0.2 s). With control points
Q_0 .. Q_{N-1} the curve has N - 3 segments; on segment s with local parameter u in [0, 1)
(matrix form of the de Boor recursion, e.g. Qin 2000, "General matrix representations for
B-splines"):

    p(u) = 1/6 [ (1-u)^3,  3u^3 - 6u^2 + 4,  -3u^3 + 3u^2 + 3u + 1,  u^3 ] . [Q_s, Q_s+1, Q_s+2, Q_s+3]

velocity and acceleration are its u-derivatives over dt and dt^2. The derivative of a B-spline is
a B-spline of one degree lower with control points (Q_i+1 - Q_i) / dt (velocity) and
(Q_i+2 - 2 Q_i+1 + Q_i) / dt^2 (acceleration); by the convex-hull property, bounding those bounds
the curve's velocity and acceleration per axis.

Fitting (Fast-Planner's parameterisation): the path is sampled at the knot times, and the control
points solve in least squares the positions at those times plus the start and end velocity and
acceleration (each boundary row weighted). Ground / air: a point is on the ground when z < 0.1 m
(docs/facts.md, "Mode rule").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.paper import GROUND_Z_M

#: Mode rule of the parent planners (docs/facts.md, "Mode rule").

# Rows: basis weights of Q_s..Q_s+3 at u = 0 for position, velocity * dt, acceleration * dt^2.
_P0 = np.array([1.0, 4.0, 1.0, 0.0]) / 6.0
_V0 = np.array([-1.0, 0.0, 1.0, 0.0]) / 2.0
_A0 = np.array([1.0, -2.0, 1.0, 0.0])


def _check_dt(dt_s) -> float:
    try:
        dt = float(dt_s)
    except (TypeError, ValueError):
        raise BadArgumentError(f"dt_s: expected a finite number > 0, found {dt_s!r}") from None
    if not (math.isfinite(dt) and dt > 0):
        raise BadArgumentError(f"dt_s: expected a finite number > 0, found {dt_s!r}")
    return dt


def _check_points(control_points) -> np.ndarray:
    q = np.asarray(control_points, dtype=float)
    if q.ndim != 2 or q.shape[1] != 3:
        raise BadArgumentError(f"control_points: expected shape [N, 3], found {q.shape}")
    if q.shape[0] < 4:
        raise BadArgumentError(f"control_points: expected at least 4 (order + 1) points, found {q.shape[0]}")
    if not np.all(np.isfinite(q)):
        raise BadArgumentError("control_points: expected finite values, found NaN or Inf")
    return q


@dataclass(frozen=True)
class UniformBspline:
    """A uniform cubic B-spline in 3-D: control_points [N >= 4, 3], knot span dt_s > 0, start time 0."""

    control_points: np.ndarray
    dt_s: float

    def __post_init__(self) -> None:
        q = _check_points(self.control_points).copy()
        q.flags.writeable = False
        object.__setattr__(self, "control_points", q)
        object.__setattr__(self, "dt_s", _check_dt(self.dt_s))

    @property
    def num_segments(self) -> int:
        return self.control_points.shape[0] - 3

    @property
    def duration_s(self) -> float:
        return self.num_segments * self.dt_s

    def _locate(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        t = np.clip(np.asarray(t_s, dtype=float).reshape(-1), 0.0, self.duration_s)
        x = t / self.dt_s
        seg = np.minimum(np.floor(x).astype(np.int64), self.num_segments - 1)
        return seg, x - seg

    def evaluate(self, t_s, derivative: int = 0) -> np.ndarray:
        """[N, 3] position (0), velocity (1), acceleration (2) or jerk (3) at times t_s (clamped to [0, T])."""
        seg, u = self._locate(t_s)
        u2, u3 = u * u, u * u * u
        if derivative == 0:
            w = np.stack([(1 - u) ** 3, 3 * u3 - 6 * u2 + 4, -3 * u3 + 3 * u2 + 3 * u + 1, u3], axis=1) / 6.0
        elif derivative == 1:
            w = np.stack([-3 * (1 - u) ** 2, 9 * u2 - 12 * u, -9 * u2 + 6 * u + 3, 3 * u2], axis=1) / 6.0
            w = w / self.dt_s
        elif derivative == 2:
            w = np.stack([6 * (1 - u), 18 * u - 12, -18 * u + 6, 6 * u], axis=1) / 6.0 / self.dt_s ** 2
        elif derivative == 3:
            w = np.broadcast_to(np.array([-1.0, 3.0, -3.0, 1.0]), (u.size, 4)) / self.dt_s ** 3
        else:
            raise BadArgumentError(f"derivative: expected 0, 1, 2 or 3, found {derivative!r}")
        q = self.control_points
        idx = seg[:, None] + np.arange(4)[None, :]
        return np.einsum("nk,nkd->nd", w, q[idx])

    def sample(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, v, a) [N, 3] each at times t_s."""
        return self.evaluate(t_s, 0), self.evaluate(t_s, 1), self.evaluate(t_s, 2)

    def velocity_control_points(self) -> np.ndarray:
        return np.diff(self.control_points, axis=0) / self.dt_s

    def acceleration_control_points(self) -> np.ndarray:
        return np.diff(self.control_points, n=2, axis=0) / self.dt_s ** 2

    def with_dt(self, dt_s: float) -> UniformBspline:
        """The same control points over a different knot span (a uniform time scaling)."""
        return UniformBspline(self.control_points, dt_s)


def fit_bspline(times_s, points_m, dt_s: float, start_vel=None, start_acc=None, end_vel=None, end_acc=None,
                boundary_weight: float = 10.0) -> UniformBspline:
    """Least-squares uniform cubic B-spline through a time-sampled path with boundary derivatives.

    `times_s` [M] increasing (at least two distinct), `points_m` [M, 3]. The knot span is the
    largest span <= dt_s dividing the duration into whole segments. Positions are interpolated
    at the knot times; boundary velocities / accelerations default to zero. Repeated points are
    fine (the path is parametrised by time, not by arc length).
    """
    dt = _check_dt(dt_s)
    t = np.asarray(times_s, dtype=float).reshape(-1)
    p = np.asarray(points_m, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] != t.size:
        raise BadArgumentError(f"points_m: expected shape [{t.size}, 3] matching times_s, found {p.shape}")
    if t.size < 2 or not np.all(np.isfinite(t)) or not np.all(np.isfinite(p)):
        raise BadArgumentError(f"times_s, points_m: expected >= 2 finite samples, found {t.size}")
    if np.any(np.diff(t) < 0) or t[-1] - t[0] <= 0:
        raise BadArgumentError(f"times_s: expected increasing times spanning > 0 s, found [{t[0]}, {t[-1]}]")
    total = t[-1] - t[0]
    nseg = max(1, int(math.ceil(total / dt - 1e-9)))
    dt_eff = total / nseg
    knots = t[0] + dt_eff * np.arange(nseg + 1)
    pk = np.stack([np.interp(knots, t, p[:, d]) for d in range(3)], axis=1)
    vecs = [np.zeros(3) if x is None else np.asarray(x, dtype=float).reshape(3)
            for x in (start_vel, start_acc, end_vel, end_acc)]
    n = nseg + 3
    rows = []
    rhs = []
    for j in range(nseg + 1):
        r = np.zeros(n)
        r[j:j + 3] = _P0[:3]
        rows.append(r)
        rhs.append(pk[j])
    w = float(boundary_weight)
    for j, basis, scale, target in ((0, _V0, dt_eff, vecs[0]), (0, _A0, dt_eff ** 2, vecs[1]),
                                    (nseg, _V0, dt_eff, vecs[2]), (nseg, _A0, dt_eff ** 2, vecs[3])):
        r = np.zeros(n)
        r[j:j + 3] = basis[:3] * w
        rows.append(r)
        rhs.append(target * scale * w)
    # Position rows at the two ends are weighted like the boundary rows: the ends must be met.
    a = np.array(rows)
    b = np.array(rhs)
    a[0] *= w
    b[0] *= w
    a[nseg] *= w
    b[nseg] *= w
    q = _least_squares(a, b)
    return UniformBspline(q, dt_eff)


@numba.njit(cache=True)
def _least_squares(a, b):
    """argmin_q |a q - b|^2 for a full-column-rank a [M, N], b [M, D]: the normal equations solved by a
    Cholesky factorisation, all in plain loops.

    Written by hand instead of numpy.linalg.lstsq on purpose: LAPACK / BLAS kernels are chosen per CPU
    and round differently, and one bit in a fitted control point changes a closed-loop episode, so the
    benchmark's rows would depend on the machine. The fit's matrix is small (N = segments + 3) and well
    conditioned (B-spline collocation with boundary weight 10), so the squared condition number of the
    normal equations costs nothing measurable (tests/planning/test_bspline.py checks it against lstsq; the
    solutions differ by ~1e-13) and it is 7-14x faster than lstsq at 10-60 segments
    (benchmarks/bench_fit.py)."""
    m, n = a.shape
    d = b.shape[1]
    g = np.zeros((n, n))
    r = np.zeros((n, d))
    for k in range(m):
        for i in range(n):
            aki = a[k, i]
            if aki == 0.0:
                continue
            for j in range(n):
                g[i, j] += aki * a[k, j]
            for c in range(d):
                r[i, c] += aki * b[k, c]
    ell = np.zeros((n, n))
    for j in range(n):
        s = g[j, j]
        for k in range(j):
            s -= ell[j, k] * ell[j, k]
        ell[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = g[i, j]
            for k in range(j):
                s -= ell[i, k] * ell[j, k]
            ell[i, j] = s / ell[j, j]
    y = np.zeros((n, d))
    for c in range(d):
        for i in range(n):
            s = r[i, c]
            for k in range(i):
                s -= ell[i, k] * y[k, c]
            y[i, c] = s / ell[i, i]
        for i in range(n - 1, -1, -1):
            s = y[i, c]
            for k in range(i + 1, n):
                s -= ell[k, i] * y[k, c]
            y[i, c] = s / ell[i, i]
    return y


def allocate_times(points_m, max_vel_mps: float) -> np.ndarray:
    """Times [M] for waypoints at constant speed max_vel_mps; repeated waypoints get the same time.

    Zero-length segments (repeated waypoints, docs/bad_inputs.md row 24) add no time instead of dividing by
    zero; callers then drop the duplicates (`np.unique` on the times) before fitting.
    """
    p = np.asarray(points_m, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1 or not np.all(np.isfinite(p)):
        raise BadArgumentError(f"points_m: expected finite shape [M >= 1, 3], found {p.shape}")
    if not (math.isfinite(max_vel_mps) and max_vel_mps > 0):
        raise BadArgumentError(f"max_vel_mps: expected a finite number > 0, found {max_vel_mps!r}")
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg / max_vel_mps)])


def fit_waypoints(points_m, max_vel_mps: float, dt_s: float) -> UniformBspline:
    """A B-spline through waypoints at constant speed, rest to rest; all-equal waypoints give a still spline."""
    dt = _check_dt(dt_s)
    p = np.asarray(points_m, dtype=float)
    t = allocate_times(p, max_vel_mps)
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, p = t[keep], p[keep]
    if t.size < 2:
        return UniformBspline(np.repeat(p[:1], 4, axis=0), dt)
    return fit_bspline(t, p, dt)


def ground_air_intervals(spline: UniformBspline, ground_z_m: float = GROUND_Z_M,
                         step_s: float = 0.01) -> list[tuple[float, float, bool]]:
    """Split [0, T] into maximal intervals (t0, t1, is_ground) by the mode rule z < ground_z_m.

    Mode changes are located by sampling every step_s and refining each crossing by bisection.
    """
    total = spline.duration_s
    n = max(2, int(math.ceil(total / step_s)) + 1)
    ts = np.linspace(0.0, total, n)
    ground = spline.evaluate(ts)[:, 2] < ground_z_m
    out: list[tuple[float, float, bool]] = []
    t_start = 0.0
    for i in range(1, n):
        if ground[i] != ground[i - 1]:
            lo, hi = ts[i - 1], ts[i]
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                if (spline.evaluate([mid])[0, 2] < ground_z_m) == ground[i - 1]:
                    lo = mid
                else:
                    hi = mid
            out.append((t_start, 0.5 * (lo + hi), bool(ground[i - 1])))
            t_start = 0.5 * (lo + hi)
    out.append((t_start, total, bool(ground[-1])))
    return out
