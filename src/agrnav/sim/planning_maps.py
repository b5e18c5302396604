"""What the planner sees in an episode: the planning maps (occupancy, inflation, ESDF) refreshed
where they changed, the method's prediction layer, and the fallback's map without predictions.

AGRNav paper, section III-B (the query-based update writes predictions into the map the planner
reads) and Fig. 2. Thin stateful shells over agrnav.mapping's pure functions.
"""

from __future__ import annotations

import math
import time

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.mapping.inflation import body_offsets, inflate, inflated_from_distance, wall_band
from agrnav.paper import PARENT_HORIZON_M
from agrnav.sim.episode_config import EpisodeConfig
from agrnav.world.layout import DRIVE_UNDER_CLEARANCE_M

#: How far the refreshed box reaches beyond the planner's receding horizon (m): the map around a plan's end is
#: current too (EpisodeConfig.local_box_half_m).
LOCAL_BOX_BEYOND_HORIZON_M = 1.0


def local_box_half_m(cfg: EpisodeConfig, horizon_m: float | None = None) -> float:
    """`cfg.local_box_half_m`, or (null) the receding horizon `horizon_m` + LOCAL_BOX_BEYOND_HORIZON_M, with the
    parents' 5 m when the planner has no horizon. A box smaller than the horizon would plan the horizon's far part
    on a stale map: predictions written there would not reach the search until the robot is within the box."""
    if cfg.local_box_half_m is not None:
        return float(cfg.local_box_half_m)
    return (PARENT_HORIZON_M if horizon_m is None else float(horizon_m)) + LOCAL_BOX_BEYOND_HORIZON_M


def with_local_box(cfg: EpisodeConfig, planner) -> EpisodeConfig:
    """`cfg` with local_box_half_m resolved for `planner` (its `horizon_m`, when it has one): the one place the
    simulator and `agrnav replay` turn the null default into metres."""
    from agrnav.config import replace

    if cfg.local_box_half_m is not None:
        return cfg
    return replace(cfg, local_box_half_m=local_box_half_m(cfg, getattr(planner, "horizon_m", None)))


def fallback_occupancy(grid, observed: np.ndarray, with_predictions: np.ndarray, robot_m, keep_m: float
                        ) -> np.ndarray:
    """What the fallback plans on: the observed occupancy, plus the predicted voxels whose centres lie within
    `keep_m` (x-y) of the robot. Far predictions are what can wall the robot in, and it will see that space
    on its way; the near ones it would enter before seeing them settled. Modifies `observed` in place."""
    if keep_m <= 0:
        return observed
    near = _xy_disk(grid, robot_m, keep_m)
    if near is not None:
        box, disk = near
        observed[box] |= with_predictions[box] & disk[:, :, None]
    return observed


def _xy_disk(grid, robot_m, radius_m: float):
    """(x-y box of columns, bool disk over it): the columns whose centres lie within `radius_m` (x-y) of the
    robot; None when the box misses the grid."""
    c = np.asarray(robot_m, dtype=float).reshape(3)
    i0 = grid.world_to_index(c[None])[0]
    r = int(math.ceil(radius_m / grid.voxel_m))
    lo = np.maximum(i0[:2] - r, 0)
    hi = np.minimum(i0[:2] + r + 1, np.asarray(grid.shape[:2]))
    if np.any(hi <= lo):
        return None
    cx = grid.origin[0] + (np.arange(lo[0], hi[0]) + 0.5) * grid.voxel_m - c[0]
    cy = grid.origin[1] + (np.arange(lo[1], hi[1]) + 0.5) * grid.voxel_m - c[1]
    return (slice(lo[0], hi[0]), slice(lo[1], hi[1])), (cx[:, None] ** 2 + cy[None, :] ** 2) <= radius_m ** 2


