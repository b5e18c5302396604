"""The body's clearance rule, paired: the same worlds and seeds under `--episode.body-clearance ball` (the
old rule: a ball around the body's lowest point, no walls) and `capsule` (the default: the whole body
sphere, the map's sides and top as obstacles). Prints outcomes, mean energy and air time per world,
method and rule, and the paired energy difference.

    python benchmarks/bench_body_clearance.py --envs square_room,corridor --methods zhang,agrnav_nopred \
        --seeds 0 10 --out runs/capsule/paired.jsonl

Rows are appended to --out (one JSON line per episode); an episode already there is not run again.
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

RULES = ("ball", "capsule")


def run(envs, methods, seeds, out: Path) -> list[dict]:
    from agrnav.sim.episode import EpisodeConfig, run_episode
    from agrnav.sim.methods import make_method
    from agrnav.world.generators import make_world

    done = [json.loads(line) for line in out.read_text().splitlines()] if out.exists() else []
    have = {(r["env"], r["seed"], r["method"], r["bc"]) for r in done}
    with out.open("a") as f:
        for env in envs:
            for s in seeds:
                world = make_world(env, s)
                for m in methods:
                    for bc in RULES:
                        if (env, s, m, bc) in have:
                            continue
                        r = run_episode(world, make_method(m), EpisodeConfig(body_clearance=bc), seed=s).metrics
                        row = {"env": env, "seed": s, "method": m, "bc": bc, "outcome": r["outcome"],
                               "energy_j": r["energy_j"], "air_time_s": r["air_time_s"], "time_s": r["time_s"]}
                        f.write(json.dumps(row) + "\n")
                        f.flush()
                        done.append(row)
    return done


def report(rows: list[dict]) -> None:
    by = collections.defaultdict(dict)
    for r in rows:
        by[(r["env"], r["method"], r["seed"])][r["bc"]] = r
    groups = sorted({(k[0], k[1]) for k in by})
    print("| env | method | pairs | outcomes ball | outcomes capsule | energy kJ ball | capsule | air s ball "
          "| capsule |")
    print("|---|---|---|---|---|---|---|---|---|")
    for env, m in groups:
        pairs = [v for k, v in by.items() if k[:2] == (env, m) and len(v) == 2]
        if not pairs:
            continue
        def mean(rule, key, pairs=pairs):
            return sum(p[rule][key] for p in pairs) / len(pairs)
        oc = {rule: dict(collections.Counter(p[rule]["outcome"] for p in pairs)) for rule in RULES}
        print(f"| {env} | {m} | {len(pairs)} | {oc['ball']} | {oc['capsule']} | {mean('ball', 'energy_j') / 1e3:.2f} | "
              f"{mean('capsule', 'energy_j') / 1e3:.2f} | {mean('ball', 'air_time_s'):.1f} | "
              f"{mean('capsule', 'air_time_s'):.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", default="square_room,corridor")
    ap.add_argument("--methods", default="zhang,agrnav_nopred")
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 10), metavar=("FIRST", "END"))
    ap.add_argument("--out", type=Path, default=Path("runs/capsule/paired.jsonl"))
    args = ap.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    report(run(args.envs.split(","), args.methods.split(","), range(*args.seeds), args.out))


if __name__ == "__main__":
    main()
