"""Writing a local scene-completion prediction into the global map: merge (O(N)) versus query (O(M)).

AGRNav paper, section III-B ("query-based map update"): instead of merging the whole predicted
grid into the map voxel by voxel, as OPNet does (Wang et al. 2021; docs/facts.md section 4), only the
free map voxels inside the prediction window query the predicted-occupied set, so the update costs
O(M), M the number of predicted-occupied voxels, not O(N) over the map. Both are implemented here
and give identical layers (tested on random maps):

- `merge_update`: resamples the whole predicted window onto the whole map grid and combines it with
  the observed map over every voxel: O(N), N = voxels of the map.
- `query_update`: clears the map box under the window (to replace the previous prediction) and
  lets only the predicted-occupied window voxels write their map voxels, through per-axis index
  tables between the window and the map (O(X + Y + Z) to build): O(M), M = map voxels under the
  window, independent of the map's size and of how much of it earlier predictions covered.

Resampling: a map voxel takes the prediction of the window voxel that contains its centre (GridSpec
floor rule), so windows of another voxel size (0.2 m window over a 0.1 m map) or not aligned with
the map work the same way. Predictions live in a `PredictionLayer`, kept apart from the observed
map. Rules of one update (this project's rules, tested):
1. the new prediction replaces the previous one for every map voxel whose centre lies in the window;
2. a voxel observed occupied never takes a prediction (it is occupied anyway; "only free voxels
   query"); with `respect_observed_free`, nor does a voxel observed free in the latest frame;
3. nothing is predicted within `robot_radius_m` (centre distance) of the robot, which cannot stand
   inside an obstacle;
4. each predicted voxel remembers the map frame it was written in; `combined_occupancy` lets any
   later free observation of the voxel win over it;
5. NaN/Inf in the prediction or the robot position raise before anything is written (docs/bad_inputs.md row 11).
Semantic classes of predicted voxels are kept (`classes`, 255 = none) and the window's ground layer
gives a predicted ground class per map column (`ground_class`) for speed compensation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.grid import GridSpec
from agrnav.mapping.occupancy import OccupancyMap

NO_CLASS = 255


@dataclass(frozen=True)
class PredictionUpdateConfig:
    """Rules for writing a prediction window into the map."""

    respect_observed_free: bool = field(
        default=True, metadata={"help": "never predict occupied on voxels observed free in the latest frame"})
    robot_radius_m: float = field(
        default=0.3, metadata={"help": "no predicted obstacle within this distance of the robot position (m)"})
    ground_z_m: float = field(
        default=-0.1, metadata={"help": "height (m) whose window layer gives the predicted ground class of a column "
                                        "(the simulator window's floor layer spans -0.2..0 m)"})
    occupied_probability: float = field(
        default=0.5, metadata={"help": "float predictions above this count as occupied (bool input is used as is)"})

    def __post_init__(self) -> None:
        if not isinstance(self.respect_observed_free, bool):
            raise BadConfigError(f"PredictionUpdateConfig.respect_observed_free: expected bool, found "
                                 f"{self.respect_observed_free!r}")
        for name in ("robot_radius_m", "ground_z_m", "occupied_probability"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise BadConfigError(f"PredictionUpdateConfig.{name}: expected a finite number, found {v!r}")
        if self.robot_radius_m < 0:
            raise BadConfigError(f"PredictionUpdateConfig.robot_radius_m: expected >= 0, found {self.robot_radius_m}")


@dataclass(frozen=True)
class UpdateReport:
    """What one update did: voxels set, previous predictions replaced, window voxels predicted occupied."""

    n_window_occupied: int
    n_set: int
    n_replaced: int


class PredictionLayer:
    """Predicted occupancy, classes and ground classes on the map grid, apart from observations."""

    def __init__(self, grid: GridSpec) -> None:
        if not isinstance(grid, GridSpec):
            raise BadArgumentError(f"grid: expected a GridSpec, found {type(grid).__name__}")
        self.grid = grid
        self._occ = np.zeros(grid.shape, dtype=bool)
        self._cls = np.full(grid.shape, NO_CLASS, dtype=np.uint8)
        self._stamp = np.zeros(grid.shape, dtype=np.int32)
        self._ground = np.full(grid.shape[:2], NO_CLASS, dtype=np.uint8)
        # Predicted voxels per map column, so that clearing a window skips the empty columns.
        self._col_count = np.zeros(grid.shape[:2], dtype=np.int32)
        self._centers = tuple(grid.axis_centers_m(a) for a in range(3))

    @staticmethod
    def _ro(a: np.ndarray) -> np.ndarray:
        v = a.view()
        v.flags.writeable = False
        return v

    @property
    def occupied(self) -> np.ndarray:
        """bool [X, Y, Z]: predicted occupied (read-only)."""
        return self._ro(self._occ)

    @property
    def classes(self) -> np.ndarray:
        """uint8 [X, Y, Z]: class of predicted-occupied voxels, 255 elsewhere (read-only)."""
        return self._ro(self._cls)

    @property
    def stamp(self) -> np.ndarray:
        """int32 [X, Y, Z]: map frame in which each predicted voxel was written (meaningful where occupied)."""
        return self._ro(self._stamp)

    @property
    def ground_class(self) -> np.ndarray:
        """uint8 [X, Y]: predicted ground class per column, 255 = none (read-only)."""
        return self._ro(self._ground)

    @property
    def num_predicted(self) -> int:
        return int(np.count_nonzero(self._occ))

    def write_all(self, occupied, classes, ground_class, frame: int = 0) -> None:
        """Replace the whole layer (a prediction of the entire map, e.g. a ground-truth oracle):
        bool [X, Y, Z] occupied, uint8 [X, Y, Z] classes (kept where occupied), uint8 [X, Y] ground
        classes (255 = none), all stamped with map frame `frame`."""
        occ = self.grid.with_shape_check(np.asarray(occupied, dtype=bool), "occupied")
        cls = self.grid.with_shape_check(np.asarray(classes, dtype=np.uint8), "classes")
        ground = np.asarray(ground_class, dtype=np.uint8)
        if ground.shape != self.grid.shape[:2]:
            raise BadArgumentError(f"ground_class: expected shape {self.grid.shape[:2]}, found {ground.shape}")
        self._occ[...] = occ
        self._cls[...] = np.where(occ, cls, NO_CLASS)
        self._stamp[...] = int(frame)
        self._ground[...] = ground
        self._col_count[...] = occ.sum(axis=2)

    def clear(self) -> None:
        self._occ[...] = False
        self._cls[...] = NO_CLASS
        self._ground[...] = NO_CLASS
        self._col_count[...] = 0

    def expire(self, before_frame: int) -> int:
        """Drop the predicted voxels written before map frame `before_frame` and not written again since
        (a prediction no later network call renewed); returns how many. Ground classes are kept: they
        only raise a speed, never block."""
        old = self._occ & (self._stamp < int(before_frame))
        n = int(np.count_nonzero(old))
        if n:
            self._occ[old] = False
            self._cls[old] = NO_CLASS
            self._col_count -= old.sum(axis=2, dtype=np.int32)
        return n


# ----- shared preparation: validation and the per-axis index tables ------------------------------

@dataclass(frozen=True)
class _Prepared:
    occ: np.ndarray          # bool window [Wx, Wy, Wz]
    cls: np.ndarray          # uint8 window
    w_of: tuple              # per map axis: int64 [n] window index of each map index, -1 outside
    lo: tuple                # per window axis: int64 [w]: first map index whose centre lies in w
    hi: tuple                # per window axis: int64 [w]: one past the last
    d2: tuple                # per map axis: float64 [n] squared distance of the centre to the robot
    r2: float
    ground_k: int            # window layer of the ground class, -1 when the window misses ground_z_m
    frame: int


@numba.njit(cache=True)
def _axis_tables(centers, w_origin, w_voxel, n):
    """Per axis: window index of each map centre (-1 outside) and each window index's run [lo, hi) of map indices."""
    m = centers.shape[0]
    w_of = np.empty(m, dtype=np.int64)
    lo = np.zeros(n, dtype=np.int64)
    hi = np.zeros(n, dtype=np.int64)
    # w is non-decreasing in the map index, so each window index owns a contiguous run of it.
    below = 0  # map indices whose centre lies below window index 0
    for i in range(m):
        w = int(math.floor((centers[i] - w_origin) / w_voxel))  # GridSpec.world_to_index's arithmetic
        if w < 0:
            below = i + 1
        w_of[i] = w if 0 <= w < n else -1
    for a in range(n):
        lo[a] = below
        hi[a] = below
    for i in range(m):
        w = w_of[i]
        if w >= 0:
            if hi[w] == lo[w]:
                lo[w] = i
            hi[w] = i + 1
    # Window indices that hold no map centre get an empty run at the right place (kept sorted).
    last = below
    for a in range(n):
        if hi[a] == lo[a]:
            lo[a] = last
            hi[a] = last
        else:
            last = hi[a]
    return w_of, lo, hi


