"""Benchmark worlds: their layouts, and whether knowing the hidden obstacles changes the plan. Prints figures.

    python benchmarks/bench_worlds.py [--seeds 5] [--worlds square_room_wall,corridor_wall,square_room,corridor]
                                      [--episodes 0] [--air-heuristic none|crossing]

Per world and seed:

1. layout: obstacles inside the perimeter, how many are hidden from the start camera
   (`World.hidden_indices`), the fraction of the floor inside the perimeter they cover;
2. ground path with full knowledge: the shortest 2-D path on a 0.1 m grid where every obstacle, low
   or tall, blocks and is inflated by the robot's 0.3 m radius (8-connected Dijkstra, then pulled
   taut along lines of sight), against the straight line; "-" when no pure ground path exists;
3. full-map plans: the simulator's planner (`sim_planner_config`, the `zhang` settings: node budgets,
   no speed compensation) planning receding-horizon from start to goal on the voxelised world with the
   simulator's map height and inflation, once on the whole world ("full") and once on the world
   without its hidden obstacles ("unhidden"). The second plan is what the robot would like to do if the
   hidden obstacles were not there; `x-hidden` counts the hidden obstacles its path runs into (the body
   sphere touches them), i.e. how often the hidden obstacles change the route;
4. with `--episodes K`: K closed-loop episodes (the simulator) of `zhang` (observed map, unknown space
   free) and of `oracle`, the same planner handed the full-map PlanningMap of the world at every replan
   (it knows everything from the start; the episode, tracking and energy meter are the simulator's).
   A world judges occlusion prediction only where `oracle` beats `zhang`. `--air-heuristic` runs both
   with another `SearchConfig.air_heuristic` (the simulator's default is 'none').

Energies use the paper's powers (drive 197.52 W, fly 987.61 W, hover 532.07 W; `agrnav.sim.energy.trip_energy` for the
plans, `sim.energy` in the episodes). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from agrnav.planning.map_view import PlanningMap
from agrnav.planning.planner import Planner
from agrnav.planning.receding import receding_horizon
from agrnav.planning.state import State
from agrnav.sim.energy import trip_energy
from agrnav.sim.episode import EpisodeConfig, map_grid, run_episode
from agrnav.sim.methods import Method, limit_threads, make_method, sim_planner_config
from agrnav.sim.robot import RobotConfig, body_centers
from agrnav.world import Box, World, make_world
from agrnav.world.layout import footprint_mask

ROBOT_RADIUS_M = RobotConfig().radius_m
CELL_M = 0.1


# ----- layout ---------------------------------------------------------------------------------
def is_perimeter(world: World, p) -> bool:
    """A full-height wall box touching the world's side (the generators' `perimeter`)."""
    if not isinstance(p, Box) or p.max_m[2] < world.bounds_max_m[2]:
        return False
    return (p.min_m[0] <= world.bounds_min_m[0] or p.max_m[0] >= world.bounds_max_m[0]
            or p.min_m[1] <= world.bounds_min_m[1] or p.max_m[1] >= world.bounds_max_m[1])


def blocked_floor_fraction(world: World) -> float:
    """Share of the floor inside the perimeter covered by an obstacle's footprint."""
    walls = [p for p in world.obstacles if is_perimeter(world, p)]
    inner = ~footprint_mask(world, walls, 0.0)
    covered = footprint_mask(world, [p for p in world.obstacles if not is_perimeter(world, p)], 0.0)
    return float(np.count_nonzero(covered & inner) / max(np.count_nonzero(inner), 1))


# ----- ground path ----------------------------------------------------------------------------
def _cell(world: World, xy, cell_m: float = CELL_M) -> tuple[int, int]:
    lo = np.asarray(world.bounds_min_m[:2])
    return tuple(int(v) for v in np.floor((np.asarray(xy[:2]) - lo) / cell_m))


