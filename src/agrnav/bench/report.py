"""Benchmark summary in the layout of the AGRNav paper's Table 1, with confidence intervals.

Table 1 of the paper reports, per environment and method over 100 trials: success rate, travel
time, path length and average power (energy / time). We add energy, the share of time spent in
the air, and the counts of collisions and planner failures, each with a 95 % interval (Wilson for
proportions, Student's t for means; agrnav.bench.stats), and print the paper's numbers beside
ours, labelled as the paper's. Time, length, power, energy and air-time share are averaged over
the successful trials only, as a failed trip has no arrival time; the success rate counts every
trial, including trials that crashed or raised (a method that crashes has failed). Mean intervals
are clipped to the metric's range (>= 0; air-time share <= 1).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from agrnav.bench.stats import mean_interval, wilson_interval

#: AGRNav paper, Table 1 (simulation, 100 trials, max speed 2.5 m/s):
#: success %, time s, length m, average power W.
PAPER_TABLE1: dict[tuple[str, str], dict[str, float]] = {
    ("square_room", "fan"): {"success_pct": 85.0, "time_s": 13.13, "path_length_m": 33.79, "avg_power_w": 919.07},
    ("square_room", "zhang"): {"success_pct": 95.0, "time_s": 12.05, "path_length_m": 23.09, "avg_power_w": 793.30},
    ("square_room", "opnet"): {"success_pct": 91.0, "time_s": 12.90, "path_length_m": 32.12, "avg_power_w": 888.04},
    ("square_room", "agrnav"): {"success_pct": 98.0, "time_s": 11.02, "path_length_m": 21.82, "avg_power_w": 434.55},
    ("corridor", "fan"): {"success_pct": 88.0, "time_s": 21.24, "path_length_m": 33.10, "avg_power_w": 565.24},
    ("corridor", "zhang"): {"success_pct": 97.0, "time_s": 16.97, "path_length_m": 30.69, "avg_power_w": 519.20},
    ("corridor", "opnet"): {"success_pct": 90.0, "time_s": 18.45, "path_length_m": 32.85, "avg_power_w": 534.11},
    ("corridor", "agrnav"): {"success_pct": 98.0, "time_s": 17.50, "path_length_m": 29.82, "avg_power_w": 445.61},
}

#: Every outcome a trial row can carry (episode outcomes plus the runner's own).
OUTCOMES = ("success", "collision", "planner_failure", "timeout", "crash", "error", "trial_timeout")
#: The paper's order of rows; other names follow alphabetically.
ENV_ORDER = ("square_room", "corridor")
METHOD_ORDER = ("fan", "zhang", "agrnav_nopred", "opnet", "agrnav", "agrnav_nosc", "oracle_window", "oracle_world")
#: What prediction is measured against: our planner on the observed map alone.
PAIRED_REFERENCE = "agrnav_nopred"
#: The ceiling that decides whether a world can judge prediction at all.
CEILING = "oracle_world"
#: Rows on other planners without prediction: their share of the ceiling's saving means nothing.
OTHER_PLANNERS = ("fan", "zhang")
_MEANS = ("time_s", "path_length_m", "avg_power_w", "energy_j", "air_time_share")


def _order(env: str, method: str) -> tuple:
    e = ENV_ORDER.index(env) if env in ENV_ORDER else len(ENV_ORDER)
    m = METHOD_ORDER.index(method) if method in METHOD_ORDER else len(METHOD_ORDER)
    return (e, env, m, method)


def _ci(lo: float, hi: float) -> list[float | None]:
    return [None if math.isnan(lo) else lo, None if math.isnan(hi) else hi]


def _num(x: float) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else x


def summarize(rows: list[dict], confidence: float = 0.95) -> dict:
    """Per environment and method: counts, success rate and means with intervals (JSON-safe)."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["env"], r["method"]), []).append(r)
    out: dict = {"confidence": confidence, "rows": []}
    for (env, method), rs in sorted(groups.items(), key=lambda kv: _order(*kv[0])):
        n = len(rs)
        counts = {o: sum(1 for r in rs if r.get("outcome") == o) for o in OUTCOMES}
        ok = [r for r in rs if r.get("outcome") == "success"]
        lo, hi = wilson_interval(counts["success"], n, confidence)
        entry = {
            "env": env, "method": method, "trials": n, "outcomes": counts,
            "success_pct": 100.0 * counts["success"] / n, "success_pct_ci": _ci(100 * lo, 100 * hi),
            "collision_pct": 100.0 * counts["collision"] / n,
            "collision_pct_ci": _ci(*(100 * v for v in wilson_interval(counts["collision"], n, confidence))),
            "planner_failure_pct": 100.0 * counts["planner_failure"] / n,
            "planner_failure_pct_ci": _ci(*(100 * v for v in
                                            wilson_interval(counts["planner_failure"], n, confidence))),
        }
        for key in _MEANS:
            if key == "air_time_share":
                vals = [r["air_time_s"] / r["time_s"] for r in ok if r.get("time_s")]
            else:
                vals = [r[key] for r in ok if r.get(key) is not None]
            m, mlo, mhi = mean_interval(vals, confidence)
            # every metric here is >= 0 and a share <= 1: the t interval is clipped to that range
            mlo = max(mlo, 0.0) if not math.isnan(mlo) else mlo
            if key == "air_time_share" and not math.isnan(mhi):
                mhi = min(mhi, 1.0)
            entry[key] = _num(m)
            entry[key + "_ci"] = _ci(mlo, mhi)
        entry["paper"] = PAPER_TABLE1.get((env, method))
        entry["perception"] = perception_scores(rs)
        entry["landings"] = landing_scores(rs)
        out["rows"].append(entry)
    out["power_change_vs_fan"] = _power_change(out["rows"], "fan")
    # zhang is TABV as published, the paper's reference for AGRNav's power saving
    out["power_change_vs_zhang"] = _power_change(out["rows"], "zhang")
    out["paired_energy"] = paired_energy(rows, PAIRED_REFERENCE, confidence)
    out["world_fitness"] = world_fitness(out["paired_energy"])
    return out


