"""Perception speed benchmark (targets: docs/decisions.md, "Speed targets"). Prints figures; asserts nothing.

1. SCONet forward latency at the simulator's grid 64 x 64 x 16, batch 1 (target <= 50 ms median on CPU),
   in each precision asked for (default fp32 and bf16, interleaved; bf16 is what the simulator runs on a
   CPU with native bf16, with the head channels-last as the Predictor runs it).
2. SCONet vs LMSCNet-SS at 256 x 256 x 32 in one process, interleaved (target latency ratio <= 1.15),
   with parameters and MACs of both.

    python benchmarks/bench_perception.py                      # CPU, default torch threads
    python benchmarks/bench_perception.py --dtype fp32              # fp32 only
    python benchmarks/bench_perception.py --device cuda --dtype fp32 fp16 --iters 50
    python benchmarks/bench_perception.py --cpu-time   # also: single-thread CPU time per forward

On a shared machine wall-clock latency measures the neighbours as much as the model; `--cpu-time`
adds the thread CPU time of one-thread forwards (time.thread_time), which other processes barely
change: it is the latency the model would have on one free core.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch

from agrnav.perception import build_model
from agrnav.training.speed import compare, compare_dtypes


def _line(r: dict) -> str:
    return (f"{r['model']:<12} {'x'.join(map(str, r['grid'])):<11} {r['device']:<5} {r['dtype']:<5} "
            f"median {r['median_ms']:9.2f} ms  p90 {r['p90_ms']:9.2f} ms  {r['fps']:8.1f} FPS  "
            f"params {r['params']:>8,}  MACs {r['macs'] / 1e9:6.2f} G  peak {r['peak_mem_bytes'] / 2**20:7.1f} MiB")


def _cpu_time_ms(name: str, grid: tuple[int, int, int], iters: int) -> tuple[float, float]:
    """(median, p90) thread CPU time in ms of one-thread batch-1 forwards."""
    model = build_model(name, grid_z=grid[2]).eval()
    x = (torch.rand(1, 1, *grid, generator=torch.Generator().manual_seed(0)) < 0.1).float()
    times = []
    with torch.inference_mode():
        model(x)
        for _ in range(iters):
            c0 = time.thread_time()
            model(x)
            times.append((time.thread_time() - c0) * 1e3)
    return float(np.median(times)), float(np.percentile(times, 90))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dtype", nargs="+", default=["fp32", "bf16"],
                    help="precisions (default fp32 bf16: the simulator runs bf16 where the CPU has it)")
    ap.add_argument("--iters", type=int, default=30, help="timed iterations at 64x64x16")
    ap.add_argument("--iters-large", type=int, default=6, help="timed rounds at 256x256x32")
    ap.add_argument("--cpu-time", action="store_true", help="also report single-thread CPU time per forward")
    ap.add_argument("--json", default=None, help="also write all results to this JSON file")
    args = ap.parse_args()
    dev = torch.device(args.device)
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else platform.processor() or platform.machine()
    print(f"torch {torch.__version__}, device {args.device} ({name}), threads {torch.get_num_threads()}, "
          f"load average before {os.getloadavg()[0]:.2f} (other processes share the CPU when > 0.5)")
    results = []
    # the simulator's grid: every precision asked for, interleaved in one process (ratios trustworthy)
    small = compare_dtypes("sconet", (64, 64, 16), args.dtype, device=args.device, warmup=5, iters=args.iters)
    for r in small.values():
        results.append(r)
        print(_line(r), f"  ratio {r['ratio']:.3f}", "  target <= 50 ms (CPU)" if dev.type == "cpu" else "")
    for dtype in args.dtype:
        big = compare(["sconet", "lmscnet_ss"], (256, 256, 32), device=args.device, dtype=dtype, warmup=2,
                      iters=args.iters_large)
        for r in big.values():
            results.append(r)
            print(_line(r))
        ratio = big["sconet"]["median_ms"] / big["lmscnet_ss"]["median_ms"]
        print(f"SCONet / LMSCNet-SS latency at 256x256x32 ({dtype}): {ratio:.3f}   target <= 1.15")
    if args.cpu_time:
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        med, p90 = _cpu_time_ms("sconet", (64, 64, 16), args.iters)
        print(f"sconet 64x64x16, 1 thread, CPU time: median {med:.1f} ms  p90 {p90:.1f} ms")
        a = _cpu_time_ms("sconet", (256, 256, 32), 3)[0]
        b = _cpu_time_ms("lmscnet_ss", (256, 256, 32), 3)[0]
        print(f"256x256x32, 1 thread, CPU time: sconet {a:.0f} ms, lmscnet_ss {b:.0f} ms, ratio {a / b:.3f}")
        torch.set_num_threads(threads)
    print(f"load average after {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