#: Steps of the ground-path graph: every primitive (dx, dy) with |dx|, |dy| <= 3, one of each +- pair. Their
#: directions are at most 18.4 degrees apart, so a graph path is at most 1 / cos(9.2 deg) - 1 = 1.3 %
#: longer than the straight segment it stands for (8-connected steps alone: up to 8.2 %).
_STEPS = tuple((dx, dy) for dx in range(0, 4) for dy in range(-3, 4)
               if math.gcd(dx, abs(dy)) == 1 and (dx > 0 or dy > 0))


def _step_cells(dx: int, dy: int) -> np.ndarray:
    """Offsets of the cells the segment from a cell centre to its (dx, dy) neighbour's passes through."""
    t = np.linspace(0.0, 1.0, 8 * max(abs(dx), abs(dy)) + 1)
    return np.unique(np.rint(np.outer(t, (dx, dy)) + 1e-9).astype(int), axis=0)


def ground_path_length(world: World, cell_m: float = CELL_M) -> float:
    """Length (m) of the shortest pure-ground start-goal path around every obstacle, low or tall, inflated
    by the robot radius; inf when there is none. Dijkstra on a grid graph of `_STEPS`, each step allowed
    when every cell its segment crosses is free."""
    free = ~footprint_mask(world, world.obstacles, ROBOT_RADIUS_M, cell_m)
    nx, ny = free.shape
    idx = np.arange(nx * ny).reshape(nx, ny)
    pad = 3
    fp = np.zeros((nx + 2 * pad, ny + 2 * pad), dtype=bool)
    fp[pad:-pad, pad:-pad] = free
    rows, cols, wts = [], [], []
    for dx, dy in _STEPS:
        ok = free.copy()
        for cx, cy in _step_cells(dx, dy):
            ok &= fp[pad + cx:pad + cx + nx, pad + cy:pad + cy + ny]
        # the neighbour must lie in the grid (the padding is blocked, so it does)
        ii, jj = np.nonzero(ok)
        rows.append(idx[ii, jj])
        cols.append(idx[ii + dx, jj + dy])
        wts.append(np.full(len(ii), math.hypot(dx, dy) * cell_m))
    a, b, c = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    g = coo_matrix((np.concatenate([c, c]), (np.concatenate([a, b]), np.concatenate([b, a]))),
                   shape=(nx * ny, nx * ny)).tocsr()
    s, e = _cell(world, world.start_m, cell_m), _cell(world, world.goal_m, cell_m)
    if not (free[s] and free[e]):
        return math.inf
    dist = dijkstra(g, indices=idx[s])
    return float(dist[idx[e]])


# ----- plans on the full map ------------------------------------------------------------------
def full_map(world: World, cfg: EpisodeConfig) -> PlanningMap:
    """The PlanningMap of the whole voxelised world in the simulator's map grid and inflation."""
    grid = map_grid(world, cfg)
    occupied, _cls = world.voxelize(grid)
    return PlanningMap.from_occupancy(grid, occupied, cfg.inflation_m, max_distance_m=cfg.esdf_max_distance_m)


def without_hidden(world: World) -> World:
    hidden = set(world.hidden_indices)
    return dataclasses.replace(world, primitives=tuple(p for i, p in enumerate(world.primitives) if i not in hidden),
                               hidden_indices=())


def hidden_crossed(world: World, p_m: np.ndarray) -> int:
    """How many of the world's hidden obstacles the body sphere touches along the samples p_m [N, 3]."""
    centers = body_centers(p_m, ROBOT_RADIUS_M)
    n = 0
    for i in world.hidden_indices:
        one = dataclasses.replace(world, primitives=(world.primitives[i],), hidden_indices=())
        n += bool(np.any(one.collides_sphere(centers, ROBOT_RADIUS_M)))
    return n


