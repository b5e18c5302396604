"""The robot-centred perception window: map -> network input, network output -> map resolution.

AGRNav paper, section III-A and Fig. 2: SCONet completes the scene in a local window around the
robot from the occupancy it has observed. The window (CONTRACTS.md) is 64 x 64 x 16 voxels of
0.2 m, x-y centred on the robot, z from -0.2 m (layer 0 = the floor slab) to 3.0 m. The navigation
map is finer (0.1 m) and starts at z = 0, so we snap the window's x-y origin to a lattice of window
voxels anchored at the map's origin: every window voxel above layer 0 is then exactly a k x k x k
block of map voxels (k = 2), always the same block for the same place, and the
resampling both ways is exact (a window voxel is occupied when any voxel of its block is; a
predicted window voxel occupies its whole block). Layer 0 lies below the map; its input is the
floor we have seen (the columns whose ground the map knows) and its output is the floor's class,
which is what the semantic speed compensation reads. Window voxels outside the map are unknown
(input 0) and their predictions are dropped.

Pure functions over numpy arrays; the caller's arrays are never modified.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec


@dataclass(frozen=True)
class WindowPrediction:
    """One network output over its window, with when its input was taken and what it cost."""

    window: GridSpec             # the window the network saw
    occupied: np.ndarray         # bool [window shape]
    classes: np.ndarray          # uint8 [window shape] (255 = occupied without semantics)
    input: np.ndarray            # bool [window shape]: what the network was given
    started_s: float             # sim time the input was taken
    wall_s: float                # wall-clock time of the network call
    free: np.ndarray | None = None  # bool [window shape]: the second input channel, when given
    coarse: np.ndarray | None = None  # bool [network window]: the network-resolution occupancy, when the
    #                                   prediction was resampled to the map (`window` is then the finer grid)


@dataclass(frozen=True)
class MapBlock:
    """A window prediction resampled to the map: the block [lo_ijk, hi_ijk) of the map grid it covers."""

    lo_ijk: np.ndarray           # int64 [3], inclusive
    hi_ijk: np.ndarray           # int64 [3], exclusive
    occupied: np.ndarray         # bool [hi - lo] at map resolution (z >= 0 part of the window)
    classes: np.ndarray          # uint8 [hi - lo]
    floor_class: np.ndarray      # uint8 [hi - lo][:2]: predicted class of the floor layer (0 = none)


def _whole_ratio(coarse_m: float, fine_m: float) -> int | None:
    """coarse_m / fine_m when it is a whole number >= 1, else None."""
    ratio = coarse_m / fine_m
    k = int(round(ratio))
    return k if k >= 1 and abs(ratio - k) <= 1e-9 else None


def block_factor(map_grid: GridSpec, window_voxel_m: float) -> int:
    k = _whole_ratio(window_voxel_m, map_grid.voxel_m)
    if k is None:
        raise BadArgumentError(f"window_voxel_m: expected a whole multiple of the map voxel {map_grid.voxel_m}, "
                               f"found {window_voxel_m}")
    return k


def window_grid(map_grid: GridSpec, center_xy_m, window_voxel_m: float, shape, z_min_m: float) -> GridSpec:
    """The window around `center_xy_m`, its x-y origin snapped to the lattice of window voxels
    anchored at the map's origin (see module doc).

    Snapping to the window's own lattice, not the finer map's, keeps every window voxel on the same
    k x k block of map voxels wherever the robot is: snapped to the map lattice, the blocks shifted by
    one map voxel as the robot moved, and a predicted obstacle was written one map voxel wider or
    narrower from one prediction to the next. The robot is then within half a window voxel of the
    window's centre.
    """
    k = block_factor(map_grid, window_voxel_m)  # refuse windows that are not whole blocks of the map
    c = np.asarray(center_xy_m, dtype=float).reshape(-1)[:2]
    shape = tuple(int(n) for n in shape)
    want = c - np.asarray(shape[:2]) * window_voxel_m / 2.0
    blocks = np.round((want - map_grid.origin[:2]) / window_voxel_m).astype(np.int64)
    origin_xy = map_grid.origin[:2] + blocks * k * map_grid.voxel_m
    return GridSpec((float(origin_xy[0]), float(origin_xy[1]), float(z_min_m)), window_voxel_m, shape)


def _map_block(map_grid: GridSpec, window: GridSpec, k: int, z_layer0: int):
    """Map-index box covered by window layers >= z_layer0 (unclipped): lo [3], and window shape."""
    lo_xy = np.round((window.origin[:2] - map_grid.origin[:2]) / map_grid.voxel_m).astype(np.int64)
    lo_z = int(round((window.origin[2] + z_layer0 * window.voxel_m - map_grid.origin[2]) / map_grid.voxel_m))
    return np.array([lo_xy[0], lo_xy[1], lo_z], dtype=np.int64)


def _floor_layers(map_grid: GridSpec, window: GridSpec) -> int:
    """Number of window layers below the map's floor (z < map origin z)."""
    n = int(round((map_grid.origin[2] - window.origin[2]) / window.voxel_m))
    return max(0, min(n, window.shape[2]))


