"""The most any method could save against a reference row: per trial, the energy of driving straight from the
start to within the goal tolerance on the ground at the vehicle's speed limit (accelerating at the acceleration
limit, no obstacle in the way), against the reference method's energy on the same worlds.

    python benchmarks/energy_floor.py runs/bench100_h10f/results.jsonl [--reference agrnav_nopred]

A ceiling that must save more than this is out of reach in that world whatever the foresight: with the paper's
powers energy is time at the mode's power, and no trip is faster than the straight drive.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from agrnav.paper import GROUND_POWER_W, MAX_ACC_MPS2


def floor_energy_j(row: dict, vmax_mps: float, goal_tolerance_m: float) -> float:
    """Straight drive start -> goal tolerance: up to vmax at the acceleration limit, then cruise (J)."""
    d = math.hypot(row["goal_x_m"] - row["start_x_m"], row["goal_y_m"] - row["start_y_m"]) - goal_tolerance_m
    ramp = vmax_mps ** 2 / (2.0 * MAX_ACC_MPS2)  # the distance to reach vmax from rest
    # the episode ends on entering the goal tolerance at any speed: no braking at the end
    t = math.sqrt(2.0 * d / MAX_ACC_MPS2) if d < ramp else d / vmax_mps + vmax_mps / (2.0 * MAX_ACC_MPS2)
    return t * GROUND_POWER_W


def main() -> None:
    from agrnav.bench.navigation import read_rows
    from agrnav.planning.kinodynamic import SearchConfig
    from agrnav.sim.episode_config import EpisodeConfig

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path)
    ap.add_argument("--reference", default="agrnav_nopred")
    args = ap.parse_args()
    rows = [r for r in read_rows(args.results) if r["method"] == args.reference and r["outcome"] == "success"]
    if not rows:
        raise SystemExit(f"energy_floor: {args.results}: expected successful {args.reference} rows, found none")
    vmax, tol = SearchConfig().max_vel_mps, EpisodeConfig().goal_tolerance_m
    print(f"| env | trials | {args.reference} kJ | straight drive at {vmax} m/s, kJ | most a method could save % |")
    print("|---|---|---|---|---|")
    for env in sorted({r["env"] for r in rows}):
        x = [r for r in rows if r["env"] == env]
        e = sum(r["energy_j"] for r in x) / len(x)
        f = sum(floor_energy_j(r, vmax, tol) for r in x) / len(x)
        print(f"| {env} | {len(x)} | {e / 1e3:.2f} | {f / 1e3:.2f} | {100.0 * (1.0 - f / e):.1f} |")


if __name__ == "__main__":
    main()
