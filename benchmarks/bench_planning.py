"""Planning speed and energy figures (targets: docs/decisions.md, "Speed targets"): prints median and p90 over seeds.

    python benchmarks/bench_planning.py [--seeds 10] [--episodes 5]

On the 20 x 20 x 5 m square room at 0.1 m (full voxelised map, inflation one voxel), per seed:
  * one search from the world's start towards its goal at the default horizon (10 m) and at the parents'
    5 m, side by side: time and node counts;
  * one optimisation of the fitted search path (<= 300 evaluations, 5 ms budget): time, evaluations;
  * one full replan (Planner.plan: search + fit + optimise + checks) with the map and ESDF prebuilt;
  * numba vs pure Python for the search expansion on the first seed (the same search, py_func);
  * route guidance's map on the first seed: built, and given again from its memo (heuristics.route_detour_factor_memo);
and over `--episodes` seeds a receding-horizon trip start -> goal with the accumulated air cost
(AGRNav here) and with the parent's frontier-only penalty (otherwise identical), comparing energy
and air time. Wall-clock times on a shared machine: compare within one run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agrnav.bench.plan_demo import build_map
from agrnav.config import replace
from agrnav.paper import PARENT_HORIZON_M
from agrnav.planning import heuristics
from agrnav.planning import kinodynamic as kino
from agrnav.planning.bspline import fit_bspline
from agrnav.planning.kinodynamic import SearchConfig, search
from agrnav.planning.optimizer import OptimizerConfig, optimize
from agrnav.planning.planner import Planner, PlannerConfig
from agrnav.planning.receding import receding_horizon
from agrnav.planning.state import State
from agrnav.sim.energy import trip_energy
from agrnav.world.generators import make_world


def _stats(xs) -> str:
    a = np.asarray(xs, dtype=float)
    return f"median {np.median(a):9.3f}  p90 {np.percentile(a, 90):9.3f}  (n={a.size})"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--world", default="square_room")
    args = ap.parse_args()

    horizons = (SearchConfig().horizon_m, PARENT_HORIZON_M)
    search_ms = {h: [] for h in horizons}
    expanded = {h: [] for h in horizons}
    stored = {h: [] for h in horizons}
    opt_ms, evals, plan_ms, statuses = [], [], [], []
    maps = []
    for seed in range(args.seeds):
        world = make_world(args.world, seed)
        pmap, _info = build_map(world)
        maps.append((world, pmap))
        g = pmap.grid
        start, goal = np.asarray(world.start_m, float), np.asarray(world.goal_m, float)
        if seed == 0:  # warm the numba caches outside the timings
            search(start, np.zeros(3), goal, pmap.occupied_inflated, g.origin, g.voxel_m)
            Planner().plan(State(start), goal, pmap)
        for h in horizons[::-1]:  # the default (first) last: its result is the one optimised below
            t0 = time.perf_counter()
            res = search(start, np.zeros(3), goal, pmap.occupied_inflated, g.origin, g.voxel_m,
                         SearchConfig(horizon_m=h), time_budget_s=1.0)
            search_ms[h].append((time.perf_counter() - t0) * 1e3)
            expanded[h].append(res.nodes_expanded)
            stored[h].append(res.nodes_stored)
        if res.ok:
            ts, ps, vs, acc = res.sample(0.05)
            fit = fit_bspline(ts, ps, 0.2, start_vel=vs[0], start_acc=acc[0], end_vel=vs[-1], end_acc=acc[-1])
            t0 = time.perf_counter()
            out = optimize(fit, pmap.distance, g.origin, g.voxel_m, OptimizerConfig(), fix_end=False,
                           end_target_m=res.end_state[0])
            opt_ms.append((time.perf_counter() - t0) * 1e3)
            evals.append(out.evaluations)
        t0 = time.perf_counter()
        pr = Planner().plan(State(start), goal, pmap, time_budget_s=1.0)
        plan_ms.append((time.perf_counter() - t0) * 1e3)
        statuses.append(pr.status.value)

    print(f"# planning on {args.world}, 20 x 20 x 5 m at 0.1 m, seeds 0..{args.seeds - 1}")
    for h in horizons:
        print(f"search {h:g} m (ms)         {_stats(search_ms[h])}")
        print(f"  nodes expanded         {_stats(expanded[h])}")
        print(f"  nodes stored           {_stats(stored[h])}")
    h0, h1 = horizons
    print(f"search time ratio {h0:g} m / {h1:g} m: "
          f"{np.median(search_ms[h0]) / max(np.median(search_ms[h1]), 1e-9):.2f} (medians, same run)")
    if opt_ms:
        print(f"optimise (ms)            {_stats(opt_ms)}")
        print(f"  evaluations            {_stats(evals)}")
    print(f"full replan, no ESDF (ms){_stats(plan_ms)}   statuses {sorted(set(statuses))}")

    # numba vs pure Python for the expansion loop (same search on seed 0; Python is slow, so a short one)
    world, pmap = maps[0]
    g = pmap.grid
    start = np.asarray(world.start_m, float)
    near = np.asarray(world.goal_m, float)
    cfg = SearchConfig(max_nodes=3000)
    t0 = time.perf_counter()
    r_nb = search(start, np.zeros(3), near, pmap.occupied_inflated, g.origin, g.voxel_m, cfg, time_budget_s=10)
    t_nb = time.perf_counter() - t0
    compiled = kino._search_chunk
    kino._search_chunk = compiled.py_func
    try:
        t0 = time.perf_counter()
        r_py = search(start, np.zeros(3), near, pmap.occupied_inflated, g.origin, g.voxel_m, cfg, time_budget_s=600)
        t_py = time.perf_counter() - t0
    finally:
        kino._search_chunk = compiled
    print(f"search expansion numba {t_nb * 1e3:.1f} ms vs python {t_py * 1e3:.1f} ms "
          f"({r_nb.nodes_expanded} / {r_py.nodes_expanded} expansions, x{t_py / max(t_nb, 1e-9):.0f})")

    # route guidance's map: built (memo emptied first) against given again from the memo (same map and goal)
    rcfg = SearchConfig(route_guidance=True)
    goal = np.asarray(world.goal_m, float)
    built, memo = [], []
    for _ in range(5):
        heuristics._ROUTE_MEMO.clear()
        t0 = time.perf_counter()
        kino._route_map(pmap.occupied_inflated, g.origin, g.voxel_m, goal, rcfg)
        built.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        kino._route_map(pmap.occupied_inflated, g.origin, g.voxel_m, goal, rcfg)
        memo.append((time.perf_counter() - t0) * 1e3)
    print(f"route map {pmap.occupied_inflated.shape}: built {np.median(built):.1f} ms, from the memo (map digest) "
          f"{np.median(memo):.1f} ms (medians of 5, x{np.median(built) / max(np.median(memo), 1e-9):.0f})")

    # accumulated vs frontier-only air cost
    rows = {"accumulated": [], "frontier-only": []}
    for world, pmap in maps[: args.episodes]:
        for name, frontier in (("accumulated", False), ("frontier-only", True)):
            base = PlannerConfig(time_budget_s=1.0)
            cfg = replace(base, search=replace(base.search, parent_frontier_penalty=frontier))
            run = receding_horizon(Planner(cfg), State(np.asarray(world.start_m, float)),
                                   np.asarray(world.goal_m, float), pmap)
            e = trip_energy(run["t_s"], run["p_m"])
            rows[name].append((run["reached"], e["energy_j"], e["air_time_s"], e["time_s"], e["avg_power_w"]))
    print("air cost        reached  energy J (median)  air time s (median)  trip s (median)  avg power W (median)")
    for name, r in rows.items():
        a = np.array(r, dtype=float)
        ok = a[:, 0] > 0
        sel = a[ok] if ok.any() else a
        print(f"{name:14s}  {int(ok.sum())}/{len(r)}    {np.median(sel[:, 1]):10.0f}        {np.median(sel[:, 2]):8.2f}"
              f"             {np.median(sel[:, 3]):8.2f}        {np.median(sel[:, 4]):8.1f}")


if __name__ == "__main__":
    main()
