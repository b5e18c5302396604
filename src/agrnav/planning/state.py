"""Robot state for planning: position and velocity (and optionally acceleration) in the world frame.

The kinodynamic search (Fast-Planner's hybrid A*, Zhou et al. 2019, section III) works on the state
(p, v) of a double integrator; the B-spline back end also takes the start acceleration so a replan
continues the current trajectory smoothly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _vec3(value) -> np.ndarray:
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (3,):
        return np.full(3, np.nan)  # reported as BAD_INPUT by the planner, never raised from here
    a = a.copy()
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class State:
    """p_m, v_mps, a_mps2: float64 [3] each (copies; read-only)."""

    p_m: np.ndarray
    v_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    a_mps2: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_m", _vec3(self.p_m))
        object.__setattr__(self, "v_mps", _vec3(self.v_mps))
        object.__setattr__(self, "a_mps2", _vec3(self.a_mps2))

    def is_finite(self) -> bool:
        return bool(np.all(np.isfinite(self.p_m)) and np.all(np.isfinite(self.v_mps))
                    and np.all(np.isfinite(self.a_mps2)))


def goal_point(goal_m) -> np.ndarray | None:
    """The goal as float64 [3], or None when it is not three finite numbers (a string, a dict, a
    ragged or short list, NaN): the planners answer that with a BAD_INPUT status, never a raise."""
    try:
        g = np.asarray(goal_m, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    return g.copy() if g.shape == (3,) and np.all(np.isfinite(g)) else None
