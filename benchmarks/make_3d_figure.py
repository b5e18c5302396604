"""The README's 3D picture: the demo episode drawn with matplotlib, as its Rerun recording shows it.

    python benchmarks/make_3d_figure.py                        # docs/img/demo_3d.png (+ out/demo.rrd with the extra)
    python benchmarks/make_3d_figure.py --env corridor --seed 3 --at 0.6 --out /tmp/c.png

Runs the episode `agrnav demo` runs (same world, method, seed and settings, one thread: the same trace),
writes its recording with `agrnav.viz.rerun_log.log_episode` when rerun-sdk is installed, and draws the
scene at `--at` (a fraction of the episode's sim time) with `agrnav.viz.scene3d.plot_scene_3d`. The Rerun
viewer needs a display or a GPU to render (its `--headless --screenshot-to` mode found no render context on
the CPU-only machine the picture was made on), so the picture is matplotlib's rendering of what the `.rrd`
holds at that time, not a screenshot of the viewer.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="square_room")
    ap.add_argument("--method", default="agrnav")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--at", type=float, default=0.45, help="time of the picture, fraction of the episode (0..1)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "demo_3d.png"))
    ap.add_argument("--rrd", default=str(ROOT / "out" / "demo.rrd"), help="the recording (needs the viewer extra)")
    args = ap.parse_args()
    if not 0.0 <= args.at <= 1.0:
        ap.error(f"--at: expected a fraction in 0..1, found {args.at}")

    from agrnav.sim.episode import EpisodeConfig, run_episode
    from agrnav.sim.methods import limit_threads, make_method
    from agrnav.viz.scene3d import plot_scene_3d
    from agrnav.world.generators import make_world

    t0 = time.perf_counter()
    world = make_world(args.env, args.seed)
    limit_threads(1)  # as agrnav demo
    result = run_episode(world, make_method(args.method), EpisodeConfig(), seed=args.seed, record_trace=True)
    tr = result.trace
    t_pic = args.at * float(tr["t_s"][-1])
    if importlib.util.find_spec("rerun") is not None:
        from agrnav.viz.rerun_log import log_episode

        print(f"recording: {log_episode(tr, world, args.rrd)}")
    m = result.metrics
    title = (f"{args.method} in {args.env} (seed {args.seed}) at t = {t_pic:.1f} s of {m['time_s']:.1f} s "
             f"({m['outcome']}): the scene the .rrd holds then, drawn by matplotlib")
    out = plot_scene_3d(world, tr, args.out, t_s=t_pic, title=title)
    print(json.dumps({"figure": str(out), "outcome": m["outcome"], "time_s": m["time_s"], "t_picture_s": t_pic,
                      "replans": m["replans"], "wall_s": round(time.perf_counter() - t0, 1)}))


if __name__ == "__main__":
    main()