def perception_scores(rows: list[dict]) -> dict | None:
    """In-loop perception over all trials of a method (every trial, failed ones too: the network saw
    those windows): the predicted occupied voxels on never-observed space against the ground truth,
    counts pooled over trials; None for a method that made no perception call."""
    if not any(r.get("perception_calls") for r in rows):
        return None
    from agrnav.sim.episode_state import unobserved_metrics  # the row's own rule, applied to pooled counts

    tp, fp, fn = (sum(int(r.get(k) or 0) for r in rows) for k in ("unobs_tp", "unobs_fp", "unobs_fn"))
    m = unobserved_metrics(tp, fp, fn)
    return {"tp": tp, "fp": fp, "fn": fn, "precision": m["unobs_precision"], "recall": m["unobs_recall"],
            "iou": m["unobs_iou"], "calls": sum(int(r.get("perception_calls") or 0) for r in rows)}


def paired_energy(rows: list[dict], reference: str = PAIRED_REFERENCE, confidence: float = 0.95) -> list[dict]:
    """Energy per trip of each method against `reference` on the same worlds (same env and trial),
    over the trials both finished successfully: mean difference (J) with a Student's t interval on
    the paired differences, and the saving as a share of the reference's mean (positive = saves)."""
    by: dict[tuple[str, str], dict[int, dict]] = {}
    for r in rows:
        if r.get("outcome") == "success" and r.get("energy_j") is not None:
            by.setdefault((r["env"], r["method"]), {})[int(r["trial"])] = r
    res = []
    for (env, method), trials in sorted(by.items(), key=lambda kv: _order(*kv[0])):
        ref = by.get((env, reference))
        if method == reference or ref is None:
            continue
        common = sorted(set(trials) & set(ref))
        d = [trials[t]["energy_j"] - ref[t]["energy_j"] for t in common]
        base = [ref[t]["energy_j"] for t in common]
        m, lo, hi = mean_interval(d, confidence) if d else (math.nan, math.nan, math.nan)
        mean_ref = sum(base) / len(base) if base else math.nan
        res.append({"env": env, "method": method, "reference": reference, "pairs": len(common),
                    "diff_j": _num(m), "diff_j_ci": _ci(lo, hi), "saving_pct": _share(m, mean_ref),
                    "saving_pct_ci": [_share(hi, mean_ref), _share(lo, mean_ref)],
                    "reference_energy_j": _num(mean_ref)})
    return res


