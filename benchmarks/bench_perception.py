"""Perception speed benchmark (issue 3 section 4). Prints figures; asserts nothing.

1. SCONet forward latency at the simulator's grid 64 x 64 x 16, batch 1 (target <= 50 ms median on CPU).
2. SCONet vs LMSCNet-SS at 256 x 256 x 32 in one process, interleaved (target latency ratio <= 1.15),
   with parameters and MACs of both.

    python benchmarks/bench_perception.py                      # CPU, default torch threads
    python benchmarks/bench_perception.py --device cuda --dtype fp32 fp16 --iters 50
"""

from __future__ import annotations

import argparse
import json
import os
import platform

import torch

from agrnav.training.speed import compare, measure


def _line(r: dict) -> str:
    return (f"{r['model']:<12} {'x'.join(map(str, r['grid'])):<11} {r['device']:<5} {r['dtype']:<5} "
            f"median {r['median_ms']:9.2f} ms  p90 {r['p90_ms']:9.2f} ms  {r['fps']:8.1f} FPS  "
            f"params {r['params']:>8,}  MACs {r['macs'] / 1e9:6.2f} G  peak {r['peak_mem_bytes'] / 2**20:7.1f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dtype", nargs="+", default=["fp32"])
    ap.add_argument("--iters", type=int, default=30, help="timed iterations at 64x64x16")
    ap.add_argument("--iters-large", type=int, default=6, help="timed rounds at 256x256x32")
    ap.add_argument("--json", default=None, help="also write all results to this JSON file")
    args = ap.parse_args()
    dev = torch.device(args.device)
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else platform.processor() or platform.machine()
    print(f"torch {torch.__version__}, device {args.device} ({name}), threads {torch.get_num_threads()}, "
          f"load average before {os.getloadavg()[0]:.2f} (other processes share the CPU when > 0.5)")
    results = []
    for dtype in args.dtype:
        small = measure("sconet", (64, 64, 16), device=args.device, dtype=dtype, warmup=5, iters=args.iters)
        results.append(small)
        print(_line(small), "   target <= 50 ms (CPU)" if dev.type == "cpu" else "")
        big = compare(["sconet", "lmscnet_ss"], (256, 256, 32), device=args.device, dtype=dtype, warmup=2,
                      iters=args.iters_large)
        for r in big.values():
            results.append(r)
            print(_line(r))
        ratio = big["sconet"]["median_ms"] / big["lmscnet_ss"]["median_ms"]
        print(f"SCONet / LMSCNet-SS latency at 256x256x32 ({dtype}): {ratio:.3f}   target <= 1.15")
    print(f"load average after {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