def _window_tables(map_grid: GridSpec, window: GridSpec, axis: int, centers: np.ndarray):
    return _axis_tables(centers, float(window.origin_m[axis]), float(window.voxel_m), int(window.shape[axis]))


def _prepare(occ_map, layer, window_grid, pred_occ, pred_cls, robot_pos_m, cfg) -> _Prepared:
    if not isinstance(occ_map, OccupancyMap):
        raise BadArgumentError(f"occ_map: expected an OccupancyMap, found {type(occ_map).__name__}")
    if not isinstance(layer, PredictionLayer):
        raise BadArgumentError(f"layer: expected a PredictionLayer, found {type(layer).__name__}")
    if layer.grid != occ_map.grid:
        raise BadArgumentError(f"layer.grid: expected the map's grid {occ_map.grid}, found {layer.grid}")
    if not isinstance(window_grid, GridSpec):
        raise BadArgumentError(f"window_grid: expected a GridSpec, found {type(window_grid).__name__}")
    if not isinstance(cfg, PredictionUpdateConfig):
        raise BadArgumentError(f"cfg: expected a PredictionUpdateConfig, found {type(cfg).__name__}")
    p = np.asarray(pred_occ)
    if p.shape != window_grid.shape:
        raise BadArgumentError(f"pred_occ: expected the window's shape {window_grid.shape}, found {p.shape}")
    if p.dtype == np.bool_:
        occ = p
    elif np.issubdtype(p.dtype, np.integer):
        occ = p != 0
    elif np.issubdtype(p.dtype, np.floating):
        if not np.all(np.isfinite(p)):
            n_bad = int(np.count_nonzero(~np.isfinite(p)))
            raise BadArgumentError(f"pred_occ: expected finite values, found {n_bad} NaN or Inf "
                                   f"(the map was not changed)")
        occ = p > cfg.occupied_probability
    else:
        raise BadArgumentError(f"pred_occ: expected bool, integer or float, found dtype {p.dtype}")
    if pred_cls is None:
        cls = np.full(window_grid.shape, NO_CLASS, dtype=np.uint8)  # occupied, class unknown
    else:
        c = np.asarray(pred_cls)
        if c.shape != window_grid.shape:
            raise BadArgumentError(f"pred_cls: expected the window's shape {window_grid.shape}, found {c.shape}")
        if np.issubdtype(c.dtype, np.floating):
            if not np.all(np.isfinite(c)):
                raise BadArgumentError("pred_cls: expected finite values, found NaN or Inf (the map was not changed)")
            if not np.all(c == np.round(c)):
                raise BadArgumentError("pred_cls: expected whole class numbers, found fractions")
        elif not np.issubdtype(c.dtype, np.integer):
            raise BadArgumentError(f"pred_cls: expected integer classes, found dtype {c.dtype}")
        if c.size and (c.min() < 0 or c.max() > 255):
            raise BadArgumentError(f"pred_cls: expected classes in 0..255, found {c.min()}..{c.max()}")
        cls = c.astype(np.uint8)
    r = np.asarray(robot_pos_m, dtype=float) if robot_pos_m is not None else None
    if r is None or r.shape != (3,) or not np.all(np.isfinite(r)):
        raise BadArgumentError(f"robot_pos_m: expected 3 finite numbers, found {robot_pos_m!r}")
    g = occ_map.grid
    centers = layer._centers
    tables = [_window_tables(g, window_grid, a, centers[a]) for a in range(3)]
    d2 = tuple((centers[a] - r[a]) ** 2 for a in range(3))
    gk = int(math.floor((cfg.ground_z_m - window_grid.origin_m[2]) / window_grid.voxel_m))
    if not 0 <= gk < window_grid.shape[2]:
        gk = -1
    return _Prepared(np.ascontiguousarray(occ), np.ascontiguousarray(cls),
                     tuple(t[0] for t in tables), tuple(t[1] for t in tables), tuple(t[2] for t in tables),
                     d2, float(cfg.robot_radius_m) ** 2, gk, occ_map.frame_count)