def unseen_overhead(grid, known: np.ndarray, robot_m, radius_m: float, above_m: float) -> np.ndarray:
    """bool [X, Y, Z]: the never-observed voxels whose centres lie within `radius_m` (x-y) of the robot and
    at least `above_m` above the floor. A forward camera never sees the space right above itself, so a
    robot that drove under a crown would otherwise take off into it (EpisodeConfig.unseen_overhead_m)."""
    out = np.zeros(grid.shape, dtype=bool)
    k0 = int(math.ceil(above_m / grid.voxel_m - 0.5 - 1e-9))  # first layer whose centre is >= above_m
    near = _xy_disk(grid, robot_m, radius_m)
    if near is None or k0 >= grid.shape[2]:
        return out
    (bx, by), disk = near
    box = (bx, by, slice(max(k0, 0), None))
    out[box] = ~known[box] & disk[:, :, None]
    return out


class PlanningMaps:
    """Occupancy the planner sees, its inflation and its ESDF, refreshed only where they changed.

    A global dilation and distance transform of the 20 x 20 x 5 m map every second would cost
    more than the rest of the loop, so each refresh finds the bounding box of the voxels that
    changed since the last one and recomputes the ESDF there (EsdfMap.update_box, equal to a
    global recompute), and the inflation from the ESDF in the region it refreshed.
    """

    def __init__(self, grid, cfg: EpisodeConfig) -> None:
        from agrnav.mapping.esdf import EsdfMap

        self.grid = grid
        self.inflation_m = cfg.inflation_m
        self.local_box_half_m = local_box_half_m(cfg)
        self.unseen_overhead_m = cfg.unseen_overhead_m
        self.occupied = np.zeros(grid.shape, dtype=bool)
        self.esdf = EsdfMap(grid, self.occupied, cfg.esdf_max_distance_m)
        # The body's extent above its reference point and the map's sides and top as obstacles
        # (agrnav.mapping.inflation): the capsule of the body sphere, one rule for every margin.
        self.rise_m = cfg.body_rise_m
        self.offsets = body_offsets(cfg.inflation_m, grid.voxel_m, self.rise_m)
        self.walls = (wall_band(grid.shape, grid.voxel_m, cfg.inflation_m, self.rise_m) if cfg.map_walls
                      else np.zeros(grid.shape, dtype=bool))
        self.inflated = self.walls.copy()
        # Predicted voxels may carry a smaller margin than observed ones; then the observed ones are
        # kept apart (None: one margin for all, the inflation read off the ESDF alone).
        pm = cfg.inflation_m if cfg.prediction_inflation_m is None else min(cfg.prediction_inflation_m,
                                                                             cfg.inflation_m)
        self.prediction_margin_m = pm
        self.observed = np.zeros(grid.shape, dtype=bool) if pm < cfg.inflation_m else None
        self.pred_offsets = body_offsets(pm, grid.voxel_m, self.rise_m)
        # Predictions as a cost (EpisodeConfig.prediction_cost_per_s): the soft layer the search reads, and the
        # box it was last written in (cleared at the next write).
        self.prediction_cost_per_s = cfg.prediction_cost_per_s
        self.soft = None
        self._soft_box = None
        if not cfg.inflation_m + grid.voxel_m < cfg.esdf_max_distance_m:
            raise BadArgumentError(f"EpisodeConfig.esdf_max_distance_m: expected > inflation_m + map_voxel_m "
                                   f"({cfg.inflation_m + grid.voxel_m}), found {cfg.esdf_max_distance_m}")

    def refresh(self, occupied: np.ndarray, center_m=None, observed: np.ndarray | None = None) -> float:
        """Take the new occupancy (only inside the local box around `center_m`, when given; changes
        outside it wait for a later refresh nearer to them); returns the wall-clock seconds spent.

        `occupied` is everything the planner avoids (observed and predicted); `observed` the observed
        part alone (None: all of it observed). Observed voxels are inflated by `inflation_m`,
        predicted ones by `prediction_margin_m`."""
        t0 = time.perf_counter()
        shape = np.asarray(self.grid.shape)
        local = self.local_box(center_m)
        if local is None:
            return time.perf_counter() - t0
        b_lo, b_hi = local
        box = tuple(slice(a, b) for a, b in zip(b_lo, b_hi))
        diff = occupied[box] != self.occupied[box]
        if self.observed is not None:
            obs = occupied if observed is None else observed
            diff |= obs[box] != self.observed[box]
            self.observed[box] = obs[box]
        if not diff.any():
            return time.perf_counter() - t0
        ext = np.array([np.flatnonzero(diff.any(axis=tuple(a for a in range(3) if a != ax)))[[0, -1]]
                        for ax in range(3)])
        lo, hi = b_lo + ext[:, 0], b_lo + ext[:, 1] + 1
        self.occupied[box] = occupied[box]
        out_lo, out_hi = self.esdf.update_box(self.occupied, lo, hi)
        # Whole columns: with the body's rise a change at height z reaches the voxels below it.
        out_lo, out_hi = (*out_lo[:2], 0), (*out_hi[:2], int(shape[2]))
        region = tuple(slice(a, b) for a, b in zip(out_lo, out_hi))
        # Inflation read off the ESDF: its value is (centre-to-centre distance to the nearest
        # occupied voxel) - voxel / 2, so "within inflation_m of an occupied centre" is a threshold,
        # the same ball as `offsets`; valid because inflation_m < the ESDF cap (checked in __init__).
        if self.observed is None:
            self.inflated[region] = inflated_from_distance(self.esdf.distance[region], self.grid.voxel_m,
                                                           self.inflation_m, self.rise_m)
        else:  # the smaller margin from the ESDF of everything, the full one dilated from the observed part
            near = inflated_from_distance(self.esdf.distance[region], self.grid.voxel_m, self.prediction_margin_m,
                                          self.rise_m)
            pad = int(math.ceil(self.inflation_m / self.grid.voxel_m)) + 1
            p_lo = np.maximum(np.asarray(out_lo) - pad, 0)
            p_hi = np.minimum(np.asarray(out_hi) + pad, shape)
            grown = inflate(self.observed[tuple(slice(a, b) for a, b in zip(p_lo, p_hi))], self.grid.voxel_m,
                            self.inflation_m, self.rise_m)
            crop = tuple(slice(a - b, c - b) for a, c, b in zip(out_lo, out_hi, p_lo))
            self.inflated[region] = near | grown[crop]
        self.inflated[region] |= self.walls[region]
        return time.perf_counter() - t0

    def local_box(self, center_m) -> tuple[np.ndarray, np.ndarray] | None:
        """(lo, hi) voxel indices of the local box around `center_m` (x-y half size local_box_half_m, every
        z), the whole grid for None; None when the box misses the grid."""
        shape = np.asarray(self.grid.shape)
        if center_m is None:
            return np.zeros(3, dtype=np.int64), shape.copy()
        c = self.grid.world_to_index(np.asarray(center_m, dtype=float))
        h = int(math.ceil(self.local_box_half_m / self.grid.voxel_m))
        lo = np.array([max(c[0] - h, 0), max(c[1] - h, 0), 0])
        hi = np.array([min(c[0] + h + 1, shape[0]), min(c[1] + h + 1, shape[1]), shape[2]])
        return None if np.any(hi <= lo) else (lo, hi)

    def soft_cost(self, predicted: np.ndarray, center_m) -> np.ndarray:
        """float32 [X, Y, Z]: `prediction_cost_per_s` on the voxels within the prediction margin (the rule of
        `refresh`: the capsule of `prediction_margin_m`) of a `predicted` voxel inside the local box around
        `center_m`, 0 elsewhere and on the voxels the last refresh blocked (walls stay walls). Call after
        `refresh`; the array is reused (overwritten by the next call)."""
        if self.soft is None:
            self.soft = np.zeros(self.grid.shape, dtype=np.float32)
        if self._soft_box is not None:
            self.soft[self._soft_box] = 0.0
            self._soft_box = None
        box = self.local_box(center_m)
        if box is None:
            return self.soft
        lo, hi = box
        hit = predicted[tuple(slice(a, b) for a, b in zip(lo, hi))]
        if not hit.any():
            return self.soft
        # Only the predicted voxels' bounding box, grown by the margin in x-y (whole columns: the rise).
        ext = np.array([np.flatnonzero(hit.any(axis=tuple(a for a in range(3) if a != ax)))[[0, -1]]
                        for ax in range(3)])
        pad = int(math.ceil(self.prediction_margin_m / self.grid.voxel_m)) + 1
        shape = np.asarray(self.grid.shape)
        r_lo = np.maximum(lo + ext[:, 0] - pad, 0)
        r_hi = np.minimum(lo + ext[:, 1] + pad + 1, shape)
        r_lo[2], r_hi[2] = 0, shape[2]
        region = tuple(slice(a, b) for a, b in zip(r_lo, r_hi))
        src = np.zeros(tuple(r_hi - r_lo), dtype=bool)
        s_lo, s_hi = np.maximum(lo, r_lo), np.minimum(hi, r_hi)
        src[tuple(slice(a - c, b - c) for a, b, c in zip(s_lo, s_hi, r_lo))] = \
            predicted[tuple(slice(a, b) for a, b in zip(s_lo, s_hi))]
        grown = inflate(src, self.grid.voxel_m, self.prediction_margin_m, self.rise_m) & ~self.inflated[region]
        self.soft[region] = np.where(grown, np.float32(self.prediction_cost_per_s), np.float32(0.0))
        self._soft_box = region
        return self.soft

    def blocked(self, points_m: np.ndarray, occupied: np.ndarray | None = None,
                observed: np.ndarray | None = None) -> bool:
        """Whether any point [N, 3] is blocked by the rule of `refresh` (an occupied voxel or the map's
        sides or top within the body's inflation).

        With `occupied` given, tests against that grid directly (the body's offsets around each point,
        no dilation of the map); otherwise against the inflation of the last refresh. With a smaller
        prediction margin, `observed` (the observed part of `occupied`) gets the full radius and the
        rest the prediction margin, as in `refresh`.
        """
        if len(points_m) == 0:
            return False
        shape = np.asarray(self.grid.shape)
        ijk = self.grid.world_to_index(points_m)
        inside = self.grid.contains_index(ijk)
        if occupied is None:
            return bool(self.inflated[tuple(ijk[inside].T)].any())
        if self.walls[tuple(ijk[inside].T)].any():
            return True
        full = occupied if (self.observed is None or observed is None) else observed
        cand = (ijk[:, None, :] + self.offsets[None, :, :]).reshape(-1, 3)
        cand = cand[np.all((cand >= 0) & (cand < shape), axis=1)]
        if full[tuple(cand.T)].any():
            return True
        if full is occupied:
            return False
        cand = (ijk[:, None, :] + self.pred_offsets[None, :, :]).reshape(-1, 3)
        cand = cand[np.all((cand >= 0) & (cand < shape), axis=1)]
        return bool(occupied[tuple(cand.T)].any())


