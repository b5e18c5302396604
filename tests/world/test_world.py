"""World.voxelize (exact overlap) and World.collides_sphere (exact distances)."""

import itertools
import math

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.world import GROUND_THICKNESS_M, Box, Cylinder, GroundPatch, World


def _world(*prims):
    return World("t", 0, (-50, -50, 0), (50, 50, 50), prims, (0, 0, 0), (1, 0, 0))


def test_box_on_floor_stays_out_of_floor_layer():
    grid = GridSpec.centered((0, 0, -0.2), 0.2, (20, 20, 10))
    w = _world(GroundPatch((-10, -10), (10, 10), 9), Box((0, 0, 0), (1, 1, 1), 13))
    occ, cls = w.voxelize(grid)
    assert occ[:, :, 0].all() and np.all(cls[:, :, 0] == 9)  # layer 0 = floor, under the box too
    box = np.zeros(grid.shape, dtype=bool)
    box[10:15, 10:15, 1:6] = True  # x, y in [0, 1) -> indices 10..14; z in [0, 1) -> layers 1..5
    np.testing.assert_array_equal(occ[:, :, 1:], box[:, :, 1:])
    assert np.all(cls[box] == 13)


def test_thin_wall_is_never_lost():
    grid = GridSpec((0.0, 0.0, 0.0), 0.2, (10, 10, 10))
    occ, cls = _world(Box((0.93, 0, 0), (0.94, 2, 2), 14)).voxelize(grid)
    assert occ[4].all() and not occ[np.arange(10) != 4].any() and np.all(cls[4] == 14)


def test_box_voxelize_matches_supersampling():
    rng = np.random.default_rng(0)
    grid = GridSpec((-1.0, -1.0, -0.5), 0.25, (12, 12, 8))
    for _ in range(10):
        lo = rng.uniform(-1.5, 1.5, 3)
        b = Box(lo, lo + rng.uniform(0.05, 1.5, 3), 1)
        occ, _ = _world(b).voxelize(grid)
        # Oracle: the closed-open overlap of intervals, one axis at a time, by brute force.
        expect = np.ones(grid.shape, dtype=bool)
        for a in range(3):
            edges = grid.origin[a] + np.arange(grid.shape[a] + 1) * grid.voxel_m
            hit = (edges[1:] > b.min_m[a]) & (edges[:-1] < b.max_m[a])
            shape = [1, 1, 1]
            shape[a] = -1
            expect &= hit.reshape(shape)
        np.testing.assert_array_equal(occ, expect)


def test_cylinder_voxelize_matches_supersampling():
    grid = GridSpec((-1.0, -1.0, 0.0), 0.2, (10, 10, 5))
    c = Cylinder((0.13, -0.07), 0.61, 0.1, 0.75, 18)
    occ, cls = _world(c).voxelize(grid)
    centres = grid.centers_m()
    k = 12
    offs = (np.arange(k) + 0.5) / k - 0.5
    found = np.zeros(grid.shape, dtype=bool)
    for dx, dy in itertools.product(offs, offs):
        x = centres[..., 0] + dx * grid.voxel_m
        y = centres[..., 1] + dy * grid.voxel_m
        found |= np.hypot(x - 0.13, y + 0.07) < 0.61
    zc = centres[..., 2]
    found &= (zc + 0.1 > 0.1) & (zc - 0.1 < 0.75)
    assert np.all(occ | ~found)  # every sampled overlap is in the voxelisation
    # Voxels the samples missed must just clip the circle (within a sub-sample of the boundary).
    for i, j, _ in np.argwhere(occ & ~found):
        x0, y0 = grid.origin[0] + i * 0.2, grid.origin[1] + j * 0.2
        qx, qy = np.clip(0.13, x0, x0 + 0.2), np.clip(-0.07, y0, y0 + 0.2)
        assert 0.61 - math.hypot(qx - 0.13, qy + 0.07) < 0.2 / k * 1.5
    assert np.all(cls[occ] == 18) and np.all(cls[~occ] == 0)
    assert not occ[:, :, 4].any()  # z in [0.8, 1.0) is above the top 0.75


