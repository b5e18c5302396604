"""benchmarks/recall_ceiling.py: which never-observed obstacle voxels belong to an obstacle the window saw."""

import importlib.util
from pathlib import Path

import numpy as np

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "recall_ceiling.py"
spec = importlib.util.spec_from_file_location("recall_ceiling", SCRIPT)
rc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rc)


def test_a_hidden_voxel_is_attached_exactly_when_its_obstacle_was_seen_somewhere():
    truth = np.zeros((8, 8, 4), bool)
    truth[0:3, 0:3, 1:3] = True   # box A: one corner voxel observed
    truth[4, 4, 1] = truth[5, 5, 2] = True  # box B: two voxels touching only at a corner (one obstacle), unseen
    truth[7, 0, 1] = True         # box C: lone, unseen
    observed = np.zeros_like(truth)
    observed[0, 0, 1] = True
    observed[7, 7, 3] = True      # observed occupied where nothing truly is (a map error): attaches nothing
    hidden = truth & ~observed
    att = rc.attached_hidden(truth, observed, hidden)
    expected = np.zeros_like(truth)
    expected[0:3, 0:3, 1:3] = True
    expected[0, 0, 1] = False     # observed, so not hidden
    assert np.array_equal(att, expected)
    # seeing B's other voxel (corner-connected) attaches both of B's hidden voxels' component
    observed[5, 5, 2] = True
    att = rc.attached_hidden(truth, observed, truth & ~observed)
    assert att[4, 4, 1] and not att[5, 5, 2] and not att[7, 0, 1]
    # brute force over random grids: attached = hidden and a path of truth voxels to an observed truth voxel
    rng = np.random.default_rng(0)
    for _ in range(20):
        t = rng.random((6, 6, 3)) < 0.3
        o = t & (rng.random(t.shape) < 0.2)
        h = t & ~o
        a = rc.attached_hidden(t, o, h)
        reach = o & t
        while True:  # grow the seen set through 26-neighbours inside t
            grown = reach.copy()
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        shifted = np.zeros_like(reach)
                        src = reach[max(0, -dx):reach.shape[0] - max(0, dx), max(0, -dy):reach.shape[1] - max(0, dy),
                                    max(0, -dz):reach.shape[2] - max(0, dz)]
                        shifted[max(0, dx):max(0, dx) + src.shape[0], max(0, dy):max(0, dy) + src.shape[1],
                                max(0, dz):max(0, dz) + src.shape[2]] = src
                        grown |= shifted & t
            if np.array_equal(grown, reach):
                break
            reach = grown
        assert np.array_equal(a, h & reach)
