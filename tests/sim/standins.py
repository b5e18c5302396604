"""Deterministic stand-ins for the planner and the networks, injected in sim and bench tests only."""

from types import SimpleNamespace

import numpy as np


class StraightTrajectory:
    """Constant-velocity segment p0 -> p1 (the `Trajectory` protocol: duration_s, sample)."""

    def __init__(self, p0, p1, speed_mps):
        self.p0, self.p1 = np.asarray(p0, float), np.asarray(p1, float)
        d = float(np.linalg.norm(self.p1 - self.p0))
        self.dir = (self.p1 - self.p0) / max(d, 1e-12)
        self.speed = speed_mps
        self.duration_s = d / speed_mps

    def sample(self, t_s):
        t = np.clip(np.asarray(t_s, float), 0.0, self.duration_s)
        p = self.p0 + np.multiply.outer(t, self.dir * self.speed)
        v = np.broadcast_to(self.dir * self.speed, p.shape).copy()
        return p, v, np.zeros_like(p)


def _ok(traj):
    return SimpleNamespace(status=SimpleNamespace(name="OK"), trajectory=traj, message="", timings_s={})


class StraightPlanner:
    """Drives straight at the goal on the ground, 5 m at a time, ignoring the map."""

    def __init__(self, speed_mps=2.0, horizon_m=5.0):
        self.speed, self.horizon = speed_mps, horizon_m
        self.calls = 0

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        self.calls += 1
        p = np.asarray(start.p_m, float)
        g = np.asarray(goal_m, float)
        d = g - p
        n = float(np.linalg.norm(d))
        end = g if n <= self.horizon else p + d / n * self.horizon
        return _ok(StraightTrajectory(p, end, self.speed))


class HopPlanner(StraightPlanner):
    """Flies at 1.5 m over everything: up, across, down (three straight segments in one)."""

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        p = np.asarray(start.p_m, float)
        g = np.asarray(goal_m, float)
        pts = [p, np.array([p[0], p[1], 1.5]), np.array([g[0], g[1], 1.5]), g]
        return _ok(Polyline(pts, self.speed))


class Polyline:
    def __init__(self, pts, speed):
        self.segs = [StraightTrajectory(a, b, speed) for a, b in zip(pts[:-1], pts[1:])]
        self.t0 = np.cumsum([0.0] + [s.duration_s for s in self.segs])
        self.duration_s = float(self.t0[-1])

    def sample(self, t_s):
        t = np.asarray(t_s, float)
        flat = np.atleast_1d(t)
        out = [np.empty((len(flat), 3)) for _ in range(3)]
        idx = np.clip(np.searchsorted(self.t0, flat, side="right") - 1, 0, len(self.segs) - 1)
        for i, seg in enumerate(self.segs):
            m = idx == i
            if m.any():
                for o, v in zip(out, seg.sample(flat[m] - self.t0[i])):
                    o[m] = v
        if t.ndim == 0:
            return tuple(o[0] for o in out)
        return tuple(out)


class FailingPlanner:
    def plan(self, start, goal_m, pmap, time_budget_s=None):
        return SimpleNamespace(status=SimpleNamespace(name="NO_PATH"), trajectory=None, message="sealed",
                               timings_s={})


class RaisingPlanner:
    def plan(self, start, goal_m, pmap, time_budget_s=None):
        raise RuntimeError("boom")


class EchoPredictor:
    """Predicts exactly its input (the observed window) with class `cls`: a no-op completion."""

    def __init__(self, cls=9):
        self.cls = cls
        self.calls = 0

    def predict(self, x):
        self.calls += 1
        return x.copy(), np.where(x, self.cls, 0).astype(np.uint8)


class CarefulStraightPlanner(StraightPlanner):
    """Straight at the goal, but NO_PATH when the segment crosses the planner's inflated map."""

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        res = super().plan(start, goal_m, pmap, time_budget_s)
        tr = res.trajectory
        pts = tr.sample(np.linspace(0.0, tr.duration_s, 200))[0]
        if not np.all(pmap.is_free(pts)):
            return SimpleNamespace(status=SimpleNamespace(name="NO_PATH"), trajectory=None, message="blocked",
                                   timings_s={})
        return res


class PhantomPredictor:
    """Predicts every voxel of the window occupied: the worst phantom a network could produce."""

    def __init__(self, cls=13):
        self.cls = cls

    def predict(self, x):
        return np.ones_like(x, dtype=bool), np.full(x.shape, self.cls, dtype=np.uint8)


class ZigzagPlanner(StraightPlanner):
    """Ground segments `reach_m` ahead to y = +side_m and y = -side_m in turn (two equal ways, chosen
    alternately, the receding-horizon oscillation), ignoring the map; the last one ends at the goal.
    Commitment is the real planner's rule (Planner.keeps_current) with `commit_margin`."""

    def __init__(self, commit_margin, speed_mps=2.0, reach_m=6.0, side_m=1.0):
        from agrnav.planning.planner import Planner, PlannerConfig

        super().__init__(speed_mps, reach_m)
        self.side = side_m
        self.keeps_current = Planner(PlannerConfig(commit_margin=commit_margin)).keeps_current

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        self.calls += 1
        p = np.asarray(start.p_m, float)
        g = np.asarray(goal_m, float)
        if np.linalg.norm(g - p) <= self.horizon:
            return _ok(StraightTrajectory(p, g, self.speed))
        side = self.side if self.calls % 2 == 1 else -self.side
        return _ok(StraightTrajectory(p, np.array([p[0] + self.horizon, side, 0.0]), self.speed))


class StraightThenHopPlanner(StraightPlanner):
    """The first plan drives straight at the goal (20 m horizon), every later one hops over everything;
    it would always keep the trajectory it follows (keeps_current is always True)."""

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        self.calls += 1
        if self.calls == 1:
            p = np.asarray(start.p_m, float)
            return _ok(StraightTrajectory(p, np.asarray(goal_m, float), self.speed))
        return HopPlanner.plan(self, start, goal_m, pmap, time_budget_s)

    def keeps_current(self, rest, new, dt_s, goal_m, pmap):
        return True


class HopAndLandPlanner(StraightPlanner):
    """Straight up to `height_m` where it stands, across at that height, down a straight ramp from
    x = land_x_m - 1 to the floor at x = land_x_m, then on the ground to the goal (the world's
    runs along x); replanned from any state it keeps the same path."""

    def __init__(self, land_x_m, height_m=1.5, speed_mps=2.0):
        super().__init__(speed_mps, horizon_m=100.0)
        self.land_x, self.height = land_x_m, height_m

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        p = np.asarray(start.p_m, float)
        g = np.asarray(goal_m, float)
        y = p[1]
        top = np.array([self.land_x - 1.0, y, self.height])
        down = np.array([self.land_x, y, 0.0])
        if p[0] >= self.land_x - 1e-9:
            pts = [p, g]
        elif p[0] >= self.land_x - 1.0 - 1e-9:
            pts = [p, down, g]
        else:
            pts = [p, np.array([p[0], y, self.height]), top, down, g]
        keep = [pts[0]] + [b for a, b in zip(pts[:-1], pts[1:]) if np.linalg.norm(b - a) > 1e-9]
        return _ok(Polyline(keep, self.speed))
