"""The search's air-time heuristic: SearchConfig.air_heuristic 'crossing' against 'none'. Prints figures.

1. Full map (the world voxelised, receding horizon, planner defaults): `--seeds` trips per world.
2. Closed loop (the simulator: growing map, unknown = free): `--episodes` episodes per world of the
   methods in `--methods`, with each heuristic.

    python benchmarks/bench_air_heuristic.py --seeds 8 --episodes 5

Means over the trips / episodes that reached the goal; energy by the paper's powers.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agrnav.bench.plan_demo import build_map
from agrnav.config import replace
from agrnav.planning.planner import Planner, PlannerConfig
from agrnav.planning.receding import receding_horizon
from agrnav.planning.state import State
from agrnav.sim.energy import trip_energy
from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import limit_threads, make_method
from agrnav.world.generators import make_world

HEURISTICS = ("none", "crossing")


def _with(cfg: PlannerConfig, heuristic: str) -> PlannerConfig:
    return replace(cfg, search=replace(cfg.search, air_heuristic=heuristic))


def _line(label: str, rows: list[tuple]) -> str:
    a = np.array(rows, dtype=float)
    ok = a[:, 0] > 0
    s = a[ok] if ok.any() else a[:0]
    mean = (lambda k: f"{s[:, k].mean():8.1f}") if ok.any() else (lambda k: "       -")
    return (f"{label:28s} reached {int(ok.sum())}/{len(rows)}  energy J {mean(1)}  air s {mean(2)}  trip s {mean(3)}"
            f"  avg power W {mean(4)}  wall s {a[:, 5].mean():6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="full-map trips per world")
    ap.add_argument("--episodes", type=int, default=5, help="closed-loop episodes per world and method")
    ap.add_argument("--worlds", default="square_room,corridor")
    ap.add_argument("--methods", default="zhang,agrnav")
    args = ap.parse_args()
    worlds = args.worlds.split(",")
    limit_threads(1)
    print("# 1. full map, receding horizon (Planner defaults, 1 s wall-clock budget per plan)")
    for wname in worlds:
        rows = {h: [] for h in HEURISTICS}
        for seed in range(args.seeds):
            world = make_world(wname, seed)
            pmap, _ = build_map(world)
            for h in HEURISTICS:
                t0 = time.perf_counter()
                run = receding_horizon(Planner(_with(PlannerConfig(time_budget_s=1.0), h)),
                                       State(np.asarray(world.start_m, float)), np.asarray(world.goal_m, float), pmap)
                e = trip_energy(run["t_s"], run["p_m"])
                rows[h].append((run["reached"], e["energy_j"], e["air_time_s"], e["time_s"], e["avg_power_w"],
                                time.perf_counter() - t0))
        for h in HEURISTICS:
            print(_line(f"{wname} {h}", rows[h]))
    print("# 2. closed loop (simulator defaults except the heuristic)")
    for wname in worlds:
        for meth in args.methods.split(","):
            for h in HEURISTICS:
                rows = []
                for seed in range(args.episodes):
                    t0 = time.perf_counter()
                    method = make_method(meth, planner_config=_with(PlannerConfig(), h))
                    m = run_episode(make_world(wname, seed), method, EpisodeConfig(), seed=seed).metrics
                    rows.append((m["outcome"] == "success", m["energy_j"], m["air_time_s"], m["time_s"],
                                 m["avg_power_w"], time.perf_counter() - t0))
                print(_line(f"{wname} {meth} {h}", rows), flush=True)


if __name__ == "__main__":
    main()