def plan_trip(world: World, pmap: PlanningMap, restarts: int = 3) -> dict:
    """Receding-horizon trip start -> goal (`receding_horizon`). When a plan fails, the trip goes on
    from where it stands, at rest, as the simulator's robot would stop and plan again (`restarts` times)."""
    planner = Planner(sim_planner_config(speed_compensation=False))
    goal = np.asarray(world.goal_m, float)
    state = State(np.asarray(world.start_m, float))
    ts, ps, t0, reached = [], [], 0.0, False
    for _ in range(restarts + 1):
        run = receding_horizon(planner, state, goal, pmap, max_steps=80)
        ts.append(t0 + run["t_s"])
        ps.append(run["p_m"])
        t0 = float(ts[-1][-1])
        reached = run["reached"]
        if reached or len(run["t_s"]) < 2:  # arrived, or no progress even from rest
            break
        state = State(run["p_m"][-1])
    t, p = np.concatenate(ts), np.concatenate(ps)
    return {**trip_energy(t, p), "reached": reached, "p_m": p}


class FullMapPlanner:
    """The planner handed the whole world's map instead of the simulator's observed one (an oracle)."""

    def __init__(self, planner, pmap: PlanningMap) -> None:
        self.planner, self.pmap = planner, pmap

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        return self.planner.plan(start, goal_m, self.pmap, time_budget_s)


def _fmt(v, spec: str, width: int) -> str:
    return f"{'-':>{width}}" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{width}{spec}}"


def _mean(xs) -> float | None:
    return float(np.mean(xs)) if len(xs) else None


def _planner_config(heuristic: str | None):
    """The simulator's planner config (`sim_planner_config`), with another air heuristic when asked."""
    if heuristic is None:
        return None
    from agrnav.config import replace
    from agrnav.planning.planner import PlannerConfig

    base = PlannerConfig()
    return replace(base, search=replace(base.search, air_heuristic=heuristic))


def layout_and_plans(name: str, seeds: int, cfg: EpisodeConfig) -> list[dict]:
    print(f"{'world':18s} {'seed':>4s} {'obst':>4s} {'hid':>3s} {'block%':>6s} {'line m':>6s} {'ground m':>8s} "
          f"{'ratio':>5s} | {'full: E kJ':>10s} {'air s':>5s} {'ok':>2s} | {'unhid: E kJ':>11s} {'air s':>5s} "
          f"{'ok':>2s} {'x-hidden':>8s} | {'s':>4s}")
    rows = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        w = make_world(name, seed)
        line = float(np.linalg.norm(np.subtract(w.goal_m, w.start_m)[:2]))
        ground = ground_path_length(w)
        full = plan_trip(w, full_map(w, cfg))
        unhid = plan_trip(w, full_map(without_hidden(w), cfg))
        r = {"obst": sum(not is_perimeter(w, p) for p in w.obstacles), "hidden": len(w.hidden_indices),
             "block": blocked_floor_fraction(w), "ratio": ground / line, "full": full, "unhid": unhid,
             "crossed": hidden_crossed(w, unhid["p_m"])}
        rows.append(r)
        print(f"{name:18s} {seed:4d} {r['obst']:4d} {r['hidden']:3d} {100 * r['block']:6.1f} {line:6.2f} "
              f"{_fmt(ground, '.2f', 8)} {_fmt(r['ratio'], '.3f', 5)} | {full['energy_j'] / 1e3:10.2f} "
              f"{full['air_time_s']:5.1f} {'y' if full['reached'] else 'n':>2s} | {unhid['energy_j'] / 1e3:11.2f} "
              f"{unhid['air_time_s']:5.1f} {'y' if unhid['reached'] else 'n':>2s} {r['crossed']:8d} | "
              f"{time.perf_counter() - t0:4.0f}", flush=True)
    return rows


