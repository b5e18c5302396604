"""Exact ray-primitive intersection and voxel traversal against analytic answers and brute force."""

import math

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.world import Box, Cylinder, GroundPatch, World
from agrnav.world.primitives import pack_boxes, pack_cylinders
from agrnav.world.raycast import raycast_packed, traverse_voxels


def _world(*prims):
    return World("t", 0, (-50, -50, 0), (50, 50, 50), prims, (0, 0, 0), (1, 0, 0))


def test_box_hit_distance_and_class():
    w = _world(Box((0, 0, 0), (1, 1, 1), 13))
    t, c = w.raycast([[-5, 0.5, 0.5], [0.5, 0.5, 4], [0.5, 3, 0.5]], [[1, 0, 0], [0, 0, -1], [0, -1, 0]])
    np.testing.assert_allclose(t, [5.0, 3.0, 2.0])
    assert c.tolist() == [13, 13, 13]


def test_box_miss_parallel_and_behind():
    w = _world(Box((0, 0, 0), (1, 1, 1), 13))
    t, c = w.raycast([[-5, 2, 0.5], [-5, 0.5, 0.5], [-5, 0.0, 0.5]], [[1, 0, 0], [-1, 0, 0], [1, 0, 0]])
    assert math.isinf(t[0]) and c[0] == 0  # passes beside the box, parallel to the y faces
    assert math.isinf(t[1]) and c[1] == 0  # box behind the origin
    assert t[2] == pytest.approx(5.0) and c[2] == 13  # grazes the closed face y = 0


def test_origin_inside_hits_at_zero():
    w = _world(Box((0, 0, 0), (1, 1, 1), 13), Cylinder((5, 5), 1.0, 0, 2, 18))
    t, c = w.raycast([[0.5, 0.5, 0.5], [5, 5.5, 1]], [[1, 0, 0], [0, 1, 0]])
    assert t.tolist() == [0.0, 0.0] and c.tolist() == [13, 18]


def test_cylinder_side_and_cap():
    w = _world(Cylinder((0, 0), 1.0, 0.0, 2.0, 18))
    t, c = w.raycast([[-5, 0, 1], [0.5, 0, 5], [-5, 0.6, 1], [-5, 1.0 + 1e-9, 1], [-5, 0, 3]],
                     [[1, 0, 0], [0, 0, -1], [1, 0, 0], [1, 0, 0], [1, 0, 0]])
    assert t[0] == pytest.approx(4.0)
    assert t[1] == pytest.approx(3.0)  # the top cap
    assert t[2] == pytest.approx(5 - math.sqrt(1 - 0.36))
    assert math.isinf(t[3]) and math.isinf(t[4])  # just outside the tangent; above the top
    assert c.tolist() == [18, 18, 18, 0, 0]


def test_cylinder_oblique_through_cap_edge():
    # A ray descending at 45 degrees enters through the top cap at radius 0.5, not through the side.
    w = _world(Cylinder((0, 0), 1.0, 0.0, 2.0, 18))
    o = np.array([-2.5, 0, 4.0])
    d = np.array([1, 0, -1]) / math.sqrt(2)
    t, _ = w.raycast(o[None], d[None])
    p = o + t[0] * d
    np.testing.assert_allclose(p, [-0.5, 0, 2.0], atol=1e-12)


def test_nearest_of_several_and_max_range():
    w = _world(Box((10, -1, 0), (11, 1, 2), 13), Cylinder((5, 0), 0.5, 0, 2, 18), GroundPatch((-50, -50), (50, 50), 9))
    t, c = w.raycast([[0, 0, 1]], [[1, 0, 0]])
    assert t[0] == pytest.approx(4.5) and c[0] == 18
    t, c = w.raycast([[0, 0, 1]], [[1, 0, 0]], max_range_m=4.0)
    assert math.isinf(t[0]) and c[0] == 0
    t, c = w.raycast([[0, 0, 1]], [[1, 0, -1]])  # hits the floor top z = 0 at x = 1
    assert t[0] == pytest.approx(math.sqrt(2)) and c[0] == 9


def test_unnormalised_dirs_give_metres():
    w = _world(Box((0, 0, 0), (1, 1, 1), 13))
    t, _ = w.raycast([[-5, 0.5, 0.5]], [[7, 0, 0]])
    assert t[0] == pytest.approx(5.0)


@pytest.mark.parametrize("origins,dirs", [
    ([[0, 0, np.nan]], [[1, 0, 0]]),
    ([[0, 0, 0]], [[0, 0, 0]]),
    ([[0, 0]], [[1, 0]]),
    ([[0, 0, 0], [1, 1, 1]], [[1, 0, 0]]),
])
def test_bad_rays_raise(origins, dirs):
    with pytest.raises(BadArgumentError):
        _world(Box((0, 0, 0), (1, 1, 1), 13)).raycast(origins, dirs)


def _inside(p, boxes, cyls):
    """bool [M] of points inside any primitive, and the class of the first containing one."""
    ins = np.zeros(len(p), dtype=bool)
    for b in boxes:
        ins |= np.all((p >= b[:3]) & (p <= b[3:]), axis=1)
    for c in cyls:
        ins |= (np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) <= c[2]) & (p[:, 2] >= c[3]) & (p[:, 2] <= c[4])
    return ins


