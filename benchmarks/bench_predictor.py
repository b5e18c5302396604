"""Latency of the navigation Predictor (what the simulator calls once per perception step): checkpoints
side by side in one process, interleaved, on the same random windows. Prints figures; asserts nothing.

    python benchmarks/bench_predictor.py [--dtype bf16] [--iters 50] [--threads N] [CKPT_DIR ...]

Default checkpoints: the shipped SCONet (1 channel) and the loop-trained one (benchmarks/checkpoints_loop/sconet,
2 channels). Each call: input checks, the forward pass, the argmax (`predict`) or the probabilities and
classes (`predict_proba`, the confidence rule's path), and with a fine head (`<ckpt>/fine/`) the network
plus the head on the 128 x 128 x 32 fine window (`predict_fine`, the path at the map's resolution).
Target (issue: in-loop training data): SCONet at 64 x 64 x 16 under 30 ms on 2 cores (bf16, Predictor).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

import agrnav
from agrnav.perception import Predictor

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoints", nargs="*", default=[str(Path(agrnav.__file__).parent / "checkpoints" / "sconet"),
                                                        str(ROOT / "benchmarks" / "checkpoints_loop" / "sconet")])
    ap.add_argument("--dtype", default="auto")
    ap.add_argument("--iters", type=int, default=50)
    ap.add_argument("--threads", type=int, default=None, help="torch threads (the simulator's workers use 1)")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    preds = [Predictor.from_checkpoint(d, dtype=args.dtype) for d in args.checkpoints]
    rng = np.random.default_rng(0)
    shape = preds[0].grid_shape
    occ = [rng.random(shape) < 0.05 for _ in range(8)]
    free = [(rng.random(shape) < 0.3) & ~o for o in occ]
    calls = {}
    for i, p in enumerate(preds):
        extra = (lambda k: (occ[k], free[k])) if p.in_channels == 2 else (lambda k: (occ[k],))
        calls[(i, "predict")] = (p.predict, extra)
        calls[(i, "predict_proba")] = (p.predict_proba, extra)
        if p.fine_head is not None:
            fine = [(o.repeat(2, 0).repeat(2, 1).repeat(2, 2), f.repeat(2, 0).repeat(2, 1).repeat(2, 2))
                    for o, f in zip(occ, free)]
            calls[(i, "predict_fine")] = (p.predict_fine, lambda k, fine=fine: (occ[k], free[k], *fine[k]))
    times = {k: [] for k in calls}
    for f, a in calls.values():  # warm-up
        for j in range(3):
            f(*a(j))
    for it in range(args.iters):
        for k, (f, a) in calls.items():
            t0 = time.perf_counter()
            f(*a(it % 8))
            times[k].append((time.perf_counter() - t0) * 1e3)
    print(f"torch threads {torch.get_num_threads()}, grid {shape}, {args.iters} calls each, interleaved")
    base = None
    for (i, what), t in times.items():
        p = preds[i]
        med = float(np.median(t))
        base = base or med
        print(f"{Path(args.checkpoints[i]).parent.name}/{p.model_name} in_channels={p.in_channels} {p.dtype_name:<4} "
              f"{what:<13} median {med:7.2f} ms  p90 {np.percentile(t, 90):7.2f} ms  ratio {med / base:5.2f}")


if __name__ == "__main__":
    main()
