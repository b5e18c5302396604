"""World generators: registry, determinism, the layout properties the benchmark relies on."""

import hashlib
import math

import numpy as np
import pytest
from scipy import ndimage

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.world import Box, Cylinder, GroundPatch, World, make_world, register_world, world_names
from agrnav.world import generators as gen
from agrnav.world.primitives import FLOOR_CLASSES

SEEDS = range(6)


def test_registry_names():
    assert {"square_room", "corridor", "street"} <= set(world_names())
    with pytest.raises(BadArgumentError, match="square_room"):
        make_world("no_such_world", 0)
    for bad in (-1, 1.5, "3", True):
        with pytest.raises(BadArgumentError):
            make_world("square_room", bad)


def _layout_digest(w) -> str:
    """A digest of everything a generator draws (primitives, start, goal, heading, bounds, hidden set,
    redraws), at 1e-9 m so that a last-bit difference of a libm would not break the pin."""
    rows = []
    for p in w.primitives:
        if isinstance(p, Box):
            tag, parts = "B", (p.min_m, p.max_m)
        elif isinstance(p, Cylinder):
            tag, parts = "C", (p.center_xy_m, (p.radius_m, p.z_min_m, p.z_max_m))
        else:
            tag, parts = "G", (p.min_xy_m, p.max_xy_m)
        rows.append(f"{tag} " + " ".join(f"{v:.9f}" for part in parts for v in part) + f" {p.cls}")
    rows.append(" ".join(f"{v:.9f}" for v in (*w.start_m, *w.goal_m, w.start_yaw_rad, *w.bounds_min_m,
                                                 *w.bounds_max_m)))
    rows.append(f"{w.hidden_indices} {w.resample_count}")
    return hashlib.sha256("\n".join(rows).encode()).hexdigest()[:16]


#: Digests of seeds 0..3 of `square_room` and `corridor` as they were before the foresight worlds
#: (commit b3da8a3), now drawn by `square_room_wall` and `corridor_wall`.
_OLD_LAYOUTS = {
    "square_room_wall": ["08fba3f05c27de0d", "310e65cd88248761", "2079f1cb52c29007", "1c764e7b7553c566"],
    "corridor_wall": ["1c24b7ecb81cef1e", "04936f278fc93b5a", "e81f855afeb59210", "0ffeeadf02012a7d"],
}


@pytest.mark.parametrize("name", sorted(_OLD_LAYOUTS))
def test_wall_worlds_reproduce_the_old_layouts(name):
    worlds = [make_world(name, s) for s in range(4)]
    assert [_layout_digest(w) for w in worlds] == _OLD_LAYOUTS[name]
    assert all(w.name == name for w in worlds)


def test_seed_bands_are_disjoint():
    assert gen.BENCHMARK_SEED_LIMIT <= gen.TRAIN_SEED_BASE < gen.VALID_SEED_BASE < gen.TEST_SEED_BASE
    assert gen.TRAIN_SEED_BASE == 10_000_000 and gen.VALID_SEED_BASE == 20_000_000
    assert gen.TEST_SEED_BASE == 30_000_000


@pytest.mark.parametrize("name", ["square_room", "corridor", "street"])
def test_deterministic_and_seed_dependent(name):
    a, b, c = make_world(name, 7), make_world(name, 7), make_world(name, 8)
    assert a == b
    assert a.primitives != c.primitives


def _ground_blocked_everything(world, cell=0.2):
    """Free cells of the floor plane when *every* obstacle blocks (a robot that cannot fly)."""
    lo = np.asarray(world.bounds_min_m[:2])
    n = np.ceil((np.asarray(world.bounds_max_m[:2]) - lo) / cell).astype(int)
    gx, gy = np.meshgrid(lo[0] + (np.arange(n[0]) + 0.5) * cell, lo[1] + (np.arange(n[1]) + 0.5) * cell,
                         indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.31)], axis=1)
    blocked = world.collides_sphere(pts, 0.3).reshape(gx.shape)
    labels, _ = ndimage.label(~blocked)
    idx = lambda p: tuple(np.clip(((np.asarray(p[:2]) - lo) / cell).astype(int), 0, n - 1))  # noqa: E731
    return labels[idx(world.start_m)], labels[idx(world.goal_m)]


def _heights(world):
    return [p.height_m for p in world.obstacles]


@pytest.mark.parametrize("seed", SEEDS)
def test_square_room_layout(seed):
    w = make_world("square_room", seed)
    assert w.bounds_min_m == (-10, -10, 0) and w.bounds_max_m == (10, 10, 5)
    s, g = np.asarray(w.start_m), np.asarray(w.goal_m)
    assert s[2] == 0 and g[2] == 0 and np.linalg.norm(s - g) >= 16
    assert w.clearance_ok(s[:2], 0.6) and w.clearance_ok(g[:2], 0.6)
    h = [p.height_m for p in w.obstacles if p.cls != 13]
    assert sum(0.8 <= x <= 1.25 for x in h) >= 10 and sum(x >= 2.5 for x in h) >= 5
    # A wall across the room: no ground route from start to goal, while a flying one exists.
    ls, lg = _ground_blocked_everything(w)
    assert ls != 0 and ls != lg
    assert gen.connected_around_tall(w)
    assert {p.cls for p in w.floors} == set(FLOOR_CLASSES)
    xy = np.random.default_rng(0).uniform(-10, 10, (500, 2))
    assert np.all(w.floor_class(xy) != 0)  # the floor covers the room


