"""What the network is given in the loop, measured: per world, over the perception calls of `zhang`
episodes on training-band seeds (never benchmark seeds).

Prints, per world: windows, the share of input voxels occupied (above the floor layer), of the floor
layer known, of the window never observed, and the share of observed-occupied input voxels that are
truly free (World.voxelize of the window): the map's rounding error the issue measured at 35 % in the
corridor before depth hits were pushed into the surfaces they hit.

    python benchmarks/bench_loop_inputs.py [--episodes 10]
"""

from __future__ import annotations

import argparse

import numpy as np

from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import make_method
from agrnav.world.generators import TRAIN_SEED_BASE, make_world


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--worlds", default="square_room,corridor")
    args = ap.parse_args()
    print(f"{'world':<14}{'windows':>8}{'occupied %':>12}{'floor known %':>15}{'never observed %':>18}"
          f"{'occupied but truly free %':>27}")
    for env in args.worlds.split(","):
        samples = []
        for i in range(args.episodes):
            run_episode(make_world(env, TRAIN_SEED_BASE + 500 + i), make_method("zhang"), EpisodeConfig(),
                        recorder=samples.append)
        occ = np.stack([s.views.occupied for s in samples])
        truth = np.stack([s.truth_occupied for s in samples])
        observed = np.stack([s.views.observed for s in samples])
        inside = np.stack([s.views.inside for s in samples])
        nf = samples[0].views.floor_layers
        above = occ[..., nf:]
        false_occ = (above & ~truth[..., nf:]).sum() / max(above.sum(), 1)
        print(f"{env:<14}{len(samples):>8}{100 * above[inside[..., nf:]].mean():>12.2f}"
              f"{100 * occ[..., :nf][inside[..., :nf]].mean():>15.1f}"
              f"{100 * (~observed[inside]).mean():>18.1f}{100 * false_occ:>27.2f}")


if __name__ == "__main__":
    main()
