"""The planner's view of the map: inflated occupancy for the search, ESDF for the optimiser.

Fast-Planner / TABV / AGRNav (docs/facts.md section 4) check the kinodynamic search against the
occupancy grid inflated by the robot radius, and the B-spline optimiser against the signed
distance field (ESDF) of the same grid. Unknown space: the parents treat it as free (the optimism
that occlusion prediction removes). Here the policy is explicit: `from_occupancy(...,
unknown_is_occupied=...)` with a `known` mask marks unknown voxels occupied when asked; otherwise
the caller's `occupied` grid is taken as is (unknown = free). Points outside the grid are
out of bounds for the search (treated as blocked) and clamped for the ESDF query.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agrnav.errors import BadArgumentError, is_real
from agrnav.grid import GridSpec
from agrnav.mapping.esdf import EsdfMap
from agrnav.mapping.inflation import inflate
from agrnav.planning.kinodynamic import soft_cost_array

#: ESDF cap used by `from_occupancy`: larger than the optimiser's clearance d0 = 0.4 m, so the
#: collision cost sees a real slope wherever it is active.
DEFAULT_MAX_DISTANCE_M = 2.0


@dataclass(frozen=True)
class PlanningMap:
    """grid; occupied_inflated bool [X,Y,Z] (search); esdf (optimiser); ground_class uint8 [X,Y] | None;
    soft_cost float32 [X,Y,Z] | None (search).

    `ground_class` holds the SemanticKITTI class under each x-y cell (255 = unknown), used by the
    semantic speed compensation; None means no semantics (every cell gets the unknown factor).
    `soft_cost` is a cost per second that the search charges a path while it is in a voxel (finite,
    >= 0; the simulator puts predicted obstacles there when EpisodeConfig.prediction_cost_per_s is
    set, so they steer the search without closing a way); None: no soft cost.
    """

    grid: GridSpec
    occupied_inflated: np.ndarray
    esdf: EsdfMap
    ground_class: np.ndarray | None = None
    soft_cost: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.grid, GridSpec):
            raise BadArgumentError(f"PlanningMap.grid: expected a GridSpec, found {type(self.grid).__name__}")
        occ = np.asarray(self.occupied_inflated)
        if occ.shape != self.grid.shape:
            raise BadArgumentError(
                f"PlanningMap.occupied_inflated: expected shape {self.grid.shape}, found {occ.shape}")
        occ = np.ascontiguousarray(occ, dtype=bool).copy()
        occ.flags.writeable = False
        object.__setattr__(self, "occupied_inflated", occ)
        dist = getattr(self.esdf, "distance", None)
        if dist is None or np.shape(dist) != self.grid.shape:
            found = np.shape(dist) if dist is not None else None
            raise BadArgumentError(f"PlanningMap.esdf: expected an EsdfMap with distance of shape {self.grid.shape}, "
                                   f"found {type(self.esdf).__name__} with {found}")
        if self.ground_class is not None:
            gc = np.asarray(self.ground_class)
            if gc.shape != self.grid.shape[:2]:
                raise BadArgumentError(
                    f"PlanningMap.ground_class: expected shape {self.grid.shape[:2]}, found {gc.shape}")
            gc = gc.astype(np.uint8).copy()
            gc.flags.writeable = False
            object.__setattr__(self, "ground_class", gc)
        if self.soft_cost is not None:
            sc = soft_cost_array(self.soft_cost, self.grid.shape, "PlanningMap.soft_cost").copy()
            sc.flags.writeable = False
            object.__setattr__(self, "soft_cost", sc)

    @property
    def distance(self) -> np.ndarray:
        """float32 [X, Y, Z] signed distance at voxel centres (read-only, from the ESDF)."""
        return self.esdf.distance

    def is_free(self, xyz) -> np.ndarray:
        """bool [...]: inside the grid, above the floor (z >= 0) and not in the inflated occupancy."""
        p = np.asarray(xyz, dtype=float)
        inside = self.grid.contains_point(p) & (p[..., 2] >= 0.0)
        ijk = self.grid.world_to_index(np.where(inside[..., None], p, self.grid.origin))
        return inside & ~self.occupied_inflated[ijk[..., 0], ijk[..., 1], ijk[..., 2]]

    @classmethod
    def from_occupancy(cls, grid: GridSpec, occupied, inflation_m: float, ground_class=None, known=None,
                       unknown_is_occupied: bool = False,
                       max_distance_m: float = DEFAULT_MAX_DISTANCE_M, rise_m: float = 0.0,
                       walls: bool = False) -> PlanningMap:
        """Inflate `occupied` by `inflation_m` (the rule of agrnav.mapping.inflation: lifted by the body's
        `rise_m`, the grid's sides and top as obstacles when `walls`; the simulator passes its body,
        EpisodeConfig.body_rise_m and map_walls), build its ESDF (of the raw, uninflated grid) and wrap both.

        `known` (bool [X,Y,Z]) with `unknown_is_occupied=True` marks unknown voxels occupied before
        inflation (docs/bad_inputs.md row 16); the default keeps the parents' unknown-is-free policy.
        """
        occ = grid.with_shape_check(np.asarray(occupied), "occupied").astype(bool)
        if not (is_real(inflation_m) and math.isfinite(inflation_m) and inflation_m >= 0):
            raise BadArgumentError(f"inflation_m: expected a finite number >= 0, found {inflation_m!r}")
        if unknown_is_occupied:
            if known is None:
                raise BadArgumentError("known: expected a bool [X,Y,Z] mask when unknown_is_occupied=True, found None")
            occ = occ | ~grid.with_shape_check(np.asarray(known), "known").astype(bool)
        inflated = inflate(occ, grid.voxel_m, float(inflation_m), rise_m, walls)
        # The ESDF is of the raw grid: the optimiser's clearance d0 plays the role of the inflation.
        esdf = EsdfMap(grid, occ, max_distance_m)
        return cls(grid, inflated, esdf, ground_class)
