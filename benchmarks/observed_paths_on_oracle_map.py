"""Could the whole-world oracle have driven the observed-map planner's path? For world seeds 0..N-1 of one world:
`agrnav_nopred`'s driven trace against the planning map `oracle_world` plans on (the whole voxelised world,
inflated by the planner's one rule), sample by sample, beside both methods' energy and air time. A blocked
sample would mean the oracle's map forbids a way the observed-map robot took safely (partial obstacles
inflated less); none blocked means an oracle that spends more lost to its planner, not to its map.

    python benchmarks/observed_paths_on_oracle_map.py [--env square_room] [--seeds 12]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from agrnav.paper import GROUND_Z_M
from agrnav.sim.episode import run_episode
from agrnav.sim.episode_config import EpisodeConfig
from agrnav.sim.methods import make_method
from agrnav.world.generators import make_world


class _FirstMap:
    """Wraps a planner and keeps the first planning map it is given (the oracle's map is known from the start)."""

    def __init__(self, planner) -> None:
        self.planner, self.pmap = planner, None

    def plan(self, start, goal_m, pmap, time_budget_s=None):
        if self.pmap is None:
            self.pmap = pmap
        return self.planner.plan(start, goal_m, pmap, time_budget_s)

    def __getattr__(self, name):
        return getattr(self.planner, name)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="square_room")
    ap.add_argument("--seeds", type=int, default=12)
    args = ap.parse_args()
    cfg = EpisodeConfig()
    blocked_total = 0
    for seed in range(args.seeds):
        world = make_world(args.env, seed)
        oracle = make_method("oracle_world")
        spy = _FirstMap(oracle.planner)
        oracle = dataclasses.replace(oracle, planner=spy)
        ro = run_episode(world, oracle, cfg, seed=seed)
        r = run_episode(world, make_method("agrnav_nopred"), cfg, seed=seed, record_trace=True)
        p = r.trace["p_m"].copy()
        ground = p[:, 2] < GROUND_Z_M
        p[ground, 2] = 0.0  # the planner's ground nodes are at z = 0
        free = spy.pmap.is_free(p)
        blocked_total += int(np.sum(~free))
        print(f"seed {seed}: agrnav_nopred {r.metrics['energy_j'] / 1e3:.2f} kJ, "
              f"{r.metrics['air_time_s']:.2f} s air | "
              f"oracle_world {ro.metrics['energy_j'] / 1e3:.2f} kJ, {ro.metrics['air_time_s']:.2f} s air | "
              f"agrnav_nopred samples blocked on the oracle's map: {int(np.sum(~free & ground))} of "
              f"{int(ground.sum())} on the ground, {int(np.sum(~free & ~ground))} of {int((~ground).sum())} airborne",
              flush=True)
    print(f"blocked samples in all: {blocked_total}")


if __name__ == "__main__":
    main()