def test_priority_obstacle_over_floor_and_later_over_earlier():
    grid = GridSpec((0.0, 0.0, -0.2), 0.2, (5, 5, 10))
    trunk = Cylinder((0.5, 0.5), 0.1, 0.0, 1.0, 16)
    crown = Cylinder((0.5, 0.5), 0.4, 0.8, 1.6, 15)
    floor = GroundPatch((0, 0), (1, 1), 17)
    occ, cls = _world(trunk, crown, floor).voxelize(grid)
    assert cls[2, 2, 0] == 17 and cls[2, 2, 2] == 16 and cls[2, 2, 6] == 15


def test_floor_patch_thickness():
    grid = GridSpec((0.0, 0.0, -1.0), 0.1, (2, 2, 20))
    occ, _ = _world(GroundPatch((0, 0), (1, 1), 9)).voxelize(grid)
    layers = np.flatnonzero(occ[0, 0])
    np.testing.assert_allclose(grid.axis_centers_m(2)[layers], np.arange(-GROUND_THICKNESS_M, 0, 0.1) + 0.05)


def test_voxelize_grid_outside_world_is_empty():
    occ, cls = _world(Box((0, 0, 0), (1, 1, 1), 1)).voxelize(GridSpec((10.0, 10.0, 10.0), 0.5, (4, 4, 4)))
    assert not occ.any() and not cls.any()


def test_voxelize_rejects_non_grid():
    with pytest.raises(BadArgumentError):
        _world().voxelize((0, 0, 0))


def test_sphere_box_exact_distance():
    w = _world(Box((0, 0, 0), (1, 1, 1), 13))
    assert not w.collides_sphere((1.5, 0.5, 0.6), 0.49)
    assert w.collides_sphere((1.5, 0.5, 0.6), 0.51)
    corner = np.array([1.3, 1.3, 1.3])  # distance to the corner (1, 1, 1) = 0.3 sqrt(3)
    d = 0.3 * math.sqrt(3)
    assert not w.collides_sphere(corner, d - 1e-6) and w.collides_sphere(corner, d + 1e-6)
    assert w.collides_sphere((0.5, 0.5, 0.5), 0.0)  # centre inside


def test_sphere_cylinder_exact_distance():
    w = _world(Cylinder((0, 0), 1.0, 1.0, 2.0, 18))
    assert not w.collides_sphere((1.6, 0, 1.5), 0.59) and w.collides_sphere((1.6, 0, 1.5), 0.61)
    # Off the rim of the top cap: radial 0.3 and height 0.4 excess -> distance 0.5.
    assert not w.collides_sphere((1.3, 0, 2.4), 0.499) and w.collides_sphere((1.3, 0, 2.4), 0.501)
    assert not w.collides_sphere((0, 0, 2.5), 0.49) and w.collides_sphere((0, 0, 2.5), 0.51)


def test_sphere_floor_counts_only_below_zero():
    w = _world(GroundPatch((-5, -5), (5, 5), 9))
    assert not w.collides_sphere((0, 0, 0.3), 0.3)
    assert w.collides_sphere((0, 0, 0.29), 0.3)


def test_sphere_vectorised_matches_loop():
    rng = np.random.default_rng(2)
    w = _world(Box((0, 0, 0), (1, 2, 1), 13), Cylinder((3, 0), 0.5, 0, 2, 18), GroundPatch((-5, -5), (5, 5), 9))
    c = rng.uniform(-1, 4, (200, 3))
    many = w.collides_sphere(c, 0.4)
    assert many.dtype == bool and many.shape == (200,)
    assert many.tolist() == [w.collides_sphere(p, 0.4) for p in c]
    assert 20 < many.sum() < 180


@pytest.mark.parametrize("center,radius", [((0, 0, np.nan), 0.3), ((0, 0), 0.3), ((0, 0, 1), -1.0),
                                           ((0, 0, 1), float("nan"))])
def test_sphere_bad_input(center, radius):
    with pytest.raises(BadArgumentError):
        _world().collides_sphere(center, radius)


