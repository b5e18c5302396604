"""The simulated air-ground vehicle: tracking of a planned trajectory and its body collision check.

AGRNav paper, section V (simulation): a quadrotor that can also drive, max speed 2.5 m/s, tracked
along the planner's B-spline. We model the body as a sphere of radius `radius_m` (0.3 m) whose
lowest point is the robot's position `p`: `p` sits on the floor (z = 0) while driving, and the
sphere's centre is `p + (0, 0, radius_m)`. The planner plans `p` (ground nodes at z = 0), so with
this convention driving never touches the floor and a flight at height h clears an obstacle top
by h, the same clearance the planner's inflated map reasons about.

Tracking is perfect by default (the robot is where the trajectory says, as in the parent
planners' simulator). An optional first-order lag, `lag_time_constant_s` = tau > 0, follows the
reference position with the exact discretisation of p' = (p_ref - p) / tau, the step limited to
`max_speed_mps * dt`. Collision is checked against the ground-truth World (never the map) along
the whole step: sphere centres sampled at most `radius_m / 4` apart from the old to the new
position, so a thin obstacle cannot be jumped over between two steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agrnav.errors import BadArgumentError, is_real
from agrnav.paper import MAX_SPEED_MPS
from agrnav.world.layout import ROBOT_RADIUS_M


@dataclass(frozen=True)
class RobotConfig:
    """Body and tracking parameters of the air-ground vehicle."""

    radius_m: float = field(default=ROBOT_RADIUS_M, metadata={
        "help": "radius of the body sphere used for collisions; the planner's inflation covers it "
                "(EpisodeConfig.body_clearance), m"})
    max_speed_mps: float = field(default=MAX_SPEED_MPS, metadata={"help": "speed limit of the vehicle (paper), m/s"})
    lag_time_constant_s: float = field(default=0.0, metadata={
        "help": "first-order tracking lag time constant; 0 = perfect tracking, s"})

    def __post_init__(self) -> None:
        for name, lo_ok in (("radius_m", False), ("max_speed_mps", False), ("lag_time_constant_s", True)):
            v = getattr(self, name)
            ok = is_real(v) and math.isfinite(v) and (v >= 0 if lo_ok else v > 0)
            if not ok:
                raise BadArgumentError(
                    f"RobotConfig.{name}: expected a finite number {'>= 0' if lo_ok else '> 0'}, found {v!r}")


@dataclass(frozen=True)
class RobotState:
    """Position of the body's lowest point and velocity, world frame."""

    position_m: np.ndarray
    velocity_mps: np.ndarray


def _vec3(x, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise BadArgumentError(f"{what}: expected 3 finite numbers, found {x!r}")
    return a.copy()


def track_step(state: RobotState, ref_position_m, ref_velocity_mps, dt_s: float, cfg: RobotConfig) -> RobotState:
    """The robot state after `dt_s` of tracking the reference (pure: inputs are not modified)."""
    if not (isinstance(dt_s, (int, float, np.floating)) and math.isfinite(dt_s) and dt_s > 0):
        raise BadArgumentError(f"track_step dt_s: expected a finite time step > 0 s, found {dt_s!r}")
    ref_p = _vec3(ref_position_m, "track_step ref_position_m")
    ref_v = _vec3(ref_velocity_mps, "track_step ref_velocity_mps")
    p = np.asarray(state.position_m, dtype=float)
    if cfg.lag_time_constant_s == 0.0:
        new_p = ref_p
    else:
        new_p = ref_p + (p - ref_p) * math.exp(-dt_s / cfg.lag_time_constant_s)
        step = new_p - p
        max_step = cfg.max_speed_mps * dt_s
        n = float(np.linalg.norm(step))
        if n > max_step:
            new_p = p + step * (max_step / n)
    new_p = new_p.copy()
    # The vehicle cannot sink into the floor; the lag could otherwise undershoot a landing.
    new_p[2] = max(new_p[2], 0.0)
    new_v = ref_v if cfg.lag_time_constant_s == 0.0 else (new_p - p) / dt_s
    return RobotState(new_p, np.asarray(new_v, dtype=float).copy())


def body_centers(positions_m, radius_m: float) -> np.ndarray:
    """Sphere centres [N, 3] of the body at positions [N, 3] (the centre is `radius_m` above p)."""
    p = np.asarray(positions_m, dtype=float).reshape(-1, 3)
    return p + np.array([0.0, 0.0, radius_m])


def swept_positions(p0_m, p1_m, radius_m: float) -> np.ndarray:
    """Positions [N, 3] from p0 to p1 (both included) spaced at most radius_m / 4 apart."""
    p0 = np.asarray(p0_m, dtype=float)
    p1 = np.asarray(p1_m, dtype=float)
    n = max(1, int(math.ceil(float(np.linalg.norm(p1 - p0)) / (radius_m / 4.0))))
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    return p0 + s * (p1 - p0)


def step_collides(world, p0_m, p1_m, cfg: RobotConfig) -> bool:
    """Whether the body sphere touches an obstacle of the ground-truth `world` moving p0 -> p1."""
    centers = body_centers(swept_positions(p0_m, p1_m, cfg.radius_m), cfg.radius_m)
    return bool(np.any(world.collides_sphere(centers, cfg.radius_m)))


def over_obstacle(world, position_m, cfg: RobotConfig) -> bool:
    """Whether an obstacle of the ground-truth `world` stands under (or beside) the body: a vertical
    capsule of the body's radius from the floor up to the body's centre touches it (spheres `radius_m`
    apart). Used to time the air time after the last obstacle of a flight (the landing metric)."""
    p = np.asarray(position_m, dtype=float).reshape(3)
    r = cfg.radius_m
    zc = np.arange(r, p[2] + r + 1e-9, r)
    centers = np.column_stack([np.full(len(zc), p[0]), np.full(len(zc), p[1]), zc])
    return bool(np.any(world.collides_sphere(centers, r)))


def out_of_bounds(world, position_m, cfg: RobotConfig) -> bool:
    """Whether the body leaves the world's box (its walls or ceiling), which we count as a collision."""
    c = body_centers(position_m, cfg.radius_m)[0]
    lo = np.asarray(world.bounds_min_m, dtype=float)
    hi = np.asarray(world.bounds_max_m, dtype=float)
    return bool(np.any(c[:2] - cfg.radius_m < lo[:2]) or np.any(c + cfg.radius_m > hi))