def print_means(name: str, rows: list[dict]) -> None:
    """Layout means over all seeds; plan means over the trips that reached the goal (a failed trip stops early,
    so its energy would pull the mean down)."""
    fin = [r["ratio"] for r in rows if math.isfinite(r["ratio"])]

    def m(key: str) -> float:
        return float(np.mean([r[key] for r in rows]))

    def trips(sub: str) -> str:
        ok = [r[sub] for r in rows if r[sub]["reached"]]
        return (f"reached {len(ok)}/{len(rows)} E {_fmt(_mean([t['energy_j'] / 1e3 for t in ok]), '.2f', 5)} kJ"
                f" air {_fmt(_mean([t['air_time_s'] for t in ok]), '.1f', 4)} s")

    print(f"{name:18s} obstacles {m('obst'):5.1f}  hidden {m('hidden'):4.1f}  blocked {100 * m('block'):4.1f} %"
          f"  ground path {len(fin)}/{len(rows)}, ground/line {_fmt(_mean(fin), '.3f', 5)}"
          f"  | full {trips('full')}  | unhidden {trips('unhid')}"
          f"  | unhidden route meets a hidden obstacle {sum(r['crossed'] > 0 for r in rows)}/{len(rows)}")


def closed_loop(name: str, episodes: int, cfg: EpisodeConfig, heuristic: str | None) -> None:
    pc = _planner_config(heuristic)
    runs = {"zhang": [], "oracle": []}
    for seed in range(episodes):
        w = make_world(name, seed)
        runs["zhang"].append(run_episode(w, make_method("zhang", planner_config=pc), cfg, seed=seed).metrics)
        oracle = Method("oracle", planner=FullMapPlanner(Planner(sim_planner_config(False, pc)), full_map(w, cfg)))
        runs["oracle"].append(run_episode(w, oracle, cfg, seed=seed).metrics)
    for meth, ms in runs.items():
        ok = [m for m in ms if m["outcome"] == "success"]
        per_seed = [round(m["energy_j"] / 1e3, 1) if m["outcome"] == "success" else m["outcome"] for m in ms]
        print(f"{name:18s} {meth:6s} success {len(ok)}/{len(ms)}"
              f"  energy {_fmt(_mean([m['energy_j'] / 1e3 for m in ok]), '.2f', 5)} kJ"
              f"  air {_fmt(_mean([m['fly_time_s'] + m['hover_time_s'] for m in ok]), '.1f', 4)} s"
              f"  time {_fmt(_mean([m['time_s'] for m in ok]), '.1f', 4)} s"
              f"  avg power {_fmt(_mean([m['avg_power_w'] for m in ok]), '.0f', 4)} W  per seed kJ {per_seed}")
    both = [(z["energy_j"], o["energy_j"]) for z, o in zip(runs["zhang"], runs["oracle"])
            if z["outcome"] == o["outcome"] == "success"]
    if both:
        z, o = np.array(both).T
        print(f"{name:18s} oracle vs zhang on the {len(both)} seeds both reach: energy "
              f"{100 * (o.sum() / z.sum() - 1):+.1f} % (oracle lower on {int(np.sum(o < z))})", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds per world (0..N-1)")
    ap.add_argument("--worlds", default="square_room_wall,corridor_wall,square_room,corridor")
    ap.add_argument("--episodes", type=int, default=0, help="closed-loop episodes per world of zhang and oracle")
    ap.add_argument("--air-heuristic", choices=("none", "crossing"), default=None,
                    help="closed loop: the search's air heuristic (default: the simulator's, 'none')")
    args = ap.parse_args()
    limit_threads(1)
    cfg = EpisodeConfig()
    worlds = args.worlds.split(",")
    summary = {}
    if args.seeds > 0:
        print("# layout, ground path with full knowledge, full-map plans (full world / world without hidden obstacles)")
        summary = {name: layout_and_plans(name, args.seeds, cfg) for name in worlds}
        print("\n# means over seeds")
        for name, rows in summary.items():
            print_means(name, rows)
    if args.episodes > 0:
        print(f"\n# closed loop, {args.episodes} episodes per world, air heuristic {args.air_heuristic or 'none'}"
              " (means over successes)")
        for name in worlds:
            closed_loop(name, args.episodes, cfg, args.air_heuristic)


if __name__ == "__main__":
    main()
