"""The benchmark rows of seed 0 stay what they were pinned to (tests/bench/golden_rows.json):
a change of behaviour shows here, and is pinned again only on purpose (benchmarks/golden_rows.py)."""

import json

from golden import GOLDEN_FILE, compute_rows, differences


def test_seed_zero_rows_of_every_network_free_method_are_unchanged():
    pinned = json.loads(GOLDEN_FILE.read_text())
    rows = compute_rows()
    assert len(rows) == len(pinned)
    assert differences(pinned, rows) == []


def test_the_comparison_sees_a_changed_row():
    pinned = json.loads(GOLDEN_FILE.read_text())
    changed = [dict(r) for r in pinned]
    changed[0]["energy_j"] *= 1.001
    changed[1]["outcome"] = "timeout"
    assert len(differences(pinned, changed)) == 2