def _share(diff_j: float, reference_j: float) -> float | None:
    """A paired energy difference as a saving in % of the reference (positive = saves)."""
    if math.isnan(diff_j) or not reference_j or math.isnan(reference_j):
        return None
    return -100.0 * diff_j / reference_j


def world_fitness(paired: list[dict], ceiling: str = CEILING) -> list[dict]:
    """Per env: can it judge prediction? Only if the ceiling saves energy against the reference with
    the interval clear of zero; then each method's share of the ceiling's saving."""
    out = []
    for c in (p for p in paired if p["method"] == ceiling):
        hi = c["diff_j_ci"][1]
        fit = hi is not None and hi < 0
        captured = {}
        for p in paired:
            if p["env"] == c["env"] and p["method"] != ceiling and c["diff_j"] and p["diff_j"] is not None:
                captured[p["method"]] = 100.0 * p["diff_j"] / c["diff_j"] if fit else None
        out.append({"env": c["env"], "ceiling": ceiling, "reference": c["reference"], "fit": fit,
                    "ceiling_saving_pct": c["saving_pct"], "ceiling_saving_pct_ci": c["saving_pct_ci"],
                    "pairs": c["pairs"], "captured_pct": captured})
    return out


def _power_change(entries: list[dict], reference: str = "fan") -> list[dict]:
    """Relative change of average power of each method against `reference` per env, ours and the paper's."""
    res = []
    by = {(e["env"], e["method"]): e for e in entries}
    for (env, method), e in by.items():
        ref = by.get((env, reference))
        if method == reference or ref is None:
            continue
        ours = None
        if e["avg_power_w"] is not None and ref["avg_power_w"]:
            ours = 100.0 * (e["avg_power_w"] / ref["avg_power_w"] - 1.0)
        p, pf = PAPER_TABLE1.get((env, method)), PAPER_TABLE1.get((env, reference))
        paper = 100.0 * (p["avg_power_w"] / pf["avg_power_w"] - 1.0) if p and pf else None
        res.append({"env": env, "method": method, "reference": reference, "ours_pct": ours, "paper_pct": paper})
    return res


def _fmt(v, ci=None, digits: int = 2, scale: float = 1.0) -> str:
    if v is None:
        return "n/a"
    s = f"{v * scale:.{digits}f}"
    if ci and ci[0] is not None and ci[1] is not None:
        s += f" [{ci[0] * scale:.{digits}f}, {ci[1] * scale:.{digits}f}]"
    return s


