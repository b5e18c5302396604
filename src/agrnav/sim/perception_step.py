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


@dataclass(frozen=True)
class MapBlock:
    """A window prediction resampled to the map: the block [lo_ijk, hi_ijk) of the map grid it covers."""

    lo_ijk: np.ndarray           # int64 [3], inclusive
    hi_ijk: np.ndarray           # int64 [3], exclusive
    occupied: np.ndarray         # bool [hi - lo] at map resolution (z >= 0 part of the window)
    classes: np.ndarray          # uint8 [hi - lo]
    floor_class: np.ndarray      # uint8 [hi - lo][:2]: predicted class of the floor layer (0 = none)


def block_factor(map_grid: GridSpec, window_voxel_m: float) -> int:
    ratio = window_voxel_m / map_grid.voxel_m
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9:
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


def window_input(map_grid: GridSpec, occupied_map, known_floor_xy, window: GridSpec) -> np.ndarray:
    """bool window grid: a voxel is occupied when any map voxel of its block is; layer(s) below the
    map floor are set where the floor under them is known (`known_floor_xy` bool [X, Y] of the map)."""
    occ = map_grid.with_shape_check(np.asarray(occupied_map, dtype=bool), "occupied_map")
    k = block_factor(map_grid, window.voxel_m)
    nf = _floor_layers(map_grid, window)
    lo = _map_block(map_grid, window, k, nf)
    wx, wy, wz = window.shape
    full = np.array([wx * k, wy * k, (wz - nf) * k], dtype=np.int64)
    hi = lo + full
    src_lo = np.maximum(lo, 0)
    src_hi = np.minimum(hi, np.asarray(map_grid.shape))
    block = np.zeros(tuple(full), dtype=bool)
    if np.all(src_hi > src_lo):
        dst = tuple(slice(a - b, c - b) for a, c, b in zip(src_lo, src_hi, lo))
        block[dst] = occ[tuple(slice(a, c) for a, c in zip(src_lo, src_hi))]
    out = np.zeros(window.shape, dtype=bool)
    # [wx*k, wy*k, wz'*k] -> [wx, k, wy, k, wz', k] -> any over the k axes
    out[:, :, nf:] = block.reshape(wx, k, wy, k, wz - nf, k).any(axis=(1, 3, 5))
    if nf:
        kf = np.asarray(known_floor_xy, dtype=bool)
        if kf.shape != map_grid.shape[:2]:
            raise BadArgumentError(f"known_floor_xy: expected shape {map_grid.shape[:2]}, found {kf.shape}")
        fb = np.zeros(tuple(full[:2]), dtype=bool)
        if np.all(src_hi[:2] > src_lo[:2]):
            fb[src_lo[0] - lo[0]:src_hi[0] - lo[0], src_lo[1] - lo[1]:src_hi[1] - lo[1]] = \
                kf[src_lo[0]:src_hi[0], src_lo[1]:src_hi[1]]
        out[:, :, :nf] = fb.reshape(wx, k, wy, k).any(axis=(1, 3))[:, :, None]
    return out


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


def predict_window(predictor, window: GridSpec, x: np.ndarray, started_s: float = 0.0) -> WindowPrediction:
    """Run `predictor.predict` on the window input `x` (or `predictor.predict_window(window, x)`,
    for predictors that need the window's pose, e.g. the ground-truth oracle); the call's
    wall-clock time is recorded."""
    t0 = time.perf_counter()
    by_window = getattr(predictor, "predict_window", None)
    occ_w, cls_w = by_window(window, x) if callable(by_window) else predictor.predict(x)
    wall = time.perf_counter() - t0
    occ_w = window.with_shape_check(np.asarray(occ_w, dtype=bool), "predictor occupied")
    cls_w = window.with_shape_check(np.asarray(cls_w, dtype=np.uint8), "predictor classes")
    return WindowPrediction(window, occ_w, cls_w, x, float(started_s), wall)