class PredictionState:
    """The method's prediction layer, written by its update rule (agrnav.mapping.prediction_update)."""

    def __init__(self, grid, rule: str, robot_radius_m: float, observed_free_wins: bool = True) -> None:
        from agrnav.mapping.prediction_update import PredictionLayer, PredictionUpdateConfig

        self.layer = PredictionLayer(grid)
        self.rule = rule
        self.observed_free_wins = observed_free_wins
        self.cfg = PredictionUpdateConfig(robot_radius_m=robot_radius_m)

    def apply(self, wp, omap, robot_p, expire_frames: int | None = None) -> None:
        """Write one window prediction by the update rule; with `expire_frames`, predictions that no
        call renewed within that many map frames are dropped first."""
        from agrnav.mapping.prediction_update import merge_update, query_update

        if expire_frames is not None:
            self.layer.expire(omap.frame_count - int(expire_frames))
        update = query_update if self.rule == "query" else merge_update
        update(omap, self.layer, wp.window, wp.occupied, wp.classes, robot_pos_m=np.asarray(robot_p, dtype=float),
               cfg=self.cfg)

    def know_world(self, oracle) -> None:
        """Fill the layer with the oracle's whole world (WorldOracle), stamped before any observation."""
        occ, cls, ground = oracle.known_world(self.layer.grid)
        self.layer.write_all(occ, cls, ground, frame=0)

    def combined(self, omap, observed: np.ndarray | None = None) -> np.ndarray:
        """Observed blocked or predicted (see combined_occupancy); `observed` = `omap.blocked()` when
        the caller has it already."""
        from agrnav.mapping.prediction_update import combined_occupancy

        occ = combined_occupancy(omap, self.layer, observed)
        if self.observed_free_wins:
            # A network fed only occupied voxels guesses obstacles in space the robot has seen empty;
            # in a static, noise-free world that observation is the truth, whenever it was made.
            occ &= ~omap.free_observed()
        return occ

    def ground_class(self, omap) -> np.ndarray:
        from agrnav.mapping.prediction_update import combined_ground_class

        return combined_ground_class(omap, self.layer)

    @property
    def predicted(self) -> np.ndarray:
        return self.layer.occupied