def landing_scores(rows: list[dict]) -> dict | None:
    """Landings over all trials of a method (every trial: a flight that ended on the ground counts, whatever
    the outcome), pooled: how many, how many over no obstacle at all (and their air time), and for the others
    the air time after
    each flight's last obstacle against the least time to come down then (agrnav.sim.episode._log_flight):
    their sums, the ratio of the sums and the share of prompt landings (within PROMPT_LANDING_FACTOR of the
    least, plus one step). None for a method that never landed (or rows from before the metric)."""
    n = sum(int(r.get("landings") or 0) for r in rows)
    if n == 0:
        return None
    nothing = sum(int(r.get("flights_over_nothing") or 0) for r in rows)
    after = sum(float(r.get("landing_after_s") or 0.0) for r in rows)
    least = sum(float(r.get("landing_min_s") or 0.0) for r in rows)
    prompt = sum(int(r.get("prompt_landings") or 0) for r in rows)
    nothing_s = sum(float(r.get("air_over_nothing_s") or 0.0) for r in rows)
    over = n - nothing
    return {"landings": n, "over_nothing": nothing, "over_nothing_s": nothing_s, "after_s": after, "least_s": least,
            "ratio": after / least if least > 0 else None,
            "prompt_pct": 100.0 * prompt / over if over > 0 else None}