def _block_any(map_grid: GridSpec, grid3d: np.ndarray, window: GridSpec) -> np.ndarray:
    """bool [wx, wy, wz - nf]: for each window voxel above the floor layers, whether any map voxel of
    its k x k x k block is set in `grid3d` (map voxels outside the map count as unset)."""
    k = block_factor(map_grid, window.voxel_m)
    nf = _floor_layers(map_grid, window)
    lo = _map_block(map_grid, window, k, nf)
    wx, wy, wz = window.shape
    full = np.array([wx * k, wy * k, (wz - nf) * k], dtype=np.int64)
    src_lo = np.maximum(lo, 0)
    src_hi = np.minimum(lo + full, np.asarray(map_grid.shape))
    block = np.zeros(tuple(full), dtype=bool)
    if np.all(src_hi > src_lo):
        dst = tuple(slice(a - b, c - b) for a, c, b in zip(src_lo, src_hi, lo))
        block[dst] = grid3d[tuple(slice(a, c) for a, c in zip(src_lo, src_hi))]
    # [wx*k, wy*k, wz'*k] -> [wx, k, wy, k, wz', k] -> any over the k axes
    return block.reshape(wx, k, wy, k, wz - nf, k).any(axis=(1, 3, 5))


def _floor_any(map_grid: GridSpec, grid2d: np.ndarray, window: GridSpec) -> np.ndarray:
    """bool [wx, wy]: whether any map column of a window column's k x k block is set in `grid2d`."""
    k = block_factor(map_grid, window.voxel_m)
    lo = _map_block(map_grid, window, k, 0)[:2]
    wx, wy = window.shape[:2]
    full = np.array([wx * k, wy * k], dtype=np.int64)
    src_lo = np.maximum(lo, 0)
    src_hi = np.minimum(lo + full, np.asarray(map_grid.shape[:2]))
    fb = np.zeros(tuple(full), dtype=bool)
    if np.all(src_hi > src_lo):
        fb[src_lo[0] - lo[0]:src_hi[0] - lo[0], src_lo[1] - lo[1]:src_hi[1] - lo[1]] = \
            grid2d[src_lo[0]:src_hi[0], src_lo[1]:src_hi[1]]
    return fb.reshape(wx, k, wy, k).any(axis=(1, 3))


def _by_layers(map_grid: GridSpec, window: GridSpec, above: np.ndarray, floor_xy: np.ndarray | None) -> np.ndarray:
    out = np.zeros(window.shape, dtype=bool)
    nf = _floor_layers(map_grid, window)
    out[:, :, nf:] = above
    if nf and floor_xy is not None:
        out[:, :, :nf] = floor_xy[:, :, None]
    return out


def _known_floor(map_grid: GridSpec, known_floor_xy) -> np.ndarray:
    kf = np.asarray(known_floor_xy, dtype=bool)
    if kf.shape != map_grid.shape[:2]:
        raise BadArgumentError(f"known_floor_xy: expected shape {map_grid.shape[:2]}, found {kf.shape}")
    return kf


def window_input(map_grid: GridSpec, occupied_map, known_floor_xy, window: GridSpec) -> np.ndarray:
    """bool window grid: a voxel is occupied when any map voxel of its block is; layer(s) below the
    map floor are set where the floor under them is known (`known_floor_xy` bool [X, Y] of the map)."""
    occ = map_grid.with_shape_check(np.asarray(occupied_map, dtype=bool), "occupied_map")
    floor = None
    if _floor_layers(map_grid, window):
        floor = _floor_any(map_grid, _known_floor(map_grid, known_floor_xy), window)
    return _by_layers(map_grid, window, _block_any(map_grid, occ, window), floor)