# ----- (a) merge: O(N) over the whole map -------------------------------------------------------

def merge_update(occ_map: OccupancyMap, layer: PredictionLayer, window_grid: GridSpec, pred_occ, pred_cls=None,
                 robot_pos_m=None, cfg: PredictionUpdateConfig | None = None) -> UpdateReport:
    """Resample the whole prediction onto the whole map grid and combine it with the observations."""
    cfg = PredictionUpdateConfig() if cfg is None else cfg
    pp = _prepare(occ_map, layer, window_grid, pred_occ, pred_cls, robot_pos_m, cfg)
    wx, wy, wz = pp.w_of
    inside = (wx >= 0)[:, None, None] & (wy >= 0)[None, :, None] & (wz >= 0)[None, None, :]
    ix = np.ix_(np.maximum(wx, 0), np.maximum(wy, 0), np.maximum(wz, 0))
    pred_full = pp.occ[ix] & inside
    cls_full = pp.cls[ix]
    allowed = ~occ_map.occupied()
    if cfg.respect_observed_free:
        allowed &= ~occ_map.free_observed_last_frame()
    d2 = pp.d2[0][:, None, None] + pp.d2[1][None, :, None] + pp.d2[2][None, None, :]
    allowed &= ~(d2 <= pp.r2)
    new = pred_full & allowed
    n_replaced = int(np.count_nonzero(layer._occ & inside))
    layer._occ = np.where(inside, new, layer._occ)
    layer._cls = np.where(inside, np.where(new, cls_full, np.uint8(NO_CLASS)), layer._cls).astype(np.uint8)
    layer._stamp = np.where(new, np.int32(pp.frame), layer._stamp).astype(np.int32)
    layer._col_count = np.count_nonzero(layer._occ, axis=2).astype(np.int32)
    if pp.ground_k >= 0:
        col_in = (wx >= 0)[:, None] & (wy >= 0)[None, :]
        ixy = np.ix_(np.maximum(wx, 0), np.maximum(wy, 0))
        gocc = pp.occ[:, :, pp.ground_k][ixy]
        gcls = pp.cls[:, :, pp.ground_k][ixy]
        gpred = np.where(gocc, gcls, np.uint8(NO_CLASS))
        layer._ground = np.where(col_in, gpred, layer._ground).astype(np.uint8)
    return UpdateReport(int(np.count_nonzero(pp.occ)), int(np.count_nonzero(new)), n_replaced)


