"""Energy per trip of methods from several `agrnav bench` runs, paired on the same worlds against one
reference row: each run's methods get the run's label (`agrnav@cost20`), then the benchmark's own paired
comparison (agrnav.bench.report.paired_energy) runs over all of them, with success and air time beside it.
Use it when the runs differ in an `--episode.*` setting, which one bench run cannot mix.

    python benchmarks/paired_runs.py --reference agrnav_nopred@base \\
        base=runs/cost_base cost20=runs/cost_w20 cost60=runs/cost_w60
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path


def labelled_rows(runs: dict[str, Path]) -> list[dict]:
    from agrnav.bench.navigation import read_rows

    rows = []
    for label, folder in runs.items():
        got = read_rows(Path(folder) / "results.jsonl")
        if not got:
            raise SystemExit(f"paired_runs: {folder}/results.jsonl: expected benchmark rows, found none")
        rows += [{**r, "method": f"{r['method']}@{label}"} for r in got]
    return rows


def table(rows: list[dict], reference: str) -> str:
    from agrnav.bench.report import paired_energy

    if not any(r["method"] == reference for r in rows):
        raise SystemExit(f"paired_runs: --reference {reference!r}: expected one of "
                         f"{sorted({r['method'] for r in rows})}")
    n, ok, air, energy = (collections.Counter() for _ in range(4))
    for r in rows:
        k = (r["env"], r["method"])
        n[k] += 1
        if r["outcome"] == "success":
            ok[k] += 1
            air[k] += r["air_time_s"]
            energy[k] += r["energy_j"]
    paired = {(p["env"], p["method"]): p for p in paired_energy(rows, reference)}
    f = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    out = [f"Paired against {reference} (energy per trip, successful trials of both).", "",
           "| env | run | trials | success | energy kJ | air s | pairs | saving % [95 % CI] |",
           "|---|---|---|---|---|---|---|---|"]
    for k in sorted(n):
        p = paired.get(k)
        s = ok[k] or 1
        ci = "" if p is None else f"{f(p['saving_pct'])} [{f(p['saving_pct_ci'][0])}, {f(p['saving_pct_ci'][1])}]"
        out.append(f"| {k[0]} | {k[1]} | {n[k]} | {ok[k]} | {energy[k] / s / 1000:.2f} | {air[k] / s:.2f} | "
                   f"{'-' if p is None else p['pairs']} | {ci or 'reference'} |")
    return "\n".join(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", required=True, help="method@label of the reference row")
    ap.add_argument("runs", nargs="+", help="label=folder of an agrnav bench run")
    a = ap.parse_args(argv)
    runs = {}
    for item in a.runs:
        label, sep, folder = item.partition("=")
        if not sep or not label or not folder:
            raise SystemExit(f"paired_runs: expected label=folder, found {item!r}")
        runs[label] = Path(folder)
    print(table(labelled_rows(runs), a.reference))


if __name__ == "__main__":
    main()
