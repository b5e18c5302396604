"""Energy meter of the air-ground robot: power of the current locomotion mode integrated over time.

Source: AGRNav paper, Table 2 (powers measured on the real robot: fly 987.61 W, hover 532.07 W,
ground driving 197.52 W) and the energy definition used for Table 1 ("power" = energy / time of
the trip, energy = sum over time of the power of the current mode). Mode rule of the parent
planners (Fast-Planner -> TABV -> AGRNav, docs/facts.md section 4): the robot is on the
ground when z < 0.1 m and airborne otherwise. Hover is "airborne with about zero horizontal
speed"; we make "about zero" a documented threshold, `hover_speed_mps` (default 0.2 m/s):
airborne and horizontal speed strictly below it -> hover, otherwise fly. A vertical climb or
descent therefore counts as hover, as in the paper's mode rule (it has no separate climb power).

Energy of a trajectory sampled every `dt_s` seconds: sum over the samples of power(mode) * dt_s,
the mode of each sample taken from its height and horizontal speed (a left Riemann sum).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from agrnav.errors import BadArgumentError, is_real
from agrnav.paper import FLY_POWER_W, GROUND_POWER_W, GROUND_Z_M, HOVER_POWER_W, HOVER_SPEED_MPS


class Mode(enum.IntEnum):
    """Locomotion mode; integer values so arrays of modes stay compact (uint8)."""

    GROUND = 0
    HOVER = 1
    FLY = 2


@dataclass(frozen=True)
class EnergyConfig:
    """Powers of each mode and the thresholds of the mode rule."""

    fly_w: float = field(default=FLY_POWER_W, metadata={"help": "power while flying (paper Table 2), W"})
    hover_w: float = field(default=HOVER_POWER_W, metadata={"help": "power while hovering (paper Table 2), W"})
    ground_w: float = field(default=GROUND_POWER_W, metadata={
        "help": "power while driving on the ground (paper Table 2), W"})
    ground_z_m: float = field(default=GROUND_Z_M, metadata={
        "help": "on the ground when z < this height (parent planners' rule), m"})
    hover_speed_mps: float = field(default=HOVER_SPEED_MPS, metadata={
        "help": "airborne with horizontal speed below this counts as hover, m/s"})

    def __post_init__(self) -> None:
        for name in ("fly_w", "hover_w", "ground_w"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v > 0):
                raise BadArgumentError(f"EnergyConfig.{name}: expected a finite power > 0 W, found {v!r}")
        for name in ("ground_z_m", "hover_speed_mps"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v >= 0):
                raise BadArgumentError(f"EnergyConfig.{name}: expected a finite number >= 0, found {v!r}")


@dataclass(frozen=True)
class EnergyBreakdown:
    """Energy and time spent in each mode over one trajectory."""

    energy_j: float
    duration_s: float
    ground_time_s: float
    hover_time_s: float
    fly_time_s: float

    @property
    def air_time_s(self) -> float:
        return self.hover_time_s + self.fly_time_s

    @property
    def average_power_w(self) -> float:
        """Energy / duration; 0 for an empty trajectory (nothing was spent)."""
        return self.energy_j / self.duration_s if self.duration_s > 0 else 0.0


class EnergyModel:
    """Mode rule and power table; stateless apart from its config."""

    def __init__(self, cfg: EnergyConfig | None = None) -> None:
        self.cfg = cfg if cfg is not None else EnergyConfig()
        self._power = np.array([self.cfg.ground_w, self.cfg.hover_w, self.cfg.fly_w], dtype=float)

    def mode(self, z_m, horizontal_speed_mps) -> np.ndarray:
        """Mode (uint8 array of `Mode` values, broadcast shape) of each height / horizontal speed."""
        z = np.asarray(z_m, dtype=float)
        s = np.asarray(horizontal_speed_mps, dtype=float)
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(s))):
            raise BadArgumentError("EnergyModel.mode: expected finite heights and speeds, found NaN or Inf")
        airborne = z >= self.cfg.ground_z_m
        hover = airborne & (s < self.cfg.hover_speed_mps)
        out = np.full(np.broadcast(z, s).shape, np.uint8(Mode.GROUND), dtype=np.uint8)
        out[airborne & ~hover] = np.uint8(Mode.FLY)
        out[hover] = np.uint8(Mode.HOVER)
        return out

    def power_w(self, mode) -> np.ndarray:
        """Power (W) of each mode value."""
        m = np.asarray(mode)
        if m.size and (m.min() < 0 or m.max() > 2):
            raise BadArgumentError(f"EnergyModel.power_w: expected modes in 0..2, found {np.unique(m)}")
        return self._power[m.astype(np.intp)]

    def step_energy_j(self, z_m: float, horizontal_speed_mps: float, dt_s: float) -> float:
        """Energy of one time step spent at this height and horizontal speed."""
        _check_dt(dt_s, "EnergyModel.step_energy_j")
        return float(self.power_w(self.mode(z_m, horizontal_speed_mps))) * dt_s

    def trajectory_energy(self, positions_m, dt_s: float, velocities_mps=None) -> EnergyBreakdown:
        """Energy of a trajectory sampled every `dt_s`: sum of power(mode of sample k) * dt_s.

        `positions_m` float [N, 3]. Horizontal speed of each sample comes from `velocities_mps`
        [N, 3] when given, else from the forward difference to the next sample (the last sample
        reuses the previous difference). An empty trajectory (N = 0) costs 0 J.
        """
        _check_dt(dt_s, "EnergyModel.trajectory_energy")
        p = np.asarray(positions_m, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise BadArgumentError(f"trajectory_energy positions_m: expected shape [N, 3], found {p.shape}")
        n = p.shape[0]
        if n == 0:
            return EnergyBreakdown(0.0, 0.0, 0.0, 0.0, 0.0)
        if velocities_mps is not None:
            v = np.asarray(velocities_mps, dtype=float)
            if v.shape != p.shape:
                raise BadArgumentError(
                    f"trajectory_energy velocities_mps: expected shape {p.shape}, found {v.shape}")
            speed = np.hypot(v[:, 0], v[:, 1])
        elif n == 1:
            speed = np.zeros(1)
        else:
            step = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])) / dt_s
            speed = np.append(step, step[-1])
        modes = self.mode(p[:, 2], speed)
        counts = np.bincount(modes, minlength=3).astype(float)
        return EnergyBreakdown(
            energy_j=float(np.dot(counts, self._power) * dt_s),
            duration_s=n * dt_s,
            ground_time_s=counts[Mode.GROUND] * dt_s,
            hover_time_s=counts[Mode.HOVER] * dt_s,
            fly_time_s=counts[Mode.FLY] * dt_s,
        )


def trip_energy(t_s: np.ndarray, p_m: np.ndarray, model: EnergyModel | None = None) -> dict:
    """Energy (J) of a trip sampled at times `t_s` (any spacing) with positions `p_m` [N, 3]: each
    segment between two samples costs the power of the mode (`EnergyModel.mode`) at its midpoint
    height and its horizontal speed, times its duration. Also time, air time, length, average power."""
    model = model if model is not None else EnergyModel()
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(p_m, dtype=float)
    if t.size < 2:
        return {"energy_j": 0.0, "time_s": 0.0, "air_time_s": 0.0, "length_m": 0.0, "avg_power_w": 0.0}
    dt = np.diff(t)
    mid = 0.5 * (p[1:] + p[:-1])
    speed_xy = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1) / np.maximum(dt, 1e-12)
    modes = model.mode(mid[:, 2], speed_xy)
    air = modes != Mode.GROUND
    power = model.power_w(modes)
    energy = float(np.sum(power * dt))
    total = float(t[-1] - t[0])
    return {"energy_j": energy, "time_s": total, "air_time_s": float(np.sum(dt[air])),
            "length_m": float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))),
            "avg_power_w": energy / total if total > 0 else 0.0}



def _check_dt(dt_s: float, where: str) -> None:
    if not (isinstance(dt_s, (int, float, np.floating)) and math.isfinite(dt_s) and dt_s > 0):
        raise BadArgumentError(f"{where} dt_s: expected a finite time step > 0 s, found {dt_s!r}")
