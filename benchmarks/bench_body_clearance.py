"""The body's rules, paired on the same worlds and seeds. `--pair body`: `--episode.body-clearance ball`
(the old rule: a ball around the body's lowest point, no walls) against `capsule` (the default: the whole
body sphere, the map's sides and top as obstacles). `--pair unseen`: `--episode.unseen-overhead-m null`
(never-observed space is free) against the default 0.5 m. Prints outcomes, mean energy and air time per
world, method and rule.

    python benchmarks/bench_body_clearance.py --pair body --envs square_room,corridor \
        --methods zhang,agrnav_nopred --seeds 0 10 --out runs/capsule/paired.jsonl

Rows are appended to --out (one JSON line per episode); an episode already there is not run again.
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

#: The two rules of each pair: (label, EpisodeConfig overrides); the first is the old one.
PAIRS = {"body": (("ball", {"body_clearance": "ball"}), ("capsule", {"body_clearance": "capsule"})),
         "unseen": (("off", {"unseen_overhead_m": None}), ("on", {"unseen_overhead_m": 0.5}))}


def run(envs, methods, seeds, out: Path, pair: str = "body") -> list[dict]:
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
                    for bc, overrides in PAIRS[pair]:
                        if (env, s, m, bc) in have:
                            continue
                        r = run_episode(world, make_method(m), EpisodeConfig(**overrides), seed=s).metrics
                        row = {"env": env, "seed": s, "method": m, "bc": bc, "outcome": r["outcome"],
                               "energy_j": r["energy_j"], "air_time_s": r["air_time_s"], "time_s": r["time_s"]}
                        f.write(json.dumps(row) + "\n")
                        f.flush()
                        done.append(row)
    return done


def report(rows: list[dict], pair: str = "body") -> None:
    old, new = (label for label, _ in PAIRS[pair])
    rows = [r for r in rows if r["bc"] in (old, new)]
    by = collections.defaultdict(dict)
    for r in rows:
        by[(r["env"], r["method"], r["seed"])][r["bc"]] = r
    groups = sorted({(k[0], k[1]) for k in by})
    print(f"| env | method | pairs | outcomes {old} | outcomes {new} | energy kJ {old} | {new} | air s {old} "
          f"| {new} | pairs that differ |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for env, m in groups:
        pairs = [v for k, v in by.items() if k[:2] == (env, m) and len(v) == 2]
        if not pairs:
            continue
        def mean(rule, key, pairs=pairs):
            return sum(p[rule][key] for p in pairs) / len(pairs)
        oc = {rule: dict(collections.Counter(p[rule]["outcome"] for p in pairs)) for rule in (old, new)}
        differ = sum(p[old]["outcome"] != p[new]["outcome"] or p[old]["energy_j"] != p[new]["energy_j"]
                     for p in pairs)
        print(f"| {env} | {m} | {len(pairs)} | {oc[old]} | {oc[new]} | {mean(old, 'energy_j') / 1e3:.2f} | "
              f"{mean(new, 'energy_j') / 1e3:.2f} | {mean(old, 'air_time_s'):.1f} | "
              f"{mean(new, 'air_time_s'):.1f} | {differ} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pair", choices=sorted(PAIRS), default="body")
    ap.add_argument("--envs", default="square_room,corridor")
    ap.add_argument("--methods", default="zhang,agrnav_nopred")
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 10), metavar=("FIRST", "END"))
    ap.add_argument("--out", type=Path, default=Path("runs/capsule/paired.jsonl"))
    args = ap.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    report(run(args.envs.split(","), args.methods.split(","), range(*args.seeds), args.out, args.pair), args.pair)


if __name__ == "__main__":
    main()