# ----- (b) query: O(M) through index tables -----------------------------------------------------

@numba.njit(cache=True)
def _query_kernel(x0, x1, y0, y1, z0, z1, wocc, wcls, xlo, xhi, ylo, yhi, zlo, zhi,
                  dx2, dy2, dz2, r2, log_odds, l_occ, free_stamp, frame, respect,
                  l_occ_arr, l_cls, l_stamp, col_count, ny, nz):
    """Replace the layer inside the window; returns (n_replaced, n_set).

    [x0, x1) x [y0, y1) x [z0, z1) is the map box whose centres lie in the window (the union of the
    runs), cleared first: O(window), whatever the size of the map or of the earlier predictions.
    `log_odds > l_occ` alone means observed occupied: OccupancyConfig keeps the prior below the
    threshold, so a never-observed voxel never passes it.
    """
    n_replaced = 0
    for i in range(x0, x1):
        for j in range(y0, y1):
            if col_count[i, j] == 0:
                continue  # most columns hold no prediction: one read instead of a column scan
            base = (i * ny + j) * nz
            cleared = 0
            for k in range(z0, z1):
                if l_occ_arr[base + k]:
                    l_occ_arr[base + k] = False
                    l_cls[base + k] = 255
                    cleared += 1
            col_count[i, j] -= cleared
            n_replaced += cleared
    n_set = 0
    # Predicted-occupied window voxels query the map voxels whose centres they hold; window
    # voxels that hold no map centre (outside the map, or below its floor) are not visited.
    for a in range(wocc.shape[0]):
        if xlo[a] == xhi[a]:
            continue
        for b in range(wocc.shape[1]):
            if ylo[b] == yhi[b]:
                continue
            for c in range(wocc.shape[2]):
                if zlo[c] == zhi[c] or not wocc[a, b, c]:
                    continue
                cl = wcls[a, b, c]
                for i in range(xlo[a], xhi[a]):
                    for j in range(ylo[b], yhi[b]):
                        base = (i * ny + j) * nz
                        for k in range(zlo[c], zhi[c]):
                            f = base + k
                            if log_odds[f] > l_occ:
                                continue  # observed occupied: it does not query
                            if respect and free_stamp[f] == frame:
                                continue  # observed free in the latest frame
                            if dx2[i] + dy2[j] + dz2[k] <= r2:
                                continue  # inside the robot
                            l_occ_arr[f] = True
                            l_cls[f] = cl
                            l_stamp[f] = frame
                            col_count[i, j] += 1
                            n_set += 1
    return n_replaced, n_set


