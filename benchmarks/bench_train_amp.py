"""Training steps per second in fp32 and under bf16 autocast (TrainConfig.amp), side by side. Prints figures.

    python benchmarks/bench_train_amp.py [--model sconet] [--grid 64 64 16] [--batch 4] [--threads 1]
                                         [--in-channels 2] [--rounds 4] [--steps 3]

One training step is what `agrnav.training.train` does: forward under `torch.autocast(bfloat16)` or
not, the class-weighted loss in fp32 (never-observed voxels weighted x4, as the loop preset),
backward, Adam step, on a model prepared by `accelerate_conv3d_for_cpu`. The two precisions start
from the same weights and train on the same fixed batch; their steps alternate in rounds so that a
busy machine slows both alike; the figure is the median over rounds. The loss of each precision is
printed first and last: it must stay finite and go down.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import numpy as np
import torch

from agrnav.perception import build_model
from agrnav.training import losses
from agrnav.training.train import accelerate_conv3d_for_cpu


def batch(grid, size: int, in_channels: int, seed: int = 0):
    """Loop-like inputs: ~10 % occupied, ~60 % observed free, the rest never observed; targets with
    a floor layer of road, occupied voxels of a few classes and ~5 % ignored."""
    rng = np.random.default_rng(seed)
    shape = (size, *grid)
    occ = rng.random(shape) < 0.1
    free = ~occ & (rng.random(shape) < 0.67)
    target = np.where(occ | (rng.random(shape) < 0.1), rng.choice([1, 9, 13, 15, 17], size=shape), 0)
    target[..., 0] = 9
    target[rng.random(shape) < 0.05] = 255
    chans = [occ, free][:in_channels]
    x = torch.from_numpy(np.stack(chans, 1).astype(np.float32))
    return x, torch.from_numpy(target.astype(np.int64)), torch.from_numpy(~occ & ~free)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="sconet")
    ap.add_argument("--grid", type=int, nargs=3, default=[64, 64, 16])
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--in-channels", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--steps", type=int, default=3, help="steps per precision per round")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    grid = tuple(args.grid)
    kwargs = {"in_channels": args.in_channels} | ({} if args.model == "opnet" else {"grid_z": grid[2]})
    torch.manual_seed(0)
    base = build_model(args.model, **kwargs)
    x, y, unobserved = batch(grid, args.batch, args.in_channels)
    weight = torch.as_tensor(losses.class_weights(np.r_[1e7, np.full(19, 1e5)]), dtype=torch.float32)
    runs = {}
    for amp in ("off", "bf16"):
        model = copy.deepcopy(base)
        accelerate_conv3d_for_cpu(model)
        model.train()
        runs[amp] = {"model": model, "opt": torch.optim.Adam(model.parameters(), lr=1e-3), "loss": [], "rate": []}

    def step(amp: str) -> float:
        r = runs[amp]
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=amp == "bf16"):
            logits = r["model"](x)
        loss = losses.ssc_cross_entropy(logits.float(), y, weight, unobserved, 4.0)
        r["opt"].zero_grad(set_to_none=True)
        loss.backward()
        r["opt"].step()
        r["loss"].append(loss.item())
        return loss.item()

    for amp in runs:  # warm-up: oneDNN picks its kernels on the first steps
        step(amp)
    for _ in range(args.rounds):
        for amp in runs:
            t0 = time.perf_counter()
            for _ in range(args.steps):
                step(amp)
            runs[amp]["rate"].append(args.steps / (time.perf_counter() - t0))
    print(f"{args.model} {grid[0]}x{grid[1]}x{grid[2]} batch {args.batch}, {args.threads} thread(s), "
          f"in_channels {args.in_channels}, torch {torch.__version__}; median of {args.rounds} rounds of "
          f"{args.steps} steps each")
    for amp, r in runs.items():
        name = "fp32" if amp == "off" else "bf16 autocast"
        finite = all(np.isfinite(r["loss"]))
        print(f"  {name:<14} {statistics.median(r['rate']):6.3f} steps/s  ({1 / statistics.median(r['rate']):.2f} "
              f"s/step; rounds {', '.join(f'{v:.3f}' for v in r['rate'])}); loss {r['loss'][0]:.4f} -> "
              f"{r['loss'][-1]:.4f} over {len(r['loss'])} steps, finite {finite}")
    ratio = statistics.median(runs["bf16"]["rate"]) / statistics.median(runs["off"]["rate"])
    print(f"  bf16 / fp32 steps/s: {ratio:.2f}x")


if __name__ == "__main__":
    main()
