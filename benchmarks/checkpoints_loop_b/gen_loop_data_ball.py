"""The loop data of benchmarks/checkpoints_loop_b: benchmarks/train_loop.sh's data stage with the episode rules
it was first made under (the body as a ball, unseen space free). Usage: python gen_loop_data_ball.py [OUT]."""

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
