"""Voxel traversal against an exact crossing oracle and a dense sampling of each segment."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.traversal import TIE_EPS, mark_all, traverse

GRID = GridSpec((-0.3, 0.1, -0.2), 0.25, (8, 7, 6))


def oracle(grid: GridSpec, o, e) -> list[int]:
    """Cut the clipped segment at every face crossing, floor the midpoint of each piece."""
    o = np.asarray(o, float)
    e = np.asarray(e, float)
    q = (o - grid.origin) / grid.voxel_m
    p = (e - grid.origin) / grid.voxel_m
    d = p - q
    n = np.asarray(grid.shape)
    t0, t1 = 0.0, 1.0
    for a in range(3):
        if d[a] == 0:
            if not (0 <= q[a] < n[a]):
                return []
            continue
        ta, tb = sorted(((0 - q[a]) / d[a], (n[a] - q[a]) / d[a]))
        t0, t1 = max(t0, ta), min(t1, tb)
    end_ijk = tuple(np.floor(p).astype(int))
    start = tuple(np.floor(q).astype(int))
    out = []
    if all(0 <= start[i] < n[i] for i in range(3)) and start != end_ijk:
        out.append(int(np.ravel_multi_index(start, grid.shape)))
    if t0 >= t1:
        return out
    cuts = [t0, t1]
    for a in range(3):
        if d[a] == 0:
            continue
        lo, hi = sorted((q[a], p[a]))
        for k in range(int(np.floor(lo)) + 1, int(np.ceil(hi)) + 1):
            t = (k - q[a]) / d[a]
            if t0 < t < t1:
                cuts.append(t)
    cuts = np.sort(cuts)
    merged = [cuts[0]]
    for c in cuts[1:]:
        if c - merged[-1] > TIE_EPS:
            merged.append(c)
    for a, b in zip(merged[:-1], merged[1:]):
        ijk = tuple(np.floor(q + d * 0.5 * (a + b)).astype(int))
        if ijk == end_ijk:
            break
        if all(0 <= ijk[i] < n[i] for i in range(3)):
            flat = int(np.ravel_multi_index(ijk, grid.shape))
            if not out or out[-1] != flat:
                out.append(flat)
    return out


def dense(grid: GridSpec, o, e, n=20011) -> set[int]:
    # n prime: no sample falls on a simple fraction of the segment, where the "nice" coordinates
    # hypothesis draws put edge and corner crossings that touch a voxel in a single point.
    t = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
    pts = np.asarray(o, float) + t * (np.asarray(e, float) - np.asarray(o, float))
    ijk = grid.world_to_index(pts)
    end_ijk = grid.world_to_index(np.asarray(e, float))
    keep = grid.contains_index(ijk) & ~np.all(ijk == end_ijk, axis=1)
    return set(np.ravel_multi_index(ijk[keep].T, grid.shape).tolist())


coord = st.one_of(
    st.floats(-1.5, 2.6, allow_nan=False),
    # Positions on voxel faces, edges and corners: the tie cases.
    st.integers(-8, 12).map(lambda k: -0.3 + 0.125 * k),
)
point = st.tuples(coord, coord, coord)


@settings(max_examples=200, deadline=None)
@given(o=point, e=point)
def test_traversal_matches_oracle_and_dense_sampling(o, e):
    flat, off = traverse(GRID, np.array(o), np.array([e]))
    got = flat[off[0]:off[1]].tolist()
    assert got == oracle(GRID, o, e)
    assert len(set(got)) == len(got)
    ds = dense(GRID, o, e)
    assert ds <= set(got)
    # Voxels the sampling missed hold only a tiny piece of the segment (shorter than two samples).
    length = float(np.linalg.norm(np.subtract(e, o)))
    for f in set(got) - ds:
        ijk = np.array(np.unravel_index(f, GRID.shape))
        lo = GRID.origin + ijk * GRID.voxel_m
        ts = np.linspace(0, 1, 200001)[:, None]
        pts = np.asarray(o) + ts * np.subtract(e, o)
        inside = np.all((pts >= lo - 1e-12) & (pts <= lo + GRID.voxel_m + 1e-12), axis=1)
        assert inside.sum() * length / 200000 <= 3 * length / 20000 + 1e-9


def test_consecutive_voxels_are_neighbours():
    rng = np.random.default_rng(0)
    ends = rng.uniform(-1, 3, (500, 3))
    flat, off = traverse(GRID, np.array([0.5, 0.8, 0.4]), ends)
    ijk = np.stack(np.unravel_index(flat, GRID.shape), axis=1)
    for r in range(len(ends)):
        seg = ijk[off[r]:off[r + 1]]
        if len(seg) > 1:
            steps = np.abs(np.diff(seg, axis=0))
            assert np.all(steps.max(axis=1) == 1)


def test_axis_aligned_and_end_voxel_excluded():
    g = GridSpec((0.0, 0.0, 0.0), 1.0, (10, 3, 3))
    flat, off = traverse(g, [0.5, 1.5, 1.5], np.array([[7.5, 1.5, 1.5], [7.0, 1.5, 1.5], [0.7, 1.5, 1.5]]))
    as_x = [np.unravel_index(f, g.shape)[0] for f in flat]
    assert as_x[off[0]:off[1]] == [0, 1, 2, 3, 4, 5, 6]
    assert as_x[off[1]:off[2]] == [0, 1, 2, 3, 4, 5, 6]  # end on a face: its voxel is 7 (floor rule)
    assert off[3] == off[2]  # same voxel: nothing traversed
    # Backwards onto a face: the end point x = 3.0 is in voxel 3, which is left out.
    flat, off = traverse(g, [8.5, 1.5, 1.5], np.array([[3.0, 1.5, 1.5]]))
    assert [np.unravel_index(f, g.shape)[0] for f in flat] == [8, 7, 6, 5, 4]


def test_diagonal_through_corners_steps_both_axes():
    g = GridSpec((0.0, 0.0, 0.0), 1.0, (5, 5, 1))
    flat, _ = traverse(g, [0.0, 0.0, 0.5], np.array([[4.5, 4.5, 0.5]]))
    ijk = [tuple(int(v) for v in np.unravel_index(f, g.shape)) for f in flat]
    assert ijk == [(0, 0, 0), (1, 1, 0), (2, 2, 0), (3, 3, 0)]


def test_outside_start_is_clipped_not_dropped_and_exit_stops():
    g = GridSpec((0.0, 0.0, 0.0), 1.0, (4, 4, 4))
    flat, off = traverse(g, [-10.5, 1.5, 1.5], np.array([[20.0, 1.5, 1.5], [-3.0, 1.5, 1.5], [2.5, 1.5, 1.5]]))
    xs = [int(np.unravel_index(f, g.shape)[0]) for f in flat]
    assert xs[off[0]:off[1]] == [0, 1, 2, 3]
    assert off[2] == off[1]  # entirely outside
    assert xs[off[2]:off[3]] == [0, 1]
    # Passing beside the box misses it.
    flat, off = traverse(g, [-1.0, -1.0, 5.0], np.array([[5.0, -1.0, 5.0]]))
    assert len(flat) == 0
    # Far end point (docs/bad_inputs.md row 7): bounded by the grid, not by the length.
    flat, _ = traverse(g, [0.5, 0.5, 0.5], np.array([[1e6, 0.7e6, 0.3e6]]))
    assert 0 < len(flat) <= 12


def test_mark_all_equals_union_of_traversals():
    rng = np.random.default_rng(5)
    ends = rng.uniform(-1, 3, (300, 3))
    o = np.array([[1.0, 0.9, 0.3]])
    mask = np.zeros(GRID.num_voxels, np.uint8)
    total = mark_all(o, ends, GRID.origin, GRID.voxel_m, *GRID.shape, mask)
    flat, off = traverse(GRID, o[0], ends)
    assert total == len(flat)
    expect = np.zeros_like(mask)
    expect[flat] = 1
    np.testing.assert_array_equal(mask, expect)


def test_per_ray_origins_and_input_checks():
    o = np.array([[0.1, 0.2, 0.3], [1.0, 1.1, 0.2]])
    e = np.array([[1.5, 1.5, 1.0], [0.0, 0.3, 0.9]])
    flat, off = traverse(GRID, o, e)
    for r in range(2):
        single, _ = traverse(GRID, o[r], e[r:r + 1])
        np.testing.assert_array_equal(flat[off[r]:off[r + 1]], single)
    ro = e.astype(np.float32)
    ro.flags.writeable = False
    traverse(GRID, o.astype(np.float16), ro)
    with pytest.raises(BadArgumentError, match="ends"):
        traverse(GRID, o[0], e.T)
    with pytest.raises(BadArgumentError, match="origins"):
        traverse(GRID, o[:1], e)
    with pytest.raises(BadArgumentError, match="origins"):
        traverse(GRID, [np.nan, 0, 0], e)
    with pytest.raises(BadArgumentError, match="ends"):
        traverse(GRID, o[0], np.array([[np.inf, 0, 0]]))
    flat, off = traverse(GRID, o[0], np.zeros((0, 3)))
    assert len(flat) == 0 and off.tolist() == [0]
