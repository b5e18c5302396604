"""Synthetic-data and camera speed: prints median and p90 timings (run: python benchmarks/bench_synth.py).

Figures: frames/s of `generate_frame` at 64x64x16 and 256x256x32 (default SynthConfig: camera stride 8,
4 extra views), one full-resolution 640x480 depth capture in the square room, and the numba ray
caster against an equivalent chunked numpy broadcast (the choice the world module made).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agrnav.datasets.synthetic import SynthConfig, generate_frame
from agrnav.world import TRAIN_SEED_BASE, CameraPose, DepthCamera, make_world
from agrnav.world.raycast import raycast_packed


def _stats(times):
    t = np.asarray(times)
    return float(np.median(t)), float(np.percentile(t, 90))


def bench_frames(shape, n):
    cfg = SynthConfig(grid_shape=shape)
    generate_frame(TRAIN_SEED_BASE + 999_999, cfg)  # warm-up: numba kernels load from cache
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        generate_frame(TRAIN_SEED_BASE + i, cfg)
        times.append(time.perf_counter() - t0)
    med, p90 = _stats(times)
    print(f"generate_frame {shape[0]}x{shape[1]}x{shape[2]}: median {med * 1e3:.1f} ms ({1 / med:.2f} frames/s), "
          f"p90 {p90 * 1e3:.1f} ms, over {n} frames")


def _numpy_raycast(o, d, boxes, chunk=4096):
    """Slab test over all rays x boxes by broadcasting (reference for the numba kernel)."""
    out = np.full(len(o), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for s in range(0, len(o), chunk):
            oo, inv = o[s:s + chunk, None, :], 1.0 / d[s:s + chunk, None, :]
            ta, tb = (boxes[None, :, :3] - oo) * inv, (boxes[None, :, 3:] - oo) * inv
            t0 = np.nanmax(np.minimum(ta, tb), axis=2)
            t1 = np.nanmin(np.maximum(ta, tb), axis=2)
            t = np.where((t0 <= t1) & (t1 >= 0), np.maximum(t0, 0), np.inf)
            out[s:s + chunk] = t.min(axis=1)
    return out


def bench_camera(n):
    w = make_world("square_room", 0)
    cam = DepthCamera()
    pose = CameraPose((w.start_m[0], w.start_m[1], 0.3), w.start_yaw_rad)
    cam.capture(w, pose)
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        cap = cam.capture(w, pose)
        times.append(time.perf_counter() - t0)
    med, p90 = _stats(times)
    pk = w._packed
    print(f"capture 640x480 square_room ({len(w.primitives)} primitives, {len(cap.points_m)} points): "
          f"median {med * 1e3:.1f} ms, p90 {p90 * 1e3:.1f} ms")
    r = cam.cast(w, pose)
    o = np.broadcast_to(r.origin_m, r.dirs.shape).copy()
    boxes = pk["ray_boxes"]
    empty_c, empty_cc = np.zeros((0, 5)), np.zeros(0, np.uint8)
    tn, tp = [], []
    for _ in range(max(1, n // 2)):
        t0 = time.perf_counter()
        a, _ = raycast_packed(o, r.dirs, np.inf, boxes, pk["ray_box_cls"], empty_c, empty_cc)
        tn.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b = _numpy_raycast(o, r.dirs, boxes)
        tp.append(time.perf_counter() - t0)
    assert np.allclose(np.where(np.isinf(a), -1, a), np.where(np.isinf(b), -1, b))
    args = (pk["ray_boxes"], pk["ray_box_cls"], pk["cyls"], pk["cyl_cls"])
    tb, ti = [], []
    for _ in range(max(1, n // 2)):
        t0 = time.perf_counter()
        raycast_packed(o, r.dirs, r.max_t_m, *args)
        tb.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        w.raycast_unit(o, r.dirs, r.max_t_m)
        ti.append(time.perf_counter() - t0)
    print(f"all primitives, {len(o)} rays: brute-force kernel median {np.median(tb) * 1e3:.1f} ms, "
          f"x-y indexed kernel median {np.median(ti) * 1e3:.1f} ms")
    print(f"boxes only, {len(o)} rays x {len(boxes)} boxes: numba median {np.median(tn) * 1e3:.1f} ms, "
          f"numpy broadcast median {np.median(tp) * 1e3:.1f} ms ({np.median(tp) / np.median(tn):.1f}x)")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=20, help="frames per grid size")
    ap.add_argument("--captures", type=int, default=10, help="full-resolution captures")
    args = ap.parse_args()
    bench_frames((64, 64, 16), args.frames)
    bench_frames((256, 256, 32), max(5, args.frames // 2))
    bench_camera(args.captures)


if __name__ == "__main__":
    main()
