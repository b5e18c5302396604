"""Snapshots of a voxel grid over time, stored as the changes from one snapshot to the next.

An episode's trace (agrnav.sim.episode_state, `record_trace=True`) keeps the observed occupancy and
the prediction layer as the map stood at every replan. Whole grids (1.2 M voxels for the 20 x 20 x 3 m
room at 0.1 m) would cost megabytes per snapshot; between two replans only a few hundred voxels
change, so `ChangeLog` keeps, for each snapshot k, the flat indices (C order, docs/CONTRACTS.md
"Conventions") of the voxels whose value changed and their new values. `replay` rebuilds the grids in
order. The arrays are plain numpy, so they go into the trace's `.npz` as they are.

Values are small unsigned integers (uint8): 0 is "nothing here", what each other value means is the
writer's choice (the episode trace: 1 = observed occupied; a predicted voxel's class, 255 = predicted
without semantics).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from agrnav.errors import BadArgumentError

#: The array names `ChangeLog.arrays(prefix)` writes, after the prefix.
FIELDS = ("t_s", "k", "idx", "val", "shape")


class ChangeLog:
    """Record snapshots of a uint8 grid of fixed shape; each `add` stores only what changed."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.shape = tuple(int(s) for s in shape)
        self._prev = np.zeros(int(np.prod(self.shape)), dtype=np.uint8)
        self._t: list[float] = []
        self._idx: list[np.ndarray] = []
        self._val: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._t)

    @property
    def last_t_s(self) -> float | None:
        """Time of the latest snapshot (None before the first)."""
        return self._t[-1] if self._t else None

    def add(self, t_s: float, values: np.ndarray) -> int:
        """Snapshot `values` (uint8, the log's shape) at time `t_s`; returns the number of changed voxels."""
        v = np.asarray(values)
        if v.shape != self.shape or v.dtype != np.uint8:
            raise BadArgumentError(f"ChangeLog.add values: expected uint8 of shape {self.shape}, "
                                   f"found {v.dtype} of shape {v.shape}")
        if self._t and t_s < self._t[-1]:
            raise BadArgumentError(f"ChangeLog.add t_s: expected >= the last snapshot's {self._t[-1]}, found {t_s}")
        flat = v.reshape(-1)
        changed = np.flatnonzero(flat != self._prev)
        self._t.append(float(t_s))
        self._idx.append(changed.astype(np.int32))
        self._val.append(flat[changed].copy())
        self._prev[changed] = flat[changed]
        return int(changed.size)

    def arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The log as arrays named `prefix + field` (FIELDS): snapshot times [K], the snapshot of each
        change [N] (int32), its flat voxel index [N] (int32), its new value [N] (uint8), the grid shape."""
        n = [len(i) for i in self._idx]
        return {
            f"{prefix}t_s": np.asarray(self._t, dtype=float),
            f"{prefix}k": np.repeat(np.arange(len(n), dtype=np.int32), n),
            f"{prefix}idx": np.concatenate(self._idx) if n else np.zeros(0, np.int32),
            f"{prefix}val": np.concatenate(self._val) if n else np.zeros(0, np.uint8),
            f"{prefix}shape": np.asarray(self.shape, dtype=np.int64),
        }


def has_log(arrays, prefix: str) -> bool:
    """True when `arrays` (a trace dict or an open npz) holds a ChangeLog under `prefix`."""
    names = set(arrays.keys()) if hasattr(arrays, "keys") else set(arrays)
    return all(f"{prefix}{f}" in names for f in FIELDS)


def replay(arrays, prefix: str) -> Iterator[tuple[float, np.ndarray]]:
    """(t_s, grid) of every snapshot in order, rebuilt from `ChangeLog.arrays(prefix)`. The grid is one
    read-only array updated in place between yields: copy it to keep a snapshot."""
    if not has_log(arrays, prefix):
        missing = [f"{prefix}{f}" for f in FIELDS if f"{prefix}{f}" not in set(arrays.keys())]
        raise BadArgumentError(f"replay: expected the change-log arrays {prefix}{{{','.join(FIELDS)}}}, "
                               f"found {missing} missing")
    t = np.asarray(arrays[f"{prefix}t_s"], dtype=float)
    k = np.asarray(arrays[f"{prefix}k"])
    idx = np.asarray(arrays[f"{prefix}idx"])
    val = np.asarray(arrays[f"{prefix}val"], dtype=np.uint8)
    shape = tuple(int(s) for s in np.asarray(arrays[f"{prefix}shape"]))
    if not (len(k) == len(idx) == len(val)) or (len(k) and (k.min() < 0 or k.max() >= len(t))):
        raise BadArgumentError(f"replay {prefix}: expected equal-length k, idx, val with k in 0..{len(t) - 1}, "
                               f"found lengths {len(k)}, {len(idx)}, {len(val)}")
    grid = np.zeros(int(np.prod(shape)), dtype=np.uint8)
    view = grid.reshape(shape).view()
    view.flags.writeable = False
    bounds = np.searchsorted(k, np.arange(len(t) + 1))  # k is sorted: snapshot j's changes are [b_j, b_j+1)
    for j, tj in enumerate(t):
        a, b = bounds[j], bounds[j + 1]
        grid[idx[a:b]] = val[a:b]
        yield float(tj), view
