import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec


def test_index_world_round_trip_and_c_order():
    g = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 50))
    ijk = np.array([[0, 0, 0], [199, 199, 49], [12, 150, 7]])
    xyz = g.index_to_world(ijk)
    np.testing.assert_allclose(xyz[0], [-9.95, -9.95, 0.05])
    np.testing.assert_array_equal(g.world_to_index(xyz), ijk)
    # C order, z fastest: flat = x*Y*Z + y*Z + z (docs/facts.md section 3 for 256x256x32)
    k = GridSpec((0, -25.6, -2), 0.2, (256, 256, 32))
    assert k.flat_index(np.array([1, 2, 3])) == 1 * 8192 + 2 * 32 + 3
    a = np.arange(k.num_voxels).reshape(k.shape)
    assert a[1, 2, 3] == k.flat_index(np.array([1, 2, 3]))


@given(st.lists(st.floats(-20, 20, allow_nan=False), min_size=3, max_size=3))
def test_point_lies_in_its_voxel(p):
    g = GridSpec((-10.0, -5.0, 0.0), 0.25, (80, 40, 20))
    ijk = g.world_to_index(np.array(p))
    lo = g.origin + ijk * g.voxel_m
    assert np.all(lo <= np.array(p) + 1e-9) and np.all(np.array(p) < lo + g.voxel_m + 1e-9)
    assert bool(g.contains_point(np.array(p))) == bool(g.contains_index(ijk))


def test_negative_and_upper_bound_indices_are_outside_never_wrapped():
    g = GridSpec((0, 0, 0), 1.0, (4, 4, 4))
    pts = np.array([[-0.5, 1, 1], [4.0, 1, 1], [3.999, 3.999, 3.999], [np.nan, 1, 1]])
    assert g.contains_point(pts).tolist() == [False, False, True, False]
    occ = g.points_to_occupancy(pts)
    assert occ.sum() == 1 and occ[3, 3, 3]


def test_centered_window_puts_robot_in_the_middle():
    g = GridSpec.centered((2.0, -1.0, -0.2), 0.2, (64, 64, 16))
    np.testing.assert_allclose(g.origin_m, (2.0 - 6.4, -1.0 - 6.4, -0.2))
    assert g.world_to_index(np.array([2.0, -1.0, 0.05])).tolist() == [32, 32, 1]


def test_from_bounds_covers_box():
    g = GridSpec.from_bounds((-10, -10, 0), (10, 10, 5), 0.1)
    assert g.shape == (200, 200, 50)
    np.testing.assert_allclose(g.max_m, (10, 10, 5))


@pytest.mark.parametrize("kwargs,word", [
    (dict(origin_m=(0, 0, 0), voxel_m=0.0, shape=(2, 2, 2)), "voxel_m"),
    (dict(origin_m=(0, 0, 0), voxel_m=float("nan"), shape=(2, 2, 2)), "voxel_m"),
    (dict(origin_m=(0, 0, 0), voxel_m=-1.0, shape=(2, 2, 2)), "voxel_m"),
    (dict(origin_m=(0, float("inf"), 0), voxel_m=0.1, shape=(2, 2, 2)), "origin_m"),
    (dict(origin_m=(0, 0, 0), voxel_m=0.1, shape=(2, 0, 2)), "shape"),
    (dict(origin_m=(0, 0, 0), voxel_m=0.1, shape=(2, 2)), "shape"),
    (dict(origin_m=(0, 0, 0), voxel_m=1e-6, shape=(10**6, 10**6, 10**3)), "limit"),
])
def test_bad_grids_are_errors_before_allocation(kwargs, word):
    with pytest.raises(BadArgumentError, match=word):
        GridSpec(**kwargs)


def test_dict_round_trip():
    g = GridSpec((1.5, -2.0, 0.0), 0.2, (8, 16, 4))
    assert GridSpec.from_dict(g.to_dict()) == g
