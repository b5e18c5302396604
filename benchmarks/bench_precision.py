"""Does reduced precision change what the shipped networks predict? Prints figures; asserts nothing.

    python benchmarks/bench_precision.py [--frames 100] [--models sconet,opnet] [--dtypes fp32,bf16]

Runs each shipped checkpoint through the navigation Predictor in every precision on the same held-out
synthetic frames (TEST_SEED_BASE, never seen in training) and prints the SemanticKITTI completion
metrics of each, then, against the first precision: the share of voxels with the same label and the
IoU of the two occupancy predictions. The simulator runs `auto` (bf16 on a CPU with native bf16).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from agrnav.metrics import SSCConfusion
from agrnav.perception import Predictor
from agrnav.sim.methods import shipped_checkpoints_dir


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--models", default="sconet,opnet")
    ap.add_argument("--dtypes", default="fp32,bf16")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (the simulator's workers use 1)")
    args = ap.parse_args()
    from agrnav.datasets.synthetic import SynthConfig, generate_frame
    from agrnav.world.generators import TEST_SEED_BASE

    torch.set_num_threads(args.threads)
    dtypes = args.dtypes.split(",")
    cfg = SynthConfig(grid_shape=(64, 64, 16), voxel_m=0.2)
    frames = [generate_frame(TEST_SEED_BASE + i, cfg) for i in range(args.frames)]
    for name in args.models.split(","):
        preds = {}
        for dtype in dtypes:
            p = Predictor.from_checkpoint(shipped_checkpoints_dir() / name, dtype=dtype)
            semantic = p.num_classes == 20
            conf = SSCConfusion(20 if semantic else 2)
            outs, t0 = [], time.perf_counter()
            for fr in frames:
                occ, cls = p.predict(fr["input"])
                outs.append((occ, cls))
                invalid = fr["invalid"].astype(np.uint8)
                if semantic:
                    conf.update(cls, fr["target"], invalid)
                else:
                    conf.update(occ.astype(np.uint8), (fr["target"] > 0).astype(np.uint8), invalid)
            ms = (time.perf_counter() - t0) / len(frames) * 1e3
            r = conf.compute()
            preds[dtype] = outs
            print(f"{name:<8} {p.dtype_name:<5} IoU {100 * r['iou']:6.2f}  precision {100 * r['precision']:6.2f}  "
                  f"recall {100 * r['recall']:6.2f}  mIoU {100 * r['miou']:6.2f}  ({ms:.1f} ms per predict, "
                  f"{args.threads} thread(s))")
        ref = preds[dtypes[0]]
        for dtype in dtypes[1:]:
            same = np.mean([(a[1] == b[1]).mean() for a, b in zip(ref, preds[dtype])])
            iou = np.mean([(a[0] & b[0]).sum() / max(1, (a[0] | b[0]).sum()) for a, b in zip(ref, preds[dtype])])
            print(f"{name:<8} {dtype} against {dtypes[0]}: same label in {100 * same:.3f} % of voxels, "
                  f"occupancy IoU {100 * iou:.2f} %")


if __name__ == "__main__":
    main()
