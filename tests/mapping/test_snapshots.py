import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.mapping.snapshots import ChangeLog, has_log, replay


def test_replay_rebuilds_every_snapshot_from_the_changes():
    rng = np.random.default_rng(4)
    shape = (7, 5, 3)
    grids = []
    g = np.zeros(shape, dtype=np.uint8)
    log = ChangeLog(shape)
    for k in range(6):
        flip = rng.random(shape) < 0.2
        g = np.where(flip, rng.integers(0, 4, shape), g).astype(np.uint8)
        grids.append(g.copy())
        log.add(0.5 * k, g)
    arrays = log.arrays("x_")
    assert has_log(arrays, "x_") and not has_log(arrays, "y_")
    # only changes are stored: fewer entries than voxels x snapshots
    assert len(arrays["x_idx"]) < g.size * len(grids)
    out = [(t, s.copy()) for t, s in replay(arrays, "x_")]
    assert [t for t, _ in out] == [0.5 * k for k in range(6)]
    for (_, got), want in zip(out, grids):
        np.testing.assert_array_equal(got, want)


def test_an_unchanged_grid_adds_a_snapshot_with_no_changes():
    log = ChangeLog((2, 2, 2))
    g = np.ones((2, 2, 2), dtype=np.uint8)
    assert log.add(0.0, g) == 8
    assert log.add(1.0, g) == 0
    assert len(log) == 2 and log.last_t_s == 1.0
    snaps = [s.copy() for _, s in replay(log.arrays(""), "")]
    assert len(snaps) == 2 and all((s == 1).all() for s in snaps)


def test_bad_snapshots_and_arrays_are_refused_with_names():
    log = ChangeLog((2, 2, 2))
    with pytest.raises(BadArgumentError, match=r"uint8 of shape \(2, 2, 2\)"):
        log.add(0.0, np.zeros((2, 2, 3), dtype=np.uint8))
    with pytest.raises(BadArgumentError, match="uint8"):
        log.add(0.0, np.zeros((2, 2, 2), dtype=bool))
    log.add(1.0, np.zeros((2, 2, 2), dtype=np.uint8))
    with pytest.raises(BadArgumentError, match="t_s"):
        log.add(0.5, np.zeros((2, 2, 2), dtype=np.uint8))
    with pytest.raises(BadArgumentError, match="z_idx"):
        next(replay({k: v for k, v in log.arrays("z_").items() if k != "z_idx"}, "z_"))