def window_observed(map_grid: GridSpec, known_map, known_floor_xy, window: GridSpec) -> np.ndarray:
    """bool window grid: the voxels the map has observed at all (any map voxel of the block known,
    hit or missed); the floor layer(s) where the floor under them is known. Its complement is the
    never-observed space, where prediction is scored (`unobserved_scores`)."""
    known = map_grid.with_shape_check(np.asarray(known_map, dtype=bool), "known_map")
    floor = None
    if _floor_layers(map_grid, window):
        floor = _floor_any(map_grid, _known_floor(map_grid, known_floor_xy), window)
    return _by_layers(map_grid, window, _block_any(map_grid, known, window), floor)


def window_free(occupied_w: np.ndarray, observed_w: np.ndarray) -> np.ndarray:
    """The second input channel of 2-channel networks (our extension, docs/decisions.md): observed
    and not occupied. With it the network can tell "seen empty" from "never seen"; with the
    occupancy channel alone both are 0."""
    return np.asarray(observed_w, dtype=bool) & ~np.asarray(occupied_w, dtype=bool)


def window_inside(map_grid: GridSpec, window: GridSpec) -> np.ndarray:
    """bool window grid: voxels that cover at least one map voxel (predictions elsewhere are dropped)."""
    inside = _block_any(map_grid, np.ones(map_grid.shape, dtype=bool), window)
    nf = _floor_layers(map_grid, window)
    floor = _floor_any(map_grid, np.ones(map_grid.shape[:2], dtype=bool), window) if nf else None
    return _by_layers(map_grid, window, inside, floor)


def floor_layers(map_grid: GridSpec, window: GridSpec) -> int:
    """How many bottom layers of `window` lie below the map (the floor slab; 1 for the simulator's window)."""
    return _floor_layers(map_grid, window)


def unobserved_scores(predicted_w, truth_w, observed_w, inside_w, nf: int) -> tuple[int, int, int]:
    """(true positives, false positives, false negatives) of the predicted occupied voxels against the
    ground truth, counted on never-observed voxels inside the map and above the `nf` floor layers:
    the space where only prediction can tell the planner anything (issue: in-loop perception metrics)."""
    score = ~np.asarray(observed_w, dtype=bool) & np.asarray(inside_w, dtype=bool)
    score[:, :, :nf] = False
    p = np.asarray(predicted_w, dtype=bool) & score
    t = np.asarray(truth_w, dtype=bool) & score
    tp = int(np.count_nonzero(p & t))
    return tp, int(np.count_nonzero(p)) - tp, int(np.count_nonzero(t)) - tp


@dataclass(frozen=True)
class WindowViews:
    """What the robot knows of one window when the network is called (all bool [window shape])."""

    window: GridSpec
    occupied: np.ndarray         # input channel 0 (window_input, or the last frame's points)
    free: np.ndarray             # input channel 1 of 2-channel networks (window_free)
    observed: np.ndarray         # observed by the map at all; its complement is never-observed space
    inside: np.ndarray           # covers the map (predictions elsewhere are dropped)
    floor_layers: int            # bottom layers below the map (the floor slab)


def window_views(map_grid: GridSpec, omap, window: GridSpec, source: str = "map", last_points=None) -> WindowViews:
    """The network's input channels and the scoring masks of `window` from the occupancy map `omap`
    (read only). `source` "map": the fused map (the default input); "last_frame": the voxels holding
    a point of the last depth frame, with that frame's carved space as the free channel."""
    known_floor = omap.ground_class != 255
    observed = window_observed(map_grid, omap.known(), known_floor, window)
    if source == "map":
        occ = window_input(map_grid, omap.occupied(), known_floor, window)
        free = window_free(occ, observed)
    elif source == "last_frame":
        occ = points_input(window, np.zeros((0, 3)) if last_points is None else last_points)
        carved = window_input(map_grid, omap.free_observed_last_frame(), np.zeros(map_grid.shape[:2], bool), window)
        free = window_free(occ, carved)
    else:
        raise BadArgumentError(f"window_views.source: expected 'map' or 'last_frame', found {source!r}")
    return WindowViews(window, occ, free, observed, window_inside(map_grid, window), _floor_layers(map_grid, window))


