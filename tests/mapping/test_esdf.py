"""ESDF against a brute-force oracle, local update against global recompute, trilinear query checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.mapping.esdf import EsdfMap, signed_distance, trilinear


def brute_force(occ: np.ndarray, voxel: float, cap: float) -> np.ndarray:
    """The definition, literally: centre-to-centre distance to the nearest voxel of the other kind."""
    idx = np.argwhere(np.ones_like(occ))
    occ_idx = np.argwhere(occ)
    free_idx = np.argwhere(~occ)
    out = np.empty(occ.shape)
    for ijk in idx:
        t = tuple(ijk)
        if occ[t]:
            if len(free_idx) == 0:
                out[t] = -cap
                continue
            d = np.sqrt(((free_idx - ijk) ** 2).sum(1)).min() * voxel
            out[t] = 0.5 * voxel - d
        else:
            if len(occ_idx) == 0:
                out[t] = cap
                continue
            d = np.sqrt(((occ_idx - ijk) ** 2).sum(1)).min() * voxel
            out[t] = d - 0.5 * voxel
    return np.clip(out, -cap, cap)


@settings(max_examples=40, deadline=None)
@given(shape=st.tuples(st.integers(1, 7), st.integers(1, 7), st.integers(1, 5)),
       density=st.floats(0.0, 1.0), seed=st.integers(0, 2**31 - 1),
       voxel=st.sampled_from([0.1, 0.2, 0.35]), cap_vox=st.floats(0.5, 6.0))
def test_signed_distance_matches_brute_force(shape, density, seed, voxel, cap_vox):
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < density
    cap = cap_vox * voxel
    got = signed_distance(occ, voxel, cap)
    assert got.dtype == np.float32 and got.shape == shape
    np.testing.assert_allclose(got, brute_force(occ, voxel, cap), atol=1e-5)


def test_zero_level_on_shared_face():
    occ = np.zeros((6, 3, 3), bool)
    occ[3:] = True
    d = signed_distance(occ, 0.1, 1.0)
    assert d[2, 1, 1] == pytest.approx(0.05) and d[3, 1, 1] == pytest.approx(-0.05)
    grid = GridSpec((0, 0, 0), 0.1, occ.shape)
    e = EsdfMap(grid, occ, 1.0)
    face = grid.origin[0] + 3 * 0.1
    dd, g = e.query([[face, 0.15, 0.15]])
    assert dd[0] == pytest.approx(0.0, abs=1e-6)
    assert g[0, 0] == pytest.approx(-1.0, rel=1e-5)  # distance falls towards the obstacle at +x


def test_bad_inputs_13_edge_maps():
    assert np.all(signed_distance(np.zeros((4, 5, 3), bool), 0.1, 0.7) == np.float32(0.7))
    allocc = signed_distance(np.ones((4, 5, 3), bool), 0.1, 0.7)
    assert np.all(allocc <= 0) and np.all(allocc == np.float32(-0.7))
    assert signed_distance(np.zeros((1, 1, 1), bool), 0.1, 2.0)[0, 0, 0] == np.float32(2.0)
    assert signed_distance(np.ones((1, 1, 1), bool), 0.1, 2.0)[0, 0, 0] == np.float32(-2.0)
    occ = np.zeros((9, 2, 5), bool)
    occ[0, 0, 0] = True
    d = signed_distance(occ, 0.5, 10.0)  # non-cubic: distances along each axis use the same voxel
    assert d[8, 0, 0] == pytest.approx(8 * 0.5 - 0.25)
    assert d[0, 1, 4] == pytest.approx(np.sqrt(1 + 16) * 0.5 - 0.25)


def test_input_dtypes_and_not_mutated():
    rng = np.random.default_rng(3)
    occ = rng.random((5, 6, 4)) < 0.3
    ref = signed_distance(occ, 0.2, 1.0)
    for a in (occ.astype(np.uint8), occ.astype(np.float32), np.asfortranarray(occ)):
        ro = a.copy()
        ro.flags.writeable = False
        np.testing.assert_array_equal(signed_distance(ro, 0.2, 1.0), ref)
        np.testing.assert_array_equal(ro, a)


@pytest.mark.parametrize("bad", [0, -1, float("nan"), float("inf"), "x"])
def test_bad_voxel_and_cap(bad):
    with pytest.raises(BadArgumentError, match="voxel_m"):
        signed_distance(np.zeros((2, 2, 2), bool), bad, 1.0)
    with pytest.raises(BadArgumentError, match="max_distance_m"):
        signed_distance(np.zeros((2, 2, 2), bool), 0.1, bad)


def test_bad_shapes():
    with pytest.raises(BadArgumentError, match="occupied"):
        signed_distance(np.zeros((2, 2), bool), 0.1, 1.0)
    with pytest.raises(BadArgumentError, match="occupied"):
        signed_distance(np.zeros((2, 0, 2), bool), 0.1, 1.0)
    grid = GridSpec((0, 0, 0), 0.1, (3, 3, 3))
    with pytest.raises(BadArgumentError, match=r"occupied: expected shape \(3, 3, 3\)"):
        EsdfMap(grid, np.zeros((3, 3, 2), bool), 1.0)
    e = EsdfMap(grid, np.zeros((3, 3, 3), bool), 1.0)
    for q in (np.zeros((2, 2)), np.zeros(4), [[np.nan, 0, 0]]):
        with pytest.raises(BadArgumentError, match="xyz"):
            e.query(q)


def _random_world(rng, shape, n_boxes):
    occ = np.zeros(shape, bool)
    for _ in range(n_boxes):
        lo = rng.integers(0, shape)
        hi = lo + rng.integers(1, 4, size=3)
        occ[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = True
    return occ


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), cap_vox=st.floats(0.6, 5.0))
def test_update_box_equals_global_recompute(seed, cap_vox):
    rng = np.random.default_rng(seed)
    shape = (24, 20, 10)
    voxel = 0.1
    grid = GridSpec((-1.0, -0.5, 0.0), voxel, shape)
    occ0 = _random_world(rng, shape, 12)
    e = EsdfMap(grid, occ0, cap_vox * voxel)
    lo = rng.integers(0, np.array(shape) - 1)
    hi = lo + rng.integers(1, 9, size=3)
    hi = np.minimum(hi, shape)
    occ1 = occ0.copy()
    box = tuple(slice(a, b) for a, b in zip(lo, hi))
    occ1[box] = rng.random(occ1[box].shape) < 0.4
    out_lo, out_hi = e.update_box(occ1, lo, hi)
    np.testing.assert_array_equal(e.distance, signed_distance(occ1, voxel, cap_vox * voxel))
    np.testing.assert_array_equal(e.occupied, occ1)
    assert np.all(out_lo <= lo) and np.all(out_hi >= hi)
    # The refreshed region is local when the margin is small against the grid.
    if e.margin_voxels * 2 + 8 < min(shape[:2]):
        assert np.prod(out_hi - out_lo) < np.prod(shape)


def test_update_box_ignores_changes_outside_box_and_empty_box():
    grid = GridSpec((0, 0, 0), 0.1, (30, 8, 4))
    occ = np.zeros(grid.shape, bool)
    e = EsdfMap(grid, occ, 0.3)
    occ2 = occ.copy()
    occ2[0, 0, 0] = True  # outside the box below: must not be picked up
    occ2[25, 4, 2] = True
    e.update_box(occ2, (20, 0, 0), (30, 8, 4))
    assert not e.occupied[0, 0, 0] and e.occupied[25, 4, 2]
    assert e.distance[0, 0, 0] == np.float32(0.3) and e.distance[25, 4, 2] == np.float32(-0.05)
    before = e.distance.copy()
    lo, hi = e.update_box(occ2, (5, 5, 5), (5, 6, 6))
    assert np.all(hi == lo)
    np.testing.assert_array_equal(e.distance, before)


def test_distance_is_read_only():
    grid = GridSpec((0, 0, 0), 0.1, (3, 3, 3))
    e = EsdfMap(grid, np.zeros((3, 3, 3), bool), 1.0)
    with pytest.raises(ValueError):
        e.distance[0, 0, 0] = 1.0
    with pytest.raises(ValueError):
        e.occupied[0, 0, 0] = True


def _trilinear_numpy(dist, origin, voxel, p):
    """Independent oracle: scipy map_coordinates (order 1, nearest edge) on clamped index coords."""
    from scipy.ndimage import map_coordinates
    u = (np.asarray(p) - origin) / voxel - 0.5
    u = np.clip(u, 0, np.array(dist.shape) - 1)
    return map_coordinates(dist.astype(np.float64), u.T, order=1, mode="nearest")


def test_query_matches_independent_interpolation_and_fd_gradient():
    rng = np.random.default_rng(7)
    shape = (12, 9, 6)
    grid = GridSpec((-0.6, 0.3, -0.2), 0.1, shape)
    occ = _random_world(rng, shape, 6)
    e = EsdfMap(grid, occ, 0.5)
    lo = grid.origin - 0.3
    hi = grid.max_m + 0.3  # outside the box of centres too: the clamped part
    pts = lo + rng.random((400, 3)) * (hi - lo)
    d, g = e.query(pts)
    np.testing.assert_allclose(d, _trilinear_numpy(e.distance, grid.origin, 0.1, pts), atol=1e-6)
    h = 1e-6
    for ax in range(3):
        step = np.zeros(3)
        step[ax] = h
        fd = (e.query(pts + step)[0] - e.query(pts - step)[0]) / (2 * h)
        # away from cell boundaries (where the interpolant has a kink) the derivative is exact
        u = (pts[:, ax] - grid.origin[ax]) / 0.1 - 0.5
        smooth = np.abs(u - np.round(u)) > 1e-3
        np.testing.assert_allclose(g[smooth, ax], fd[smooth], atol=1e-4)
    outside = (pts < grid.origin + 0.05) | (pts > grid.max_m - 0.05)
    assert np.all(g[outside] == 0.0)


def test_query_on_boundaries_last_cell_and_negative_origin():
    grid = GridSpec((-2.0, -2.0, -1.0), 0.5, (4, 3, 2))
    occ = np.zeros(grid.shape, bool)
    occ[0, 0, 0] = True
    e = EsdfMap(grid, occ, 5.0)
    centres = grid.centers_m().reshape(-1, 3)
    d, g = e.query(centres)  # exactly on cell boundaries, last centres included
    np.testing.assert_allclose(d, e.distance.reshape(-1), atol=1e-6)
    assert np.all(np.isfinite(g))
    corner = grid.max_m  # on the upper box face, beyond the last centre
    dc, gc = e.query_one(corner)
    assert dc == pytest.approx(float(e.distance[-1, -1, -1])) and np.all(gc == 0)
    # One-sided slope at the last centre along x: the last cell's slope.
    p = grid.index_to_world((3, 1, 0))
    _, gl = e.query_one(p)
    assert gl[0] == pytest.approx((e.distance[3, 1, 0] - e.distance[2, 1, 0]) / 0.5, rel=1e-5)


def test_single_voxel_axis_and_1x1x1():
    grid = GridSpec((0, 0, 0), 0.1, (1, 1, 1))
    e = EsdfMap(grid, np.ones((1, 1, 1), bool), 0.4)
    d, g = e.query(np.array([[0.05, 0.05, 0.05], [3.0, -3.0, 9.0]]))
    assert np.all(d == np.float32(-0.4)) and np.all(g == 0)


def test_numba_trilinear_helper_agrees_with_query():
    rng = np.random.default_rng(11)
    grid = GridSpec((0.0, 0.0, 0.0), 0.2, (8, 8, 4))
    e = EsdfMap(grid, _random_world(rng, grid.shape, 4), 1.0)
    p = np.array([0.77, 0.31, 0.42])
    d, gx, gy, gz = trilinear(e.distance, grid.origin, grid.voxel_m, p)
    dq, gq = e.query_one(p)
    assert d == pytest.approx(dq) and np.allclose([gx, gy, gz], gq)
    assert e.query(np.zeros((0, 3)))[0].shape == (0,)


def test_matches_scipy_on_a_room_sized_block():
    from scipy import ndimage
    rng = np.random.default_rng(21)
    occ = _random_world(rng, (40, 33, 20), 30)
    got = signed_distance(occ, 0.1, 10.0)
    outside = ndimage.distance_transform_edt(~occ, sampling=0.1)
    inside = ndimage.distance_transform_edt(occ, sampling=0.1)
    ref = np.clip(np.where(occ, 0.05 - inside, outside - 0.05), -10.0, 10.0)
    np.testing.assert_allclose(got, ref, atol=1e-5)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_nonfinite_occupancy_values_are_refused(bad):
    occ = np.zeros((3, 3, 3), dtype=np.float64)
    occ[1, 1, 1] = bad
    with pytest.raises(BadArgumentError, match="finite"):
        signed_distance(occ, 0.1, 1.0)
    with pytest.raises(BadArgumentError, match="finite"):
        EsdfMap(GridSpec((0, 0, 0), 0.1, (3, 3, 3)), occ, 1.0)


@pytest.mark.parametrize("cap", [2.0, 1.0e7])
def test_all_free_and_all_occupied_grids_are_the_cap_whatever_its_size(cap):
    """docs/bad_inputs.md row 13: +cap everywhere without obstacles, -cap everywhere without free space,
    also for a cap far beyond anything the transform could measure in the grid."""
    assert np.all(signed_distance(np.zeros((3, 4, 2), bool), 1.0, cap) == np.float32(cap))
    assert np.all(signed_distance(np.ones((3, 4, 2), bool), 1.0, cap) == np.float32(-cap))