@numba.njit(cache=True)
def _ground_kernel(wocc2, wcls2, xlo, xhi, ylo, yhi, ground):
    for a in range(wocc2.shape[0]):
        for b in range(wocc2.shape[1]):
            v = wcls2[a, b] if wocc2[a, b] else 255
            for i in range(xlo[a], xhi[a]):
                for j in range(ylo[b], yhi[b]):
                    ground[i, j] = v


def query_update(occ_map: OccupancyMap, layer: PredictionLayer, window_grid: GridSpec, pred_occ, pred_cls=None,
                 robot_pos_m=None, cfg: PredictionUpdateConfig | None = None) -> UpdateReport:
    """The paper's update: only map voxels inside the window, and only where predicted occupied, are touched."""
    cfg = PredictionUpdateConfig() if cfg is None else cfg
    pp = _prepare(occ_map, layer, window_grid, pred_occ, pred_cls, robot_pos_m, cfg)
    (xlo, ylo, zlo), (xhi, yhi, zhi) = pp.lo, pp.hi
    n_new = int(np.count_nonzero(pp.occ))
    ny, nz = occ_map.grid.shape[1], occ_map.grid.shape[2]
    n_replaced, n_set = _query_kernel(
        xlo[0], xhi[-1], ylo[0], yhi[-1], zlo[0], zhi[-1], pp.occ, pp.cls, xlo, xhi, ylo, yhi, zlo, zhi,
        pp.d2[0], pp.d2[1], pp.d2[2], pp.r2,
        occ_map.log_odds.reshape(-1), np.float32(occ_map.cfg.l_occupied),
        occ_map.free_stamp.reshape(-1), np.int32(pp.frame),
        cfg.respect_observed_free and pp.frame > 0,  # stamps start at 0: frame 0 observed nothing
        layer._occ.reshape(-1), layer._cls.reshape(-1), layer._stamp.reshape(-1), layer._col_count, ny, nz)
    if pp.ground_k >= 0:
        _ground_kernel(np.ascontiguousarray(pp.occ[:, :, pp.ground_k]), np.ascontiguousarray(pp.cls[:, :, pp.ground_k]),
                       xlo, xhi, ylo, yhi, layer._ground)
    return UpdateReport(n_new, int(n_set), int(n_replaced))


# ----- what the planner reads -----------------------------------------------------------------

def combined_occupancy(occ_map: OccupancyMap, layer: PredictionLayer, observed: np.ndarray | None = None
                       ) -> np.ndarray:
    """bool [X, Y, Z] for planning: observed blocked (occupancy policy applied), or predicted occupied
    and not observed free since the prediction was written. `observed`: `occ_map.blocked()` when the
    caller already has it (not modified)."""
    if layer.grid != occ_map.grid:
        raise BadArgumentError(f"layer.grid: expected the map's grid {occ_map.grid}, found {layer.grid}")
    later_free = occ_map.free_stamp > layer._stamp
    return (occ_map.blocked() if observed is None else observed) | (layer._occ & ~later_free)


def combined_ground_class(occ_map: OccupancyMap, layer: PredictionLayer) -> np.ndarray:
    """uint8 [X, Y]: the observed ground class where known, else the predicted one (255 = neither)."""
    obs = occ_map.ground_class
    return np.where(obs != NO_CLASS, obs, layer._ground).astype(np.uint8)