def summary_markdown(summary: dict, title: str = "Navigation benchmark") -> str:
    """The summary as a Markdown page: our table, then the paper's Table 1 for the same cells."""
    pct = int(round(100 * summary["confidence"]))
    lines = [f"# {title}", ""]
    if summary.get("out_dir"):
        lines += [f"Run folder `{summary['out_dir']}`: seed {summary.get('seed')}, {summary.get('trials')} trials per "
                  f"world and method (world seed = seed + trial).", ""]
    lines += [f"Ours: mean [{pct} % CI]; success by Wilson interval, means by Student's t over successful trials.", "",
              "| env | method | trials | success % | time s | length m | avg power W | energy kJ | air time % "
              "| collisions % | planner failures % | other failures |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in summary["rows"]:
        o = e["outcomes"]
        other = ", ".join(f"{k} {o[k]}" for k in ("timeout", "crash", "error", "trial_timeout") if o[k]) or "-"
        lines.append(
            f"| {e['env']} | {e['method']} | {e['trials']} | {_fmt(e['success_pct'], e['success_pct_ci'], 1)} "
            f"| {_fmt(e['time_s'], e['time_s_ci'])} | {_fmt(e['path_length_m'], e['path_length_m_ci'])} "
            f"| {_fmt(e['avg_power_w'], e['avg_power_w_ci'], 1)} "
            f"| {_fmt(e['energy_j'], e['energy_j_ci'], 2, 1e-3)} "
            f"| {_fmt(e['air_time_share'], e['air_time_share_ci'], 1, 100.0)} "
            f"| {_fmt(e['collision_pct'], e['collision_pct_ci'], 1)} "
            f"| {_fmt(e['planner_failure_pct'], e['planner_failure_pct_ci'], 1)} | {other} |")
    lines += ["", "Paper's numbers (AGRNav paper, Table 1, 100 trials each; not produced by this code):", "",
              "| env | method | success % | time s | length m | avg power W |", "|---|---|---|---|---|---|"]
    for e in summary["rows"]:
        p = e["paper"]
        if p:
            lines.append(f"| {e['env']} | {e['method']} | {p['success_pct']:.1f} | {p['time_s']:.2f} "
                         f"| {p['path_length_m']:.2f} | {p['avg_power_w']:.2f} |")
    for ref, why in (("fan", "the paper's comparison"), ("zhang", "TABV as published, the paper's reference")):
        changes = summary.get(f"power_change_vs_{ref}") or []
        if changes:
            lines += ["", f"Average power against `{ref}` ({why}) in the same environment, over successful "
                          "trials (negative = saves energy):", "",
                      "| env | method | ours % | paper % |", "|---|---|---|---|"]
            for c in changes:
                lines.append(f"| {c['env']} | {c['method']} | {_fmt(c['ours_pct'], None, 1)} "
                             f"| {_fmt(c['paper_pct'], None, 1)} |")
    lines += _perception_markdown(summary)
    lines += _landing_markdown(summary)
    lines += _paired_markdown(summary)
    return "\n".join(lines) + "\n"


def _perception_markdown(summary: dict) -> list[str]:
    rows = [e for e in summary["rows"] if e.get("perception")]
    if not rows:
        return []
    lines = ["", "In-loop perception: the network's predicted occupied voxels on never-observed space inside its "
                 "window (above the floor layer, inside the map) against the ground truth, pooled over all "
                 "trials:", "", "| env | method | calls | precision | recall | IoU |", "|---|---|---|---|---|---|"]
    for e in rows:
        q = e["perception"]
        lines.append(f"| {e['env']} | {e['method']} | {q['calls']} | {_fmt(q['precision'], None, 3)} "
                     f"| {_fmt(q['recall'], None, 3)} | {_fmt(q['iou'], None, 3)} |")
    return lines


def _landing_markdown(summary: dict) -> list[str]:
    rows = [e for e in summary["rows"] if e.get("landings")]
    if not rows:
        return []
    from agrnav.sim.episode import PROMPT_LANDING_FACTOR

    lines = ["", "Landings, pooled over all trials: air time after each flight's last obstacle against the least time "
                 "the vehicle's vertical acceleration limit allows to come down from where it was then; prompt = "
                 f"within {PROMPT_LANDING_FACTOR:g} x that (plus one step); flights over no obstacle counted apart:",
             "",
             "| env | method | landings | over nothing | their air s | air after s | least s | ratio | prompt % |",
             "|---|---|---|---|---|---|---|---|---|"]
    for e in rows:
        q = e["landings"]
        lines.append(f"| {e['env']} | {e['method']} | {q['landings']} | {q['over_nothing']} "
                     f"| {_fmt(q['over_nothing_s'], None, 1)} "
                     f"| {_fmt(q['after_s'], None, 1)} | {_fmt(q['least_s'], None, 1)} | {_fmt(q['ratio'], None, 2)} "
                     f"| {_fmt(q['prompt_pct'], None, 0)} |")
    return lines


def _paired_markdown(summary: dict) -> list[str]:
    paired, fitness = summary.get("paired_energy") or [], summary.get("world_fitness") or []
    if not paired:
        return []
    ref = paired[0]["reference"]
    lines = ["", f"Energy per trip against `{ref}` (the same planner without prediction), paired on the same worlds "
                 f"(trials both finished; positive = saves energy):", "",
             "| env | method | pairs | saving % | mean difference kJ |", "|---|---|---|---|---|"]
    for p in paired:
        lines.append(f"| {p['env']} | {p['method']} | {p['pairs']} | {_fmt(p['saving_pct'], p['saving_pct_ci'], 1)} "
                     f"| {_fmt(p['diff_j'], p['diff_j_ci'], 2, 1e-3)} |")
    for f in fitness:
        verdict = ("fit to judge prediction" if f["fit"] else
                   "NOT fit to judge prediction (the ceiling's saving is not clear of zero)")
        saving = _fmt(f["ceiling_saving_pct"], f["ceiling_saving_pct_ci"], 1)
        lines += ["", f"`{f['env']}`: `{f['ceiling']}` saves {saving}"
                      f" % against `{f['reference']}` over {f['pairs']} pairs: {verdict}."]
        if f["fit"]:
            shares = ", ".join(f"`{m}` {_fmt(v, None, 0)} %" for m, v in f["captured_pct"].items()
                               if m not in OTHER_PLANNERS)
            lines.append(f"Share of the ceiling's saving captured: {shares}.")
    return lines


def write_summary(rows: list[dict], out_dir: str | Path, confidence: float = 0.95,
                  extra: dict | None = None) -> tuple[Path, Path]:
    """Write summary.json and summary.md into `out_dir`; returns both paths."""
    out = Path(out_dir)
    summary = summarize(rows, confidence)
    if extra:
        summary.update(extra)
    pj, pm = out / "summary.json", out / "summary.md"
    pj.write_text(json.dumps(summary, indent=2, allow_nan=False))
    pm.write_text(summary_markdown(summary))
    return pj, pm
