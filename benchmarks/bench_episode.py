"""Wall-clock per navigation episode, split by stage, and the estimated time of the paper's protocol.

    python benchmarks/bench_episode.py [--episodes 5] [--methods agrnav,zhang,opnet,fan] [--envs square_room,corridor]
                                       [--perception-dtype auto|fp32|bf16]

Prints, per (env, method): median and p90 wall-clock per episode, the median share of each stage
(camera, fusion, perception, update, esdf, plan, check, track), the sim time and outcomes; then
the estimate of 100 trials x methods x envs on this machine with 2 worker processes (sum of
medians x 100 / 2). The target (docs/decisions.md, "Speed targets"): agrnav in the room <= 4 s per
episode, protocol <= 30 min.
Worlds are the benchmark's (seed 0 .. episodes-1); each method builds once per episode as the
benchmark does. The first episode of each method also pays numba compilation; it is excluded.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agrnav.sim.episode import STAGES, EpisodeConfig, run_episode
from agrnav.sim.methods import limit_threads, make_method
from agrnav.world.generators import make_world


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--methods", default="agrnav,zhang,opnet,fan")
    ap.add_argument("--envs", default="square_room,corridor")
    ap.add_argument("--checkpoints", default=None, help="folder with sconet/ and opnet/ (default: shipped)")
    ap.add_argument("--perception-dtype", default="auto", choices=["auto", "fp32", "bf16"],
                    help="network precision, as BenchConfig.perception_dtype (auto: bf16 where the CPU has it)")
    args = ap.parse_args()
    cfg = EpisodeConfig()
    total_median = 0.0
    for env in args.envs.split(","):
        for name in args.methods.split(","):
            # warm-up: compile numba kernels and load torch once, outside the measurement
            warm = make_method(name, checkpoints_dir=args.checkpoints, perception_dtype=args.perception_dtype)
            limit_threads(1)  # as in the benchmark's workers (torch is loaded by now, if the method uses it)
            run_episode(make_world(env, 999_999), warm, EpisodeConfig(timeout_s=2.0))
            walls, stages, sims, outcomes = [], [], [], []
            for seed in range(args.episodes):
                world = make_world(env, seed)
                t0 = time.perf_counter()
                method = make_method(name, checkpoints_dir=args.checkpoints, perception_dtype=args.perception_dtype)
                m = run_episode(world, method, cfg, seed=seed).metrics
                walls.append(time.perf_counter() - t0)
                stages.append([m[f"wall_{s}_s"] for s in STAGES])
                sims.append(m["time_s"])
                outcomes.append(m["outcome"])
            w = np.asarray(walls)
            st = np.median(np.asarray(stages), axis=0)
            total_median += float(np.median(w))
            split = ", ".join(f"{s} {v:.2f}" for s, v in zip(STAGES, st))
            counts = {str(k): int(v) for k, v in zip(*np.unique(outcomes, return_counts=True))}
            print(f"{env:12s} {name:7s} wall per episode: median {np.median(w):.2f} s, p90 {np.quantile(w, 0.9):.2f} s"
                  f" | sim time median {np.median(sims):.1f} s | outcomes {counts}")
            print(f"{'':21s}stage medians (s): {split}")
    n_cells = len(args.envs.split(",")) * len(args.methods.split(","))
    est = total_median * 100 / 2
    print(f"estimated paper protocol (100 trials x {n_cells} cells, 2 workers): {est / 60:.1f} min "
          f"(sum of median episode times {total_median:.2f} s x 100 / 2)")


if __name__ == "__main__":
    main()
