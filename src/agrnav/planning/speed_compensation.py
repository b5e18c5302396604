"""Semantic speed compensation, as the AGRNav paper defines it: faster on passable ground.

AGRNav (Wang et al. 2024, section III): the planner "offers speed compensation for the robot
using the semantics predicted, allowing for acceleration in passable areas, e.g., roads". So every
method drives on the ground at one nominal speed (`SpeedCompensationConfig.nominal_mps`), and a
method with semantics may drive faster over the classes this table lists, up to the vehicle limit;
no class ever lowers the speed below nominal (refused by the config). Cells whose class is
unknown (255), empty (0), not in the table, or whose method has no semantics get the nominal speed.

| class | id | gain on the nominal speed |
|---|---|---|
| road | 9 | 1.7 |
| parking | 10 | 1.45 |
| sidewalk | 11 | 1.3 |
| other-ground | 12 | 1.3 |
| terrain, vegetation, unknown, other | 17, 15, 255, ... | 1.0 |

The gains are this project's choice (the paper gives none; docs/decisions.md): from a nominal
1.5 m/s, road reaches the vehicle limit, parking about 2.2 m/s and sidewalk about 2.0 m/s.
The default nominal speed is the vehicle limit itself (2.5 m/s), which leaves speed compensation
no room to act: our search plans ground primitives at the vehicle limit and the back end alone
slows them, and with a nominal speed below the limit every method then stays airborne far longer
after a hop (docs/decisions.md). Set `nominal_mps` (YAML `planner: speed: nominal_mps`) to
run the paper's rule; the search learning the ground speed is the open step. Flight is not affected (its limit is the
vehicle limit, 2.5 m/s per axis, for every method). The planner applies the cap in its back end
(the per-axis velocity limit of each ground control point, then knot stretching);
`segment_max_speed` gives the cap of a whole ground segment from the classes under its path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agrnav.errors import BadArgumentError, is_real
from agrnav.paper import MAX_SPEED_MPS

ROAD, PARKING, SIDEWALK, OTHER_GROUND, VEGETATION, TERRAIN = 9, 10, 11, 12, 15, 17
UNKNOWN = 255

#: Gain on the nominal ground speed per passable class (>= 1); classes not listed drive at nominal.
DEFAULT_CLASS_GAINS = {ROAD: 1.7, PARKING: 1.45, SIDEWALK: 1.3, OTHER_GROUND: 1.3}
#: The ground speed of every method where no semantics raise it (m/s): the vehicle limit (see above).
NOMINAL_GROUND_SPEED_MPS = MAX_SPEED_MPS


@dataclass(frozen=True)
class SpeedCompensationConfig:
    nominal_mps: float = field(default=NOMINAL_GROUND_SPEED_MPS, metadata={
        "help": "ground speed of every method where no semantics raise it (no semantics, unknown or unlisted "
                "class), m/s"})
    class_gains: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_CLASS_GAINS), metadata={
        "help": "passable ground class -> gain >= 1 on nominal_mps (the vehicle limit bounds the product)"})

    def __post_init__(self) -> None:
        if not (isinstance(self.nominal_mps, (int, float)) and math.isfinite(self.nominal_mps)
                and self.nominal_mps > 0):
            raise BadArgumentError(f"SpeedCompensationConfig.nominal_mps: expected a finite number > 0, "
                                   f"found {self.nominal_mps!r}")
        for c, g in self.class_gains.items():
            if not (0 <= int(c) <= 255) or not (is_real(g) and math.isfinite(g) and g >= 1.0):
                raise BadArgumentError(f"SpeedCompensationConfig.class_gains: expected class 0..255 -> a gain >= 1 "
                                       f"(no class drives below nominal), found {c} -> {g!r}")

    def lut(self, vehicle_max_mps: float) -> np.ndarray:
        """float [256] m/s: the ground speed per class id, within [min(nominal, limit), limit]."""
        t = np.full(256, float(self.nominal_mps))
        for c, g in self.class_gains.items():
            t[int(c)] = float(g) * float(self.nominal_mps)
        return np.minimum(t, float(vehicle_max_mps))


def _check_limit(vehicle_max_mps) -> None:
    if not (isinstance(vehicle_max_mps, (int, float, np.floating)) and math.isfinite(vehicle_max_mps)
            and vehicle_max_mps > 0):
        raise BadArgumentError(f"vehicle_max_mps: expected a finite number > 0, found {vehicle_max_mps!r}")


def ground_speed_cap(ground_class, vehicle_max_mps: float,
                     cfg: SpeedCompensationConfig = SpeedCompensationConfig()) -> np.ndarray:
    """float [X, Y] m/s: the ground speed over each cell (uint8 classes [X, Y]; 255 = unknown).

    Never below the nominal speed (unless the vehicle limit is lower), never above the vehicle limit.
    """
    _check_limit(vehicle_max_mps)
    gc = np.asarray(ground_class)
    if gc.ndim != 2:
        raise BadArgumentError(f"ground_class: expected a 2-D class grid [X, Y], found shape {gc.shape}")
    return cfg.lut(vehicle_max_mps)[gc.astype(np.uint8)]


def nominal_ground_speed(vehicle_max_mps: float, cfg: SpeedCompensationConfig = SpeedCompensationConfig()) -> float:
    """The ground speed without semantics: the nominal speed, within the vehicle limit (m/s)."""
    _check_limit(vehicle_max_mps)
    return float(min(cfg.nominal_mps, vehicle_max_mps))


def segment_max_speed(ground_class, grid, xy_m, vehicle_max_mps: float,
                      cfg: SpeedCompensationConfig = SpeedCompensationConfig()) -> float:
    """The cap (m/s) of a ground segment: the slowest class under its sampled path xy_m [N, 2];
    the nominal speed without semantics (`ground_class` None) or without samples."""
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    if ground_class is None or xy.shape[0] == 0:
        return nominal_ground_speed(vehicle_max_mps, cfg)
    cap = ground_speed_cap(ground_class, vehicle_max_mps, cfg)
    ij = np.floor((xy - np.asarray(grid.origin_m[:2])) / grid.voxel_m).astype(np.int64)
    ij = np.clip(ij, 0, np.asarray(cap.shape) - 1)
    return float(cap[ij[:, 0], ij[:, 1]].min())
