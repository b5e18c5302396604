"""The loop data of benchmarks/checkpoints_loop_b: benchmarks/train_loop.sh's data stage with the episode rules
it was first made under (the body as a ball, unseen space free). Usage: python gen_loop_data_ball.py [OUT].

A draw is reproducible only on the CPU and code that made it. Its `zhang` and `fan` episodes had the same window
counts at commit bafb82d and with today's code on one CPU, but `agrnav` drives with the network in the loop, whose
arithmetic (the CPU's kernels) and the planner rules since then move its episodes. Draw b (6,390 / 488 / 594
windows) came from an AVX2 CPU at commit bafb82d; the same code on an AVX-512-BF16 CPU gives 496 / 602 valid / test
windows, today's code there 6,320 / 491 / 626 (draw c); commit bafb82d on an AMD Zen 3 (AVX2) CPU gives 6,426 / 492 /
601 (draw d, 1,406 s on one core): two AVX2 CPUs do not agree either."""

import os
import sys
import time

from agrnav.sim.episode_config import EpisodeConfig
from agrnav.sim.loop_data import LoopDataConfig, generate_loop_dataset

cfg = LoopDataConfig(worlds=("square_room", "corridor", "square_room_wall", "corridor_wall"),
                     methods=("zhang", "fan", "agrnav"), train_episodes=40, valid_episodes=3, test_episodes=4)
ep = EpisodeConfig(body_clearance="ball", unseen_overhead_m=None)
t0 = time.time()
out = sys.argv[1] if len(sys.argv) > 1 else "data/loop_v1b"
generate_loop_dataset(out, cfg, resume=os.path.exists(os.path.join(out, "index.json")), episode_cfg=ep,
                      progress=lambda s, n: print(f"{time.time() - t0:7.0f}s {s.key} {n}", flush=True))
print("done", time.time() - t0, flush=True)