def prediction_expiry_frames(cfg: EpisodeConfig) -> int | None:
    """`EpisodeConfig.prediction_expiry_s` in camera frames (None: predictions never expire)."""
    if cfg.prediction_expiry_s is None:
        return None
    return int(math.ceil(cfg.prediction_expiry_s / cfg.camera_period_s - 1e-9))


def planning_map(maps: PlanningMaps, omap, prediction: PredictionState | None, speed_compensation: bool,
                 center_m) -> tuple[object, np.ndarray, np.ndarray, float]:
    """(pmap, occupancy, observed, ESDF seconds): refresh `maps` around `center_m` from the observed map
    `omap` and the method's `prediction` layer (None for a method without one) and return the PlanningMap
    the planner reads, with the occupancy it avoids (observed blocked or predicted), the observed part
    alone and the wall-clock seconds the ESDF took. A method with speed compensation also reads the
    floor classes (observed, else predicted). One rule for the simulator's replans and `agrnav replay`."""
    from agrnav.planning.map_view import PlanningMap

    observed = omap.blocked()
    occ = prediction.combined(omap, observed) if prediction is not None else observed
    if maps.unseen_overhead_m is not None and center_m is not None:
        # Above the body's reach from where it is now (its lowest point + the drive-under clearance), so the
        # robot's own, unseen, position is never inside an obstacle.
        above = float(np.asarray(center_m, dtype=float).reshape(3)[2]) + DRIVE_UNDER_CLEARANCE_M
        unseen = unseen_overhead(maps.grid, omap.known(), center_m, maps.unseen_overhead_m, above)
        observed = observed | unseen  # as observed obstacles: the full margin, and the fallback keeps them
        occ = occ | unseen
    soft = None
    if prediction is not None and maps.prediction_cost_per_s is not None:
        # Predictions as a cost: the walls and the ESDF are the observed map's, the predictions a soft layer.
        t_esdf = maps.refresh(observed, center_m)
        soft = maps.soft_cost(occ & ~observed, center_m)
    else:
        split = prediction is not None and maps.observed is not None  # predictions have their own margin
        t_esdf = maps.refresh(occ, center_m, observed if split else None)
    ground_cls = None
    if speed_compensation:
        ground_cls = prediction.ground_class(omap) if prediction is not None else omap.ground_class
    return PlanningMap(maps.grid, maps.inflated, maps.esdf, ground_cls, soft), occ, observed, t_esdf


def fallback_planning_map(maps_obs: PlanningMaps | None, grid, cfg: EpisodeConfig, omap, occupancy: np.ndarray,
                          observed: np.ndarray, robot_m, speed_compensation: bool
                          ) -> tuple[PlanningMaps, object, float]:
    """(maps_obs, pmap, ESDF seconds): the prediction fallback's map (EpisodeConfig.prediction_fallback):
    the observed occupancy plus the predictions within `fallback_keep_m` of the robot (`fallback_occupancy`),
    in its own PlanningMaps (built, and refreshed everywhere, on the first call: pass None then; later
    refreshed around the robot). `occupancy` and `observed` are `planning_map`'s; neither is modified."""
    from agrnav.planning.map_view import PlanningMap

    first = maps_obs is None
    if first:
        maps_obs = PlanningMaps(grid, cfg)
    keep = cfg.fallback_keep_m
    occ_fb = fallback_occupancy(grid, observed.copy() if keep > 0 else observed, occupancy, robot_m, keep)
    t_esdf = maps_obs.refresh(occ_fb, None if first else robot_m)
    ground_obs = omap.ground_class if speed_compensation else None
    return maps_obs, PlanningMap(grid, maps_obs.inflated, maps_obs.esdf, ground_obs), t_esdf
