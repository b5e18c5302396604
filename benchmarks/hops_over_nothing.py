"""Flights with no obstacle under the body (the landing metric's `flights_over_nothing`): how long, how high, and
how much the heading changed across each (horizontal displacement over 3 steps before take-off against 2 steps
after touch-down), for `agrnav_nopred` on world seeds 0..N-1 of both benchmark worlds.

    python benchmarks/hops_over_nothing.py [--seeds 12] [--method agrnav_nopred]
"""

from __future__ import annotations

import argparse

import numpy as np

from agrnav.sim.episode import run_episode
from agrnav.sim.episode_config import EpisodeConfig
from agrnav.sim.methods import make_method
from agrnav.sim.robot import over_obstacle
from agrnav.world.generators import make_world


def _flights(mode: np.ndarray):
    """(start, end) index pairs of the airborne runs of a trace."""
    air = mode != 0
    i = 0
    while i < len(air):
        if air[i]:
            j = i
            while j < len(air) and air[j]:
                j += 1
            yield i, j
            i = j
        else:
            i += 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--method", default="agrnav_nopred")
    args = ap.parse_args()
    cfg = EpisodeConfig()
    turns, heights, durs = [], [], []
    for env in ("corridor", "square_room"):
        for seed in range(args.seeds):
            world = make_world(env, seed)
            r = run_episode(world, make_method(args.method), cfg, seed=seed, record_trace=True)
            t, p = r.trace["t_s"], r.trace["p_m"]
            for i, j in _flights(r.trace["mode"]):
                seg = p[i:j]
                if any(over_obstacle(world, q, cfg.robot) for q in seg):
                    continue
                v0 = p[i] - p[max(i - 3, 0)]
                v1 = p[min(j + 2, len(p) - 1)] - p[j - 1]
                cos = np.dot(v0[:2], v1[:2]) / (np.linalg.norm(v0[:2]) * np.linalg.norm(v1[:2]) + 1e-12)
                turn = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
                turns.append(turn)
                heights.append(float(seg[:, 2].max()))
                durs.append((j - i) * cfg.dt_s)
                print(f"{env} seed {seed}: t {t[i]:.2f} s, {durs[-1]:.2f} s, up to {heights[-1]:.2f} m, "
                      f"heading change {turn:.0f} deg")
    if turns:
        tr = np.array(turns)
        print(f"{len(tr)} hops over nothing: median {np.median(durs):.2f} s, {np.median(heights):.2f} m high, "
              f"heading change median {np.median(tr):.0f} deg, {int(np.sum(tr > 30))} of {len(tr)} above 30 deg")


if __name__ == "__main__":
    main()
