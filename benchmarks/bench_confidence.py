"""Choose the confidence threshold of a network's predictions on VALIDATION world seeds (never the
benchmark's), in the closed loop: per threshold, the in-loop precision / recall / IoU on never-observed
space (pooled over episodes) and the energy per trip paired against `agrnav_nopred` on the same worlds.

    python benchmarks/bench_confidence.py --checkpoints DIR [--method agrnav] [--episodes 10]
        [--thresholds none,0.5,0.6,0.7,0.8] [--worlds square_room,corridor] [--resolution window|map]

DIR holds `<model>/model.safetensors` (e.g. a loop-trained `sconet/`). Prints one table row per
(world, threshold); `none` is the argmax rule (the paper). `--resolution map` writes the predictions at the
map's 0.1 m (`prediction_resolution`: a checkpoint with a fine head `<model>/fine/` answers there).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import limit_threads, make_method
from agrnav.world.generators import VALID_SEED_BASE, make_world


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoints", default=None)
    ap.add_argument("--method", default="agrnav")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--thresholds", default="none,0.5,0.6,0.7,0.8")
    ap.add_argument("--worlds", default="square_room,corridor")
    ap.add_argument("--seed", type=int, default=1000, help="offset inside the validation seed band")
    ap.add_argument("--resolution", default="window", choices=["window", "map"])
    args = ap.parse_args()
    limit_threads(1)
    method = make_method(args.method, checkpoints_dir=args.checkpoints)
    reference = make_method("agrnav_nopred")
    thresholds = [None if t == "none" else float(t) for t in args.thresholds.split(",")]
    print(f"{'world':<13}{'threshold':>10}{'precision':>11}{'recall':>8}{'IoU':>7}{'success':>9}"
          f"{'energy kJ':>11}{'saving vs nopred %':>20}")
    for env in args.worlds.split(","):
        worlds = [make_world(env, VALID_SEED_BASE + args.seed + i) for i in range(args.episodes)]
        ref = [run_episode(w, reference, EpisodeConfig()).metrics for w in worlds]
        for t in thresholds:
            cfg = dataclasses.replace(EpisodeConfig(), prediction_min_confidence=t,
                                      prediction_resolution=args.resolution)
            rows = [run_episode(w, method, cfg).metrics for w in worlds]
            tp, fp, fn = (sum(r[k] for r in rows) for k in ("unobs_tp", "unobs_fp", "unobs_fn"))
            ok = [(r, q) for r, q in zip(rows, ref) if r["outcome"] == q["outcome"] == "success"]
            e = np.array([r["energy_j"] for r, _ in ok])
            e0 = np.array([q["energy_j"] for _, q in ok])
            saving = 100.0 * (e0.sum() - e.sum()) / e0.sum() if ok else float("nan")
            print(f"{env:<13}{'none' if t is None else t:>10}{tp / max(tp + fp, 1):>11.3f}{tp / max(tp + fn, 1):>8.3f}"
                  f"{tp / max(tp + fp + fn, 1):>7.3f}{sum(r['outcome'] == 'success' for r in rows):>5}/{len(rows):<3}"
                  f"{e.mean() / 1e3 if ok else float('nan'):>11.2f}{saving:>20.1f}", flush=True)


if __name__ == "__main__":
    main()