def to_map(map_grid: GridSpec, window: GridSpec, occupied_w, classes_w) -> MapBlock:
    """Resample a window prediction to map resolution, clipped to the map (see module doc).

    The simulator writes predictions through agrnav.mapping.prediction_update, which resamples by
    the same rule; this function is the explicit form, used by the figures and tests.
    """
    occ_w = window.with_shape_check(np.asarray(occupied_w, dtype=bool), "occupied_w")
    cls_w = window.with_shape_check(np.asarray(classes_w, dtype=np.uint8), "classes_w")
    k = block_factor(map_grid, window.voxel_m)
    nf = _floor_layers(map_grid, window)
    lo = _map_block(map_grid, window, k, nf)
    up_occ = occ_w[:, :, nf:].repeat(k, 0).repeat(k, 1).repeat(k, 2)
    up_cls = cls_w[:, :, nf:].repeat(k, 0).repeat(k, 1).repeat(k, 2)
    hi = lo + np.asarray(up_occ.shape)
    c_lo = np.maximum(lo, 0)
    c_hi = np.maximum(np.minimum(hi, np.asarray(map_grid.shape)), c_lo)
    sl = tuple(slice(a - b, c - b) for a, c, b in zip(c_lo, c_hi, lo))
    if nf:
        floor = np.where(occ_w[:, :, nf - 1], cls_w[:, :, nf - 1], 0).astype(np.uint8)
        floor = floor.repeat(k, 0).repeat(k, 1)
    else:
        floor = np.zeros(up_occ.shape[:2], dtype=np.uint8)
    return MapBlock(c_lo, c_hi, up_occ[sl].copy(), up_cls[sl].copy(), floor[sl[:2]].copy())


def points_input(window: GridSpec, points_m) -> np.ndarray:
    """bool window grid of the voxels holding a point: the synthetic training data's input rule
    (agrnav.datasets.synthetic; points are expected already pushed into the surface they hit)."""
    return window.points_to_occupancy(np.asarray(points_m, dtype=float).reshape(-1, 3))


def fine_window(window: GridSpec, voxel_m: float) -> GridSpec:
    """The window's extent on the finer lattice of `voxel_m` (a whole divisor of the window voxel)."""
    k = _whole_ratio(window.voxel_m, voxel_m)
    if k is None:
        raise BadArgumentError(f"fine_window.voxel_m: expected a whole divisor of the window voxel {window.voxel_m}, "
                               f"found {voxel_m}")
    return GridSpec(tuple(float(v) for v in window.origin), voxel_m, tuple(int(n) * k for n in window.shape))