@pytest.mark.parametrize("seed", SEEDS)
def test_square_room_has_obstacles_hidden_from_start(seed):
    w = make_world("square_room", seed)
    assert len(w.hidden_indices) >= 1
    eye = np.array([w.start_m[0], w.start_m[1], 0.3])
    for i in w.hidden_indices:
        p = w.primitives[i]
        assert isinstance(p, (Box, Cylinder))
        lo = np.array(p.min_m) if isinstance(p, Box) else np.array([*p.center_xy_m, p.z_min_m])
        hi = np.array(p.max_m) if isinstance(p, Box) else np.array([*p.center_xy_m, p.z_max_m])
        target = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, min(0.3, (lo[2] + hi[2]) / 2)])
        d = target - eye
        t, _ = w.raycast(eye[None], d[None])
        alone = World("one", 0, w.bounds_min_m, w.bounds_max_m, (p,), w.start_m, w.goal_m)
        t_own, _ = alone.raycast(eye[None], d[None])
        # The sight line is stopped by something else before it reaches the hidden obstacle.
        assert t[0] < t_own[0] - 1e-6


@pytest.mark.parametrize("seed", SEEDS)
def test_corridor_layout(seed):
    w = make_world("corridor", seed)
    assert w.bounds_min_m == (-1.5, -15, 0) and w.bounds_max_m == (1.5, 15, 5)
    s, g = np.asarray(w.start_m), np.asarray(w.goal_m)
    assert s[2] == 0 and g[2] == 0 and abs(s[1] - g[1]) >= 16
    assert w.clearance_ok(s[:2], 0.6) and w.clearance_ok(g[:2], 0.6)
    assert gen.connected_around_tall(w)
    assert math.isclose(w.start_yaw_rad, math.atan2(g[1] - s[1], g[0] - s[0]))
    inner = [p for p in w.obstacles if not (isinstance(p, Box) and p.height_m == 5.0)]
    assert len(inner) >= 4
    assert len(w.hidden_indices) >= 1
    assert len({p.cls for p in w.floors}) >= 2


@pytest.mark.parametrize("seed", SEEDS)
def test_street_layout(seed):
    w = make_world("street", seed)
    cls = w.classes()
    assert {9, 11, 17, 13} <= cls  # road, sidewalk, terrain, building
    assert cls & {1, 5} and 18 in cls
    assert cls <= {1, 5, 9, 11, 13, 14, 15, 16, 17, 18}
    assert np.linalg.norm(np.subtract(w.start_m, w.goal_m)) >= 16
    assert w.clearance_ok(w.start_m[:2], 0.6)
    floors = [p for p in w.primitives if isinstance(p, GroundPatch)]
    area = sum((p.max_xy_m[0] - p.min_xy_m[0]) * (p.max_xy_m[1] - p.min_xy_m[1]) for p in floors)
    assert area == pytest.approx(40 * 40)  # floor patches tile the street without overlap


def test_street_trees_have_trunk_and_canopy():
    found = False
    for seed in range(10):
        w = make_world("street", seed)
        trunks = [p for p in w.obstacles if p.cls == 16]
        crowns = [p for p in w.obstacles if p.cls == 15 and isinstance(p, Cylinder) and p.z_min_m > 0]
        for t in trunks:
            assert any(c.center_xy_m == t.center_xy_m and c.z_min_m < t.z_max_m for c in crowns)
            found = True
    assert found




@register_world("_test_flaky")
def _flaky(rng):
    """Infeasible (start inside a pillar) unless a coin comes up heads."""
    blocked = rng.random() < 0.8
    prims = (Box((-1, -1, 0), (1, 1, 2), 18),) if blocked else ()
    return {"bounds_min_m": (-5, -5, 0), "bounds_max_m": (5, 5, 3), "primitives": prims,
            "start_m": (0, 0, 0), "goal_m": (3, 0, 0)}


@register_world("_test_never")
def _never(rng):
    rng.random()
    return {"bounds_min_m": (-5, -5, 0), "bounds_max_m": (5, 5, 3), "primitives": (Box((-1, -1, 0), (1, 1, 2), 18),),
            "start_m": (0, 0, 0), "goal_m": (3, 0, 0)}


def test_bounded_resampling_is_reproducible():
    counts = [make_world("_test_flaky", s).resample_count for s in range(20)]
    assert max(counts) > 0
    assert counts == [make_world("_test_flaky", s).resample_count for s in range(20)]
    for s in range(20):
        assert not make_world("_test_flaky", s).primitives  # the accepted layout is the feasible one
    with pytest.raises(AgrnavError, match="no feasible"):
        make_world("_test_never", 0)