def test_random_rays_match_ray_marching():
    rng = np.random.default_rng(1)
    boxes, cyls = [], []
    for _ in range(6):
        lo = rng.uniform(-4, 3, 3)
        boxes.append(Box(lo, lo + rng.uniform(0.2, 2, 3), int(rng.integers(1, 20))))
        cyls.append(Cylinder(rng.uniform(-4, 4, 2), rng.uniform(0.1, 1), rng.uniform(-3, 0), rng.uniform(0.5, 3),
                             int(rng.integers(1, 20))))
    pb, cb = pack_boxes(boxes)
    pc, cc = pack_cylinders(cyls)
    n = 200
    o = rng.uniform(-8, 8, (n, 3))
    d = rng.uniform(-3, 3, (n, 3)) - o  # aimed into the cluster, so that most rays hit something
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t, cls = raycast_packed(o, d, 20.0, pb, cb, pc, cc)
    step = 2e-3
    ts = np.arange(0, 20, step)
    hits = 0
    for i in range(n):
        ins = _inside(o[i] + ts[:, None] * d[i], pb, pc)
        k = np.flatnonzero(ins)
        if len(k) == 0:
            # A miss, or a hit so grazing that the march steps over it.
            assert math.isinf(t[i]) or _inside((o[i] + t[i] * d[i])[None], pb, pc)[0]
            continue
        hits += 1
        assert ts[k[0]] - step <= t[i] <= ts[k[0]] + 1e-9
    assert hits > 60


def test_traverse_voxels_matches_dense_sampling():
    grid = GridSpec((-2.0, -2.0, -1.0), 0.25, (16, 16, 8))
    rng = np.random.default_rng(3)
    n = 200
    o = rng.uniform(-3, 3, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ln = rng.uniform(0.1, 5, n)
    for i in range(n):
        got = traverse_voxels(grid, o[i:i + 1], d[i:i + 1], ln[i:i + 1])
        ts = np.linspace(0, ln[i], 20000)
        dense = grid.points_to_occupancy(o[i] + ts[:, None] * d[i])
        # Dense samples can only miss a voxel the segment clips by less than the sample spacing.
        assert np.all(got | ~dense)
        extra = np.argwhere(got & ~dense)
        assert len(extra) <= 2, (i, extra)


def test_traverse_exclude_end_keeps_exit_voxels():
    grid = GridSpec((0.0, 0.0, 0.0), 1.0, (5, 1, 1))
    m = traverse_voxels(grid, [[0.5, 0.5, 0.5]], [[1, 0, 0]], [3.0], include_end=False)
    assert m[:, 0, 0].tolist() == [True, True, True, False, False]
    m = traverse_voxels(grid, [[0.5, 0.5, 0.5]], [[1, 0, 0]], [30.0], include_end=False)
    assert m.all()  # the segment ends outside the grid, so every voxel it crossed counts
    m = traverse_voxels(grid, [[-3, 0.5, 0.5]], [[1, 0, 0]], [4.2])
    assert m[:, 0, 0].tolist() == [True, True, False, False, False]


def test_xy_index_equals_brute_force_on_generated_worlds():
    from agrnav.world import CameraPose, DepthCamera, make_world
    from agrnav.world.raycast import build_xy_index, raycast_indexed

    cam = DepthCamera(__import__("agrnav.world", fromlist=["CameraConfig"]).CameraConfig(stride_px=6))
    rng = np.random.default_rng(5)
    for name in ("square_room", "corridor", "street"):
        w = make_world(name, 3)
        pk = w._packed
        for _ in range(3):
            lo, hi = np.asarray(w.bounds_min_m), np.asarray(w.bounds_max_m)
            pose = CameraPose(rng.uniform(lo + 0.5, hi - 0.5) * [1, 1, 0.5], rng.uniform(-3, 3), rng.uniform(-1, 1))
            r = cam.cast(w, pose)
            o = np.broadcast_to(r.origin_m, r.dirs.shape)
            args = (pk["ray_boxes"], pk["ray_box_cls"], pk["cyls"], pk["cyl_cls"])
            for max_t in (r.max_t_m, np.inf):
                tb, cb = raycast_packed(o, r.dirs, max_t, *args)
                for cell in (None, 0.37, 5.0):
                    ti, ci = raycast_indexed(o, r.dirs, max_t, *args, build_xy_index(pk["ray_boxes"], pk["cyls"], cell))
                    np.testing.assert_array_equal(ti, tb)
                    np.testing.assert_array_equal(ci, cb)


def test_xy_index_ties_and_rays_from_outside():
    # A box standing on a floor tile: rays hitting the shared base edge get the same class either way.
    boxes, bcls = pack_boxes([Box((0, 0, 0), (1, 1, 1), 13), Box((-5, -5, -0.2), (5, 5, 0), 9)])
    cyls, ccls = pack_cylinders([Cylinder((3, 3), 0.5, 0, 2, 18)])
    from agrnav.world.raycast import build_xy_index, raycast_indexed
    o = np.array([[-20, 0.5, 0.0], [-20, -20, 1.0], [3, 3, 10], [50, 50, 50], [0.5, 0.5, 5]])
    d = np.array([[1, 0, 0], [1, 1, 0], [0, 0, -1], [1, 0, 0], [0, 0, -1]], dtype=float)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tb, cb = raycast_packed(o, d, np.inf, boxes, bcls, cyls, ccls)
    ti, ci = raycast_indexed(o, d, np.inf, boxes, bcls, cyls, ccls, build_xy_index(boxes, cyls, 0.5))
    np.testing.assert_array_equal(ti, tb)
    np.testing.assert_array_equal(ci, cb)
    assert cb.tolist() == [9, 13, 18, 0, 13]  # the first ray grazes the floor top from its edge
    assert tb[0] == pytest.approx(15.0)