def predict_window(predictor, window: GridSpec, x: np.ndarray, started_s: float = 0.0,
                   free: np.ndarray | None = None, min_confidence: float | None = None,
                   map_voxel_m: float | None = None, fine_views=None) -> WindowPrediction:
    """Run `predictor.predict` on the window input `x` (or `predictor.predict_window(window, x)`,
    for predictors that need the window's pose, e.g. the ground-truth oracle); a predictor with
    `in_channels` 2 is given `free` (see `window_free`) as its second channel. With `min_confidence`
    and a predictor that has `predict_proba`, a voxel is predicted occupied only where its
    probability of not being empty reaches it (the confidence rule; predictors without
    probabilities, such as the oracles, are used as they are).

    With `map_voxel_m` finer than the window voxel, a predictor that takes the window's pose (the
    oracles) is asked for the window at the map's resolution (`fine_window`) as well, and that is what
    enters the map (`coarse` keeps the window-resolution answer, which is what is scored): the ceiling
    of a prediction that does not fatten obstacles to the window's 0.2 m lattice. A network has no
    sub-voxel information of its own and keeps its blocks (interpolating its probabilities to 0.1 m barely
    moves a wall's boundary, 0.75 in one dimension, and drops isolated thin obstacles, 0.75^3 < 0.5),
    unless it has a fine head (agrnav.perception.fine_head) of that factor: then the head reads the
    map's own window at `map_voxel_m` (`fine_views(map_voxel_m)` -> WindowViews) and its probability,
    thresholded at `min_confidence` (0.5 when None), is what enters the map. The call's wall-clock
    time is recorded (the network's alone: a predictor's `filter_window(grid, occupied, classes)`, the
    diagnostic truth correction of agrnav.sim.oracle.TruthFiltered, is applied after it, to the answer
    and to `coarse`)."""
    t0 = time.perf_counter()
    by_window = getattr(predictor, "predict_window", None)
    channels = (x, free) if getattr(predictor, "in_channels", 1) > 1 else (x,)
    k = 1 if map_voxel_m is None else int(round(window.voxel_m / map_voxel_m))
    out_grid, coarse = window, None
    if callable(by_window):
        occ_w, cls_w = by_window(window, x)
        if k > 1:
            out_grid, coarse = fine_window(window, map_voxel_m), np.asarray(occ_w, dtype=bool)
            occ_w, cls_w = by_window(out_grid, x)
    elif k > 1 and getattr(predictor, "fine_factor", None) == k and fine_views is not None:
        fv = fine_views(map_voxel_m)
        p_c, _, p_f, cls_f = predictor.predict_fine(x, channels[1] if len(channels) > 1 else None,
                                                    fv.occupied, fv.free)
        thr = 0.5 if min_confidence is None else min_confidence
        coarse = np.asarray(p_c) >= thr
        out_grid, occ_w = fv.window, np.asarray(p_f) >= thr
        cls_w = np.where(occ_w, cls_f, 0)
    elif min_confidence is not None and callable(getattr(predictor, "predict_proba", None)):
        p_occ, cls_w = predictor.predict_proba(*channels)
        occ_w = np.asarray(p_occ) >= min_confidence
        cls_w = np.where(occ_w, cls_w, 0)
    else:
        occ_w, cls_w = predictor.predict(*channels)
    wall = time.perf_counter() - t0
    correct = getattr(predictor, "filter_window", None)  # a diagnostic correction (agrnav.sim.oracle.TruthFiltered)
    if callable(correct):
        occ_w, cls_w = correct(out_grid, occ_w, cls_w)
        if coarse is not None:
            coarse, _ = correct(window, coarse, np.zeros(window.shape, dtype=np.uint8))
    occ_w = out_grid.with_shape_check(np.asarray(occ_w, dtype=bool), "predictor occupied")
    cls_w = out_grid.with_shape_check(np.asarray(cls_w, dtype=np.uint8), "predictor classes")
    return WindowPrediction(out_grid, occ_w, cls_w, x, float(started_s), wall, free, coarse)


def window_center(robot_m, toward_m, lead_m: float) -> np.ndarray:
    """The window's x-y centre: the robot's, moved `lead_m` towards `toward_m` (the goal) in x-y; the robot's
    own when the lead is 0, there is no `toward_m`, or the robot stands on it."""
    c = np.asarray(robot_m, dtype=float).reshape(-1)[:2].copy()
    if lead_m > 0 and toward_m is not None:
        d = np.asarray(toward_m, dtype=float).reshape(-1)[:2] - c
        n = float(np.hypot(d[0], d[1]))
        if n > 1e-9:
            c += lead_m * d / n
    return c


def episode_window(map_grid: GridSpec, omap, robot_m, cfg, last_points=None, toward_m=None):
    """(views, views_at): the window of the episode settings `cfg` (an EpisodeConfig: `window_voxel_m`,
    `window_shape`, `window_z_min_m`, `window_lead_m`, `perception_input`) around `robot_m` (led towards
    `toward_m`, the goal, by `window_lead_m`; robot-centred without a goal) and what the map `omap` knows of
    it (`window_views`), and `views_at(voxel_m)`, the same window on a finer lattice from the same map
    state (`fine_window`; a fine head's input). One rule for the simulator's loop and `agrnav replay`."""
    window = window_grid(map_grid, window_center(robot_m, toward_m, cfg.window_lead_m), cfg.window_voxel_m,
                         cfg.window_shape, cfg.window_z_min_m)
    views = window_views(map_grid, omap, window, cfg.perception_input, last_points)

    def views_at(voxel_m: float) -> WindowViews:
        return window_views(map_grid, omap, fine_window(window, voxel_m), cfg.perception_input, last_points)

    return views, views_at


def predict_views(predictor, views: WindowViews, views_at, map_grid: GridSpec, cfg, started_s: float = 0.0
                  ) -> WindowPrediction:
    """`predict_window` on the window of `episode_window` with the episode settings `cfg`
    (`prediction_min_confidence`; `prediction_resolution` "map" asks for the map's voxel)."""
    return predict_window(predictor, views.window, views.occupied, started_s=started_s, free=views.free,
                          min_confidence=cfg.prediction_min_confidence,
                          map_voxel_m=map_grid.voxel_m if cfg.prediction_resolution == "map" else None,
                          fine_views=views_at)
