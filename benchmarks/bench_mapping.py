"""Mapping speed on the 20 x 20 x 5 m square room at 0.1 m (targets: docs/decisions.md, "Speed targets").

Prints median and p90 (milliseconds) over several world seeds and camera poses of:
  fuse   one 640 x 480 depth frame integrated into the OccupancyMap       (target <= 20 ms)
  esdf   EsdfMap.update_box over the frame's update box (max 1 m)       (target <= 50 ms)
  query  query_update of a 64 x 64 x 16 window at 0.2 m                  (target <= 1 ms)
  merge  merge_update of the same window over the whole map              (query >= 10x faster)

    python benchmarks/bench_mapping.py [--seeds 5] [--frames 6] [--stride 1]

The "prediction" is the ground truth voxelized in the window (a perfect predictor), so the
number of predicted voxels is realistic. Timings include argument checks.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from agrnav.grid import GridSpec
from agrnav.mapping.esdf import EsdfMap, signed_distance
from agrnav.mapping.occupancy import OccupancyMap
from agrnav.mapping.prediction_update import PredictionLayer, merge_update, query_update
from agrnav.world.camera import CameraConfig, CameraPose, DepthCamera
from agrnav.world.generators import make_world


class Timer:
    """Wall-clock and CPU time of this process for one block (the CPU time is what a shared,
    overloaded machine does not inflate: time spent waiting for a core is not counted)."""

    def __init__(self) -> None:
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def __enter__(self):
        self._w, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        self.cpu.append(time.process_time() - self._c)
        self.wall.append(time.perf_counter() - self._w)

    def line(self) -> str:
        w, c = np.asarray(self.wall) * 1e3, np.asarray(self.cpu) * 1e3
        return (f"wall median {np.median(w):7.2f} p90 {np.percentile(w, 90):7.2f} ms | "
                f"cpu median {np.median(c):7.2f} p90 {np.percentile(c, 90):7.2f} ms  (n = {w.size})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--stride", type=int, default=1, help="camera pixel stride (1 = the full 640 x 480)")
    ap.add_argument("--esdf-max-m", type=float, default=1.0)
    args = ap.parse_args()

    camera = DepthCamera(CameraConfig(stride_px=args.stride))
    t_fuse, t_esdf, t_query, t_merge = Timer(), Timer(), Timer(), Timer()
    t_ours_box, t_scipy_box = Timer(), Timer()  # the same box, our transform against scipy's EDT
    max_err = 0.0
    n_pts, n_pred, box_vox = [], [], []
    warm = False
    for seed in range(args.seeds):
        world = make_world("square_room", seed)
        grid = GridSpec.from_bounds(world.bounds_min_m, world.bounds_max_m, 0.1)
        omap = OccupancyMap(grid)
        esdf = EsdfMap(grid, omap.occupied(), args.esdf_max_m)
        layer_q, layer_m = PredictionLayer(grid), PredictionLayer(grid)
        start = np.asarray(world.start_m, float)
        goal = np.asarray(world.goal_m, float)
        for f in range(args.frames):
            s = f / max(1, args.frames - 1)
            p = start + s * (goal - start)
            yaw = float(np.arctan2(*(goal - start)[1::-1])) + 0.4 * np.sin(3.0 * f)
            cap = camera.capture(world, CameraPose((p[0], p[1], 0.3), yaw, 0.0))
            window = GridSpec.centered((p[0], p[1], -0.2), 0.2, (64, 64, 16))
            pred_occ, pred_cls = world.voxelize(window)
            if not warm:  # compile / load numba caches outside the timings
                omap.integrate(cap.points_m, cap.origin_m, cap.classes)
                query_update(omap, layer_q, window, pred_occ, pred_cls, p)
                EsdfMap(grid, omap.occupied() | (np.arange(grid.shape[2]) == 0), 1.0)
                warm = True
            with t_fuse:
                rep = omap.integrate(cap.points_m, cap.origin_m, cap.classes)
            for _ in range(5):  # the same view for 1/5 s at 30 Hz: enough hits for new obstacles
                omap.integrate(cap.points_m, cap.origin_m, cap.classes)
            # The ESDF is refreshed over the frame's update box (every voxel it may have changed).
            lo, hi = np.asarray(rep.box_lo), np.asarray(rep.box_hi)
            occ = omap.occupied()
            with t_esdf:
                esdf.update_box(occ, lo, hi)
            box_vox.append(int(np.prod(hi - lo)))
            # Our exact transform against scipy's on the same box (grown by the ESDF cap, as update_box
            # reads it): signed = EDT of the free voxels' distance to occupied minus the inside's.
            m = int(np.ceil(args.esdf_max_m / grid.voxel_m)) + 1
            blo, bhi = np.maximum(lo - m, 0), np.minimum(hi + m, grid.shape)
            sub = np.ascontiguousarray(occ[tuple(slice(a, b) for a, b in zip(blo, bhi))])
            with t_ours_box:
                ours = signed_distance(sub, grid.voxel_m, args.esdf_max_m)
            with t_scipy_box:
                ref = scipy_signed_distance(sub, grid.voxel_m, args.esdf_max_m)
            max_err = max(max_err, float(np.abs(ours - ref).max()))
            with t_query:
                query_update(omap, layer_q, window, pred_occ, pred_cls, p)
            with t_merge:
                merge_update(omap, layer_m, window, pred_occ, pred_cls, p)
            assert np.array_equal(layer_q.occupied, layer_m.occupied)
            n_pts.append(rep.n_points)
            n_pred.append(int(pred_occ.sum()))
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
          f"(cpu time excludes waiting for a core, not slower shared cores or caches)")
    print(f"square_room 200 x 200 x 50 at 0.1 m; camera {camera.cfg.width_px} x {camera.cfg.height_px} "
          f"stride {args.stride}; {args.seeds} seeds x {args.frames} frames")
    print(f"points per frame      median {np.median(n_pts):.0f}; "
          f"predicted window voxels median {np.median(n_pred):.0f}")
    print(f"fuse one frame        {t_fuse.line()}")
    print(f"local ESDF update     {t_esdf.line()}   update box median {np.median(box_vox):.0f} voxels")
    print(f"signed EDT, ours      {t_ours_box.line()}   (the update box grown by the cap)")
    print(f"signed EDT, scipy     {t_scipy_box.line()}   max |ours - scipy| {max_err:.2e} m")
    for kind in ("wall", "cpu"):
        ratio = np.asarray(getattr(t_scipy_box, kind)) / np.asarray(getattr(t_ours_box, kind))
        print(f"scipy / ours ({kind:4s})  median {np.median(ratio):7.2f} x")
    print(f"query update 64x64x16 {t_query.line()}")
    print(f"merge update full map {t_merge.line()}")
    for kind in ("wall", "cpu"):
        ratio = np.asarray(getattr(t_merge, kind)) / np.asarray(getattr(t_query, kind))
        print(f"merge / query ({kind:4s}) median {np.median(ratio):7.1f} x   p10 {np.percentile(ratio, 10):7.1f} x")

def scipy_signed_distance(occupied: np.ndarray, voxel_m: float, max_distance_m: float) -> np.ndarray:
    """The same signed distance from scipy.ndimage's exact EDT (the reference): outside, the centre
    distance to the nearest occupied voxel minus half a voxel; inside, minus the distance to the
    nearest free one minus half a voxel; clipped to +-max_distance_m."""
    from scipy import ndimage

    occ = np.asarray(occupied, dtype=bool)
    out = ndimage.distance_transform_edt(~occ) * voxel_m - 0.5 * voxel_m if occ.any() else \
        np.full(occ.shape, np.inf)
    if occ.any() and not occ.all():
        inside = ndimage.distance_transform_edt(occ) * voxel_m - 0.5 * voxel_m
        out = np.where(occ, -inside, out)
    return np.clip(out, -max_distance_m, max_distance_m).astype(np.float32)


if __name__ == "__main__":
    main()