def test_primitive_validation():
    with pytest.raises(BadArgumentError):
        Box((0, 0, 0), (1, 0, 1), 1)
    with pytest.raises(BadArgumentError):
        Box((0, 0, 0), (1, 1, 1), 20)
    with pytest.raises(BadArgumentError):
        Cylinder((0, 0), 0.0, 0, 1, 18)
    with pytest.raises(BadArgumentError):
        Cylinder((0, 0), 1.0, 1, 1, 18)
    with pytest.raises(BadArgumentError):
        GroundPatch((0, 0), (1, np.inf), 9)


def test_floor_class_lookup():
    w = _world(GroundPatch((-5, -5), (0, 5), 9), GroundPatch((0, -5), (5, 5), 17))
    assert w.floor_class([[-1, 0], [1, 0], [9, 9]]).tolist() == [9, 17, 0]


def test_sphere_collision_matches_sampled_distance():
    """Oracle: the distance to a solid is the minimum over a dense sample of its surface (and 0 inside)."""
    rng = np.random.default_rng(4)
    box = Box((0, 0, 0.5), (1.0, 0.6, 1.3), 13)
    cyl = Cylinder((3, 0), 0.4, 0.2, 1.0, 18)
    g = np.linspace(0, 1, 41)
    u, v = np.meshgrid(g, g, indexing="ij")
    u, v = u.ravel(), v.ravel()
    lo, hi = np.array(box.min_m), np.array(box.max_m)
    faces = []
    for a in range(3):
        b, c = [k for k in range(3) if k != a]
        for side in (lo[a], hi[a]):
            f = np.empty((len(u), 3))
            f[:, a], f[:, b], f[:, c] = side, lo[b] + u * (hi[b] - lo[b]), lo[c] + v * (hi[c] - lo[c])
            faces.append(f)
    ang = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    zs = np.linspace(0.2, 1.0, 40)
    side = np.stack([3 + 0.4 * np.cos(ang)[:, None] + 0 * zs, 0.4 * np.sin(ang)[:, None] + 0 * zs,
                     0 * ang[:, None] + zs], axis=-1).reshape(-1, 3)
    rr = np.linspace(0, 0.4, 20)
    disc = np.stack([3 + rr[:, None] * np.cos(ang), rr[:, None] * np.sin(ang)], axis=-1).reshape(-1, 2)
    caps = np.concatenate([np.c_[disc, np.full(len(disc), 0.2)], np.c_[disc, np.full(len(disc), 1.0)]])
    surface = np.concatenate(faces + [side, caps])
    w = World("t", 0, (-5, -5, 0), (5, 5, 5), (box, cyl), (0, 0, 0), (1, 0, 0))
    centres = rng.uniform([-1, -1, 0.5], [4.5, 1.5, 2.0], (300, 3))
    d = np.min(np.linalg.norm(centres[:, None, :] - surface[None], axis=2), axis=1)
    d = np.minimum(d, centres[:, 2])  # the floor plane z = 0 always counts
    for c, dist in zip(centres, d):
        inside = w.collides_sphere(c, 0.0)
        if inside:
            continue
        # Sampling over-estimates the distance by at most the sample spacing (about 0.03 m).
        assert not w.collides_sphere(c, max(dist - 0.035, 0.0) * 0.999) or dist < 0.035
        assert w.collides_sphere(c, dist + 1e-9)


@pytest.mark.parametrize("start, goal, yaw", [((0, 0, 0), (1, 0, 0), 0.0), ((0, 0, 0), (0, 2, 0), math.pi / 2),
                                              ((1, 1, 0), (-2, -2, 0), -3 * math.pi / 4), ((1, 1, 0), (1, 1, 0), 0.0)])
def test_the_start_yaw_faces_the_goal_unless_given(start, goal, yaw):
    w = World("t", 0, (-5, -5, 0), (5, 5, 5), (), start, goal)
    assert isinstance(w.start_yaw_rad, float) and math.isclose(w.start_yaw_rad, yaw, abs_tol=1e-12)
    given = World("t", 0, (-5, -5, 0), (5, 5, 5), (), start, goal, start_yaw_rad=np.float64(0.25))
    assert type(given.start_yaw_rad) is float and given.start_yaw_rad == 0.25
    for bad in (math.nan, "0", True):
        with pytest.raises(BadArgumentError, match="World.start_yaw_rad: expected a finite number"):
            World("t", 0, (-5, -5, 0), (5, 5, 5), (), start, goal, start_yaw_rad=bad)
