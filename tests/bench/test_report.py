import json

import pytest

from agrnav.bench.report import PAPER_TABLE1, summarize, write_summary


def _row(env, method, trial, outcome, time_s=10.0, length=20.0, power=500.0, air=2.0):
    return {"env": env, "method": method, "trial": trial, "outcome": outcome, "time_s": time_s,
            "path_length_m": length, "avg_power_w": power, "energy_j": power * time_s, "air_time_s": air}


def _rows():
    rows = [_row("square_room", "fan", i, "success", 10 + i, 30.0, 900.0 + i) for i in range(3)]
    rows.append(_row("square_room", "fan", 3, "collision", 99.0, 99.0, 99.0))
    rows += [_row("square_room", "agrnav", i, "success", 9.0, 21.0, 450.0, air=0.9) for i in range(4)]
    return rows


def test_summary_counts_means_and_paper_numbers():
    s = summarize(_rows())
    fan = next(e for e in s["rows"] if e["method"] == "fan")
    assert fan["trials"] == 4 and fan["outcomes"]["success"] == 3 and fan["outcomes"]["collision"] == 1
    assert fan["success_pct"] == 75.0 and fan["collision_pct"] == 25.0
    # means over successful trials only: the collision row's 99 s does not count
    assert fan["time_s"] == pytest.approx(11.0) and fan["avg_power_w"] == pytest.approx(901.0)
    lo, hi = fan["success_pct_ci"]
    assert lo < 75.0 < hi
    ag = next(e for e in s["rows"] if e["method"] == "agrnav")
    assert ag["air_time_share"] == pytest.approx(0.1)
    assert ag["time_s_ci"] == [pytest.approx(9.0), pytest.approx(9.0)]  # zero spread
    assert ag["paper"] == PAPER_TABLE1[("square_room", "agrnav")]
    assert s["power_change_vs_zhang"] == []  # no zhang rows here
    ch = s["power_change_vs_fan"][0]
    assert ch["ours_pct"] == pytest.approx(100 * (450 / 901 - 1))
    assert ch["paper_pct"] == pytest.approx(100 * (434.55 / 919.07 - 1))


def test_write_summary_files(tmp_path):
    pj, pm = write_summary(_rows(), tmp_path)
    data = json.loads(pj.read_text())
    assert {e["method"] for e in data["rows"]} == {"fan", "agrnav"}
    md = pm.read_text()
    assert "| square_room | fan | 4 | 75.0 [" in md
    assert "Paper's numbers" in md and "919.07" in md


def test_no_success_gives_na_not_a_crash(tmp_path):
    rows = [_row("corridor", "zhang", i, "timeout") for i in range(2)]
    s = summarize(rows)
    assert s["rows"][0]["time_s"] is None and s["rows"][0]["success_pct"] == 0.0
    _, pm = write_summary(rows, tmp_path)
    assert "n/a" in pm.read_text()


def test_rows_follow_the_papers_order():
    rows = [_row(e, m, 0, "success") for e in ("corridor", "square_room") for m in ("agrnav", "zhang", "fan", "opnet")]
    order = [(e["env"], e["method"]) for e in summarize(rows)["rows"]]
    assert order == [(e, m) for e in ("square_room", "corridor") for m in ("fan", "zhang", "opnet", "agrnav")]


def test_mean_intervals_stay_in_the_metrics_range():
    rows = [_row("corridor", "zhang", 0, "success", 10.0, air=0.2),
            _row("corridor", "zhang", 1, "success", 10.0, air=9.8)]
    e = summarize(rows)["rows"][0]
    assert e["air_time_share_ci"][0] == 0.0 and e["air_time_share_ci"][1] == 1.0
    assert e["air_time_share"] == pytest.approx(0.5)


def test_perception_scores_pool_counts_over_all_trials():
    from agrnav.bench.report import perception_scores, summarize, summary_markdown

    rows = [dict(_row("corridor", "agrnav", 0, "success"), perception_calls=3, unobs_tp=6, unobs_fp=2, unobs_fn=4),
            dict(_row("corridor", "agrnav", 1, "collision"), perception_calls=2, unobs_tp=0, unobs_fp=2, unobs_fn=6),
            dict(_row("corridor", "zhang", 0, "success"), perception_calls=0, unobs_tp=0, unobs_fp=0, unobs_fn=0)]
    q = perception_scores(rows[:2])
    # pooled: tp 6, fp 4, fn 10 (a per-trial mean of precisions would give (0.75 + 0) / 2 instead)
    assert (q["tp"], q["fp"], q["fn"], q["calls"]) == (6, 4, 10, 5)
    assert q["precision"] == 0.6 and q["recall"] == 6 / 16 and q["iou"] == 6 / 20
    assert perception_scores(rows[2:]) is None
    s = summarize(rows)
    by = {e["method"]: e for e in s["rows"]}
    assert by["agrnav"]["perception"] == q and by["zhang"]["perception"] is None
    assert "| corridor | agrnav | 5 | 0.600 | 0.375 | 0.300 |" in summary_markdown(s)


def test_landing_scores_pool_sums_and_count_flights_over_nothing_apart():
    from agrnav.bench.report import landing_scores, summarize, summary_markdown

    def land(trial, outcome, n, nothing, after, least, prompt):
        return dict(_row("square_room", "agrnav_nopred", trial, outcome), landings=n, flights_over_nothing=nothing,
                    air_over_nothing_s=0.5 * nothing, landing_after_s=after, landing_min_s=least,
                    prompt_landings=prompt)

    rows = [land(0, "success", 2, 0, 3.0, 2.0, 1), land(1, "timeout", 2, 1, 4.0, 1.0, 0),
            land(2, "success", 0, 0, 0.0, 0.0, 0)]
    q = landing_scores(rows)
    # 4 landings, 1 over nothing: 3 timed ones, 1 prompt; the ratio of the sums 7 / 3, not a mean of ratios
    assert q == {"landings": 4, "over_nothing": 1, "over_nothing_s": 0.5, "after_s": 7.0, "least_s": 3.0,
                 "ratio": 7.0 / 3.0, "prompt_pct": 100.0 / 3.0}
    assert landing_scores(rows[2:]) is None and landing_scores([_row("corridor", "fan", 0, "success")]) is None
    only_nothing = landing_scores([land(0, "success", 1, 1, 0.0, 0.0, 0)])
    assert only_nothing["ratio"] is None and only_nothing["prompt_pct"] is None
    md = summary_markdown(summarize(rows))
    assert "| square_room | agrnav_nopred | 4 | 1 | 0.5 | 7.0 | 3.0 | 2.33 | 33 |" in md
