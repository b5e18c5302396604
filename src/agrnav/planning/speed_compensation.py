"""Semantic speed compensation: the ground speed allowed over each kind of ground.

AGRNav (Wang et al. 2024, section IV-C and FACTS.md section 1) uses the semantic classes of the
completed scene to drive faster on passable ground such as road. Here a table maps each
SemanticKITTI ground class to a factor of the vehicle's speed limit; the cap of a cell is
factor x vehicle limit, so the vehicle limit always bounds it. Cells whose class is unknown (255),
empty (0) or not a ground class (an obstacle class seen from above) get `unknown_factor`.

| class | id | factor |
|---|---|---|
| road | 9 | 1.0 |
| parking | 10 | 0.8 |
| sidewalk | 11 | 0.7 |
| other-ground | 12 | 0.7 |
| terrain | 17 | 0.5 |
| vegetation | 15 | 0.4 |
| unknown / other | 255, 0, ... | 0.6 |

The factors are this project's choice (the paper gives no numbers): smooth paved surfaces at the
full limit, shared or marked surfaces a little slower, unpaved terrain and low vegetation at about
half speed where wheel slip and bumps limit a small robot. The planner applies the cap in the
search (horizontal speed of each ground primitive, per cell under it) and in the optimiser (the
per-axis velocity limit of each ground control point); `segment_max_speed` gives the cap of a
whole ground segment from the classes under its path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agrnav.errors import BadArgumentError

ROAD, PARKING, SIDEWALK, OTHER_GROUND, VEGETATION, TERRAIN = 9, 10, 11, 12, 15, 17
UNKNOWN = 255

DEFAULT_FACTORS = {ROAD: 1.0, PARKING: 0.8, SIDEWALK: 0.7, OTHER_GROUND: 0.7, TERRAIN: 0.5, VEGETATION: 0.4}


@dataclass(frozen=True)
class SpeedCompensationConfig:
    factors: dict[int, float] = field(default_factory=lambda: dict(DEFAULT_FACTORS),
                                      metadata={"help": "ground class -> factor of the vehicle speed limit"})
    unknown_factor: float = field(default=0.6, metadata={"help": "factor for unknown / non-ground classes"})

    def __post_init__(self) -> None:
        for c, f in {**self.factors, UNKNOWN: self.unknown_factor}.items():
            if not (0 <= int(c) <= 255) or not (math.isfinite(f) and 0 < f <= 1):
                raise BadArgumentError(f"SpeedCompensationConfig: expected class 0..255 -> factor in (0, 1], "
                                       f"found {c} -> {f}")

    def lut(self) -> np.ndarray:
        """float [256]: factor per class id."""
        t = np.full(256, self.unknown_factor)
        for c, f in self.factors.items():
            t[int(c)] = f
        return t


def speed_factor_grid(ground_class, cfg: SpeedCompensationConfig = SpeedCompensationConfig()) -> np.ndarray:
    """float [X, Y]: the factor under each cell (uint8 classes; 255 = unknown)."""
    gc = np.asarray(ground_class)
    if gc.ndim != 2:
        raise BadArgumentError(f"ground_class: expected a 2-D class grid [X, Y], found shape {gc.shape}")
    return cfg.lut()[gc.astype(np.uint8)]


def ground_speed_cap(ground_class, vehicle_max_mps: float,
                     cfg: SpeedCompensationConfig = SpeedCompensationConfig()) -> np.ndarray:
    """float [X, Y] m/s: factor x vehicle limit (never above the vehicle limit)."""
    if not (math.isfinite(vehicle_max_mps) and vehicle_max_mps > 0):
        raise BadArgumentError(f"vehicle_max_mps: expected a finite number > 0, found {vehicle_max_mps!r}")
    return np.minimum(speed_factor_grid(ground_class, cfg) * vehicle_max_mps, vehicle_max_mps)


def segment_max_speed(ground_class, grid, xy_m, vehicle_max_mps: float,
                      cfg: SpeedCompensationConfig = SpeedCompensationConfig()) -> float:
    """The cap (m/s) of a ground segment: the slowest class under its sampled path xy_m [N, 2]."""
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    if ground_class is None or xy.shape[0] == 0:
        return float(vehicle_max_mps)  # no semantics: no compensation
    cap = ground_speed_cap(ground_class, vehicle_max_mps, cfg)
    ij = np.floor((xy - np.asarray(grid.origin_m[:2])) / grid.voxel_m).astype(np.int64)
    ij = np.clip(ij, 0, np.asarray(cap.shape) - 1)
    return float(cap[ij[:, 0], ij[:, 1]].min())
