"""World generators: registry, determinism, the layout properties the benchmark relies on."""

import dataclasses
import hashlib
import math

import numpy as np
import pytest
from scipy import ndimage

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.world import Box, Cylinder, GroundPatch, World, make_world, register_world, world_names
from agrnav.world import generators as gen
from agrnav.world.primitives import (
    CLS_BUILDING,
    CLS_CAR,
    CLS_FENCE,
    CLS_OTHER_VEHICLE,
    CLS_POLE,
    FLOOR_CLASSES,
)

SEEDS = range(6)


def test_registry_names():
    assert {"square_room", "corridor", "square_room_wall", "corridor_wall", "street"} <= set(world_names())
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


#: Digests of seeds 0..3 of the benchmark's worlds (the foresight generators): a change of what they draw is
#: deliberate, never a side effect of a refactor (re-pin with the reason in the commit).
_BENCHMARK_LAYOUTS = {
    "square_room": ["dae96a7c379c6d5b", "943d5b5e3afd0185", "31d0cb48ac84a6c7", "b12903d426cb5d1e"],
    "corridor": ["4480f0938a0b56af", "c01da8ebd17dbf91", "3e793d2b10646d49", "425a3e628c25efae"],
}


@pytest.mark.parametrize("name", sorted(_BENCHMARK_LAYOUTS))
def test_benchmark_worlds_keep_their_layouts(name):
    assert [_layout_digest(make_world(name, s)) for s in range(4)] == _BENCHMARK_LAYOUTS[name]


@pytest.mark.parametrize("name", sorted(_OLD_LAYOUTS))
def test_wall_worlds_reproduce_the_old_layouts(name):
    worlds = [make_world(name, s) for s in range(4)]
    assert [_layout_digest(w) for w in worlds] == _OLD_LAYOUTS[name]
    assert all(w.name == name for w in worlds)


def test_seed_bands_are_disjoint():
    assert gen.BENCHMARK_SEED_LIMIT <= gen.TRAIN_SEED_BASE < gen.VALID_SEED_BASE < gen.TEST_SEED_BASE
    assert gen.TRAIN_SEED_BASE == 10_000_000 and gen.VALID_SEED_BASE == 20_000_000
    assert gen.TEST_SEED_BASE == 30_000_000


@pytest.mark.parametrize("name", ["square_room", "corridor", "square_room_wall", "corridor_wall", "street"])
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
def test_square_room_wall_layout(seed):
    w = make_world("square_room_wall", seed)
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


@pytest.mark.parametrize("name", ["square_room_wall", "square_room", "corridor"])
@pytest.mark.parametrize("seed", SEEDS)
def test_benchmark_worlds_have_obstacles_hidden_from_start(name, seed):
    w = make_world(name, seed)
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
def test_corridor_wall_layout(seed):
    w = make_world("corridor_wall", seed)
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


# ----- the foresight worlds: square_room, corridor ------------------------------------------
FORESIGHT_SEEDS = range(20)


def _inner(w):
    """Obstacles other than the perimeter (the full-height boxes along the world's sides)."""
    return [p for p in w.obstacles if not (isinstance(p, Box) and p.height_m == w.bounds_max_m[2])]


def _rect(p):
    return (p.min_m[0], p.min_m[1], p.max_m[0], p.max_m[1])


def _gap(a, b):
    dx = max(b[0] - a[2], a[0] - b[2], 0.0)
    dy = max(b[1] - a[3], a[1] - b[3], 0.0)
    return math.hypot(dx, dy)


def _full_width_fences(w):
    lo, hi = w.bounds_min_m[0], w.bounds_max_m[0]
    return [p for p in _inner(w) if isinstance(p, Box) and p.min_m[0] <= lo + 0.2 + 1e-9
            and p.max_m[0] >= hi - 0.2 - 1e-9]


@pytest.mark.parametrize("name", ["square_room", "corridor"])
def test_foresight_worlds_keep_the_paper_sizes_and_ends(name):
    for seed in range(6):
        w = make_world(name, seed)
        s, g = np.asarray(w.start_m), np.asarray(w.goal_m)
        assert s[2] == 0 and g[2] == 0
        if name == "square_room":
            assert w.bounds_min_m == (-10, -10, 0) and w.bounds_max_m == (10, 10, 5)
            assert s[0] == -8 and g[0] == 8 and abs(s[1]) <= 2 and abs(g[1]) <= 2
        else:
            assert w.bounds_min_m == (-1.5, -15, 0) and w.bounds_max_m == (1.5, 15, 5)
            assert s[1] == -13 and g[1] == 13 and abs(s[0]) <= 0.4 and abs(g[0]) <= 0.4
        assert math.isclose(w.start_yaw_rad, math.atan2(g[1] - s[1], g[0] - s[0]))
        lo, hi = np.asarray(w.bounds_min_m), np.asarray(w.bounds_max_m)
        for p in w.obstacles:
            assert np.all(np.asarray(p.min_m) >= lo - 1e-9) and np.all(np.asarray(p.max_m) <= hi + 1e-9)
        # no obstacle within 1.2 m of start and goal (the corridor's side walls are 0.9-1.7 m away)
        for e in (s, g):
            assert min(_gap(_rect(p), (e[0], e[1], e[0], e[1])) for p in _inner(w)) >= 1.2 - 1e-9
        assert w.clearance_ok(s[:2], 0.6) and w.clearance_ok(g[:2], 0.6)
        assert len({p.cls for p in w.floors}) >= 2


@pytest.mark.parametrize("name", ["square_room", "corridor"])
def test_foresight_worlds_are_feasible_with_a_ground_way_and_hidden_obstacles(name):
    fenced = 0
    for seed in FORESIGHT_SEEDS:
        w = make_world(name, seed)
        assert gen.feasible(w, require_hidden=True)
        assert len(w.hidden_indices) >= 3
        if _full_width_fences(w):
            fenced += 1
            assert name == "corridor"  # the room never has a wall across it
            assert not gen.connected_on_ground(w)
        else:
            # passages of 1.2 m: the 0.3 m robot with the planner's 0.4 m inflation drives through
            assert gen.connected_on_ground(w, 0.6)
    assert fenced <= 3  # a full-width barrier is rare


def test_connected_on_ground_sees_low_obstacles_that_connected_around_tall_ignores():
    walls = tuple(gen.perimeter((-5, -5), (5, 5), 0.2, 3.0))
    wall = Box((-0.1, -4.8, 0), (0.1, 4.8, 1.0), 13)  # a low wall from side wall to side wall
    w = World("t", 0, (-5, -5, 0), (5, 5, 3), (*walls, wall), (-3, 0, 0), (3, 0, 0))
    assert gen.connected_around_tall(w) and not gen.connected_on_ground(w)
    shorter = Box((-0.1, -4.8, 0), (0.1, 3.0, 1.0), 13)  # leaves a 1.8 m opening at the top
    w2 = World("t", 0, (-5, -5, 0), (5, 5, 3), (*walls, shorter), (-3, 0, 0), (3, 0, 0))
    assert gen.connected_on_ground(w2) and not gen.connected_on_ground(w2, clearance_m=0.95)


@pytest.mark.parametrize("name", ["square_room", "corridor"])
def test_obstacles_either_touch_or_leave_a_drivable_gap(name):
    for seed in range(6):
        w = make_world(name, seed)
        rects = [_rect(p) for p in w.obstacles]  # the perimeter too: against a wall, or 1.3 m from it
        for i in range(len(rects)):
            for j in range(i + 1, len(rects)):
                g = _gap(rects[i], rects[j])
                assert g <= 0.3 + 1e-9 or g >= 1.3 - 1e-9, (seed, w.obstacles[i], w.obstacles[j], g)


def test_square_room_is_the_parents_pillar_field_without_a_wall_across():
    for seed in range(6):
        w = make_world("square_room", seed)
        pillars = [p for p in _inner(w) if p.cls == CLS_POLE]
        widths = [p.max_m[0] - p.min_m[0] for p in pillars]
        assert all(0.8 - 1e-9 <= x <= 1.2 + 1e-9 for x in widths)
        assert all(math.isclose(p.max_m[0] - p.min_m[0], p.max_m[1] - p.min_m[1]) for p in pillars)  # square
        low = [p for p in pillars if p.height_m < 3.0]
        tall = [p for p in pillars if p.height_m >= 3.0]
        assert len(pillars) >= 55 and len(tall) >= 3 and len(low) >= 40
        assert all(0.8 <= p.height_m <= 1.25 for p in low) and all(p.height_m <= 4.0 for p in tall)
        # low walls: some pillars stand against others
        touching = sum(any(_gap(_rect(a), _rect(b)) <= 0.1 + 1e-9 for b in pillars if b is not a) for a in pillars)
        assert touching >= 10
        # the partition: low wall pieces across the room with at least one opening, no full-width wall
        assert not _full_width_fences(w)
        part = [p for p in _inner(w) if p.cls == CLS_BUILDING and p.height_m < 3 and p.max_m[0] - p.min_m[0] < 0.3]
        if part:
            assert len(part) >= 2 and len({round(p.min_m[0], 6) for p in part}) == 1
            assert sum(p.max_m[1] - p.min_m[1] for p in part) <= 19.6 - 1.6 + 1e-6
        assert {p.cls for p in _inner(w)} <= {CLS_POLE, CLS_BUILDING, CLS_CAR, CLS_OTHER_VEHICLE, CLS_FENCE}


def test_square_room_occluder_pairs_hide_a_pillar_right_behind_a_pillar():
    for seed in range(5):
        w = make_world("square_room", seed)
        s = np.asarray(w.start_m[:2])
        poles = [(i, np.add(p.min_m[:2], p.max_m[:2]) / 2) for i, p in enumerate(w.primitives)
                 if isinstance(p, Box) and p.cls == CLS_POLE]
        pairs = 0
        for i, c_back in poles:
            ray = (c_back - s) / np.linalg.norm(c_back - s)
            for _j, c_front in poles:
                along = float(np.dot(c_front - s, ray))
                off = abs(float(ray[0] * (c_front - s)[1] - ray[1] * (c_front - s)[0]))
                # a pillar 2.5-7 m out on the very sight line to another one 1.3 m or more behind it
                if off < 1e-6 and 2.5 - 1e-9 <= along <= 7.0 + 1e-9 and np.linalg.norm(c_back - s) - along > 1.3:
                    assert i in w.hidden_indices
                    pairs += 1
        assert 2 <= pairs <= 4


def test_corridor_obstacles_stand_against_the_side_walls():
    for seed in range(10):
        w = make_world("corridor", seed)
        inner = [p for p in _inner(w) if p not in _full_width_fences(w)]
        assert 8 <= len(inner)
        for p in inner:
            assert math.isclose(p.min_m[0], -1.3) or math.isclose(p.max_m[0], 1.3)
            assert p.max_m[0] - p.min_m[0] <= 1.3 + 1e-9  # >= 1.3 m left beside it
            assert -11 - 1e-9 <= p.min_m[1] and p.max_m[1] <= 11 + 1e-9
        assert any(p.height_m >= 3.0 for q in range(3) for p in _inner(make_world("corridor", seed + 10 * q)))


def test_screened_cup_is_a_hidden_dead_end_when_enabled():
    prm = dataclasses.replace(gen.ROOM, cups=(1, 1), partitions=(0, 0))
    layout = gen._square_room(np.random.default_rng(3), prm)
    w = World("cup", 3, **layout)
    fences = [p for p in w.obstacles if p.cls == CLS_FENCE]
    assert len(fences) == 3
    x0 = min(p.min_m[0] for p in fences)
    back = max(fences, key=lambda p: p.min_m[0])
    assert back.max_m[1] - back.min_m[1] > 3.0  # closed at the far side, open towards the start (x0)
    # the screen pillar stands in the mouth, and the middle of the back wall is hidden behind it
    screens = [p for p in w.obstacles if p.cls == CLS_POLE and math.isclose(p.min_m[0], x0)]
    assert len(screens) == 1
    assert w.primitives.index(back) in w.hidden_indices
    assert gen.feasible(w, require_hidden=True) and gen.connected_on_ground(w)


def _trip(world, pmap_world):
    from agrnav.planning.map_view import PlanningMap
    from agrnav.planning.planner import Planner
    from agrnav.planning.receding import receding_horizon
    from agrnav.planning.state import State
    from agrnav.sim.episode import EpisodeConfig, map_grid
    from agrnav.sim.methods import sim_planner_config

    cfg = EpisodeConfig()
    grid = map_grid(pmap_world, cfg)
    occ, _ = pmap_world.voxelize(grid)
    pmap = PlanningMap.from_occupancy(grid, occ, cfg.inflation_m, max_distance_m=cfg.esdf_max_distance_m)
    run = receding_horizon(Planner(sim_planner_config(speed_compensation=False)), State(np.asarray(world.start_m)),
                           np.asarray(world.goal_m), pmap, max_steps=40)
    return run["p_m"]


def _touches(world, prims, p_m):
    one = dataclasses.replace(world, primitives=tuple(prims), hidden_indices=())
    return bool(np.any(one.collides_sphere(p_m + [0, 0, 0.3], 0.3)))


@pytest.mark.parametrize("name,seed", [("square_room", 0), ("square_room", 1), ("corridor", 0), ("corridor", 1)])
def test_hidden_obstacles_change_the_planned_route(name, seed):
    """The planner on the whole voxelised world against the same planner on the world without its hidden
    obstacles: the second route runs into hidden obstacles, the first touches nothing, so they differ."""
    w = make_world(name, seed)
    hidden = set(w.hidden_indices)
    unhidden = dataclasses.replace(w, primitives=tuple(p for i, p in enumerate(w.primitives) if i not in hidden),
                                   hidden_indices=())
    full, blind = _trip(w, w), _trip(w, unhidden)
    assert np.linalg.norm(full[-1] - w.goal_m) < 1.0 and np.linalg.norm(blind[-1] - w.goal_m) < 1.0
    assert not _touches(w, w.obstacles, full)
    crossed = [i for i in hidden if _touches(w, [w.primitives[i]], blind)]
    assert len(crossed) >= 1
    # where the blind route meets a hidden obstacle, the full-map route is somewhere else
    gap = np.min(np.linalg.norm(blind[:, None, :2] - full[None, :, :2], axis=2), axis=1)
    assert gap.max() > 0.5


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


def test_registering_a_world_twice_is_idempotent_and_a_clash_names_both():
    from agrnav.errors import BadArgumentError
    from agrnav.world import generators

    def _tiny(rng):
        return {}

    try:
        generators.register_world("tiny_for_test")(_tiny)
        generators.register_world("tiny_for_test")(_tiny)  # the same function: kept
        with pytest.raises(BadArgumentError, match=r"'square_room': already registered by .*_square_room.*_tiny"):
            generators.register_world("square_room")(_tiny)
        assert generators._REGISTRY["square_room"].__name__ != "_tiny"
    finally:
        generators._REGISTRY.pop("tiny_for_test", None)


def test_a_layout_dict_with_missing_or_unknown_keys_names_the_world_and_the_keys():
    from agrnav.world import layout

    good = {"bounds_min_m": (-5, -5, 0), "bounds_max_m": (5, 5, 3), "primitives": (), "start_m": (-3, 0, 0),
            "goal_m": (3, 0, 0)}
    cases = [({**good, "start_yaw": 0.0}, r"unknown \['start_yaw'\]"),
             ({k: v for k, v in good.items() if k != "goal_m"}, r"missing \['goal_m'\]"),
             ([good], "found list")]
    try:
        for i, (bad, match) in enumerate(cases):
            register_world(f"_test_bad_layout_{i}")(lambda rng, bad=bad: bad)
            with pytest.raises(BadArgumentError, match=rf"world '_test_bad_layout_{i}': expected .*{match}"):
                make_world(f"_test_bad_layout_{i}", 0)
        register_world("_test_good_layout")(lambda rng: dict(good))
        assert make_world("_test_good_layout", 0).start_yaw_rad == 0.0
    finally:
        for name in [f"_test_bad_layout_{i}" for i in range(len(cases))] + ["_test_good_layout"]:
            layout._REGISTRY.pop(name, None)


def test_the_building_blocks_of_a_world_are_public():
    room = [*gen.mixed_floor(np.random.default_rng(0), (-5, -5), (5, 5), (2, 2)),
            *gen.perimeter((-5, -5), (5, 5), 0.2, 3.0), gen.square_pillar(0.0, 2.0, 1.0, 3.0)]
    w = World("t", 0, (-5, -5, 0), (5, 5, 3), tuple(room), (-3, 0, 0), (3, 0, 0),
              start_yaw_rad=gen.heading((-3, 0), (3, 0)))
    assert {p.cls for p in w.floors} == set(FLOOR_CLASSES) and len(w.obstacles) == 5
    assert gen.feasible(w) and gen.connected_on_ground(w)
    mask = gen.footprint_mask(w, [room[-1]], 0.0)
    assert mask.shape == (100, 100) and mask.sum() == 100  # the 1 x 1 m pillar covers 10 x 10 cells
    placer = gen.Placer(np.random.default_rng(0))
    placer.add(0.0, 0.0, 0.5)
    assert not placer.fits(0.9, 0.0, 0.3, 0.2) and placer.fits(1.1, 0.0, 0.3, 0.2)
    assert {"Placer", "mixed_floor", "perimeter", "square_pillar", "heading", "footprint_mask"} <= set(gen.__all__)


# ----- the body's checks: driving under, flying over under a ceiling, and the body worlds ------
def test_passable_under_and_flyable_over_by_hand():
    from agrnav.world.generators import DRIVE_UNDER_CLEARANCE_M, FLY_OVER_HEADROOM_M, flyable_over, passable_under
    from agrnav.world.primitives import Box, Cylinder

    assert DRIVE_UNDER_CLEARANCE_M == pytest.approx(0.8) and FLY_OVER_HEADROOM_M == pytest.approx(1.2)
    crown = Cylinder((0.0, 0.0), 1.0, 1.2, 3.0, 15)
    bush = Cylinder((0.0, 0.0), 1.0, 0.5, 1.0, 15)
    cabinet = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.9), 13)
    assert passable_under(crown) and not passable_under(bush) and not passable_under(cabinet)
    assert flyable_over(cabinet, 5.0) and not flyable_over(cabinet, 2.8) and flyable_over(cabinet, 3.1)
    assert flyable_over(bush, 2.2) and not flyable_over(bush, 2.19)
    assert not flyable_over(Box((0.0, 0.0, 0.0), (1.0, 1.0, 2.5), 13), 10.0)  # TALL_OBSTACLE_M


def _room_with(prims, top_m):
    from agrnav.world.world import World

    return World("t", 0, (-5.0, -5.0, 0.0), (5.0, 5.0, top_m), tuple(prims), (-4.0, 0.0, 0.0), (4.0, 0.0, 0.0))


def test_feasibility_uses_base_heights_and_the_ceiling():
    from agrnav.world.generators import connected_around_tall, connected_on_ground
    from agrnav.world.primitives import Box

    across = lambda z0, z1: Box((-0.2, -5.0, z0), (0.2, 5.0, z1), 13)  # noqa: E731 - a wall across the room
    assert not connected_around_tall(_room_with([across(0.0, 3.0)], 5.0))      # tall: a wall
    assert connected_around_tall(_room_with([across(1.0, 3.0)], 5.0))          # raised: drive under
    assert connected_on_ground(_room_with([across(1.0, 3.0)], 5.0))
    assert not connected_on_ground(_room_with([across(0.5, 3.0)], 5.0))        # too low to drive under
    assert connected_around_tall(_room_with([across(0.0, 1.9)], 5.0))          # fly over under 5 m
    assert not connected_around_tall(_room_with([across(0.0, 1.9)], 2.8))      # not under 2.8 m


@pytest.mark.parametrize("name", ["overhang", "indoor"])
def test_body_worlds_are_deterministic_feasible_and_hold_what_they_test(name):
    from agrnav.world.generators import FLY_OVER_HEADROOM_M, feasible, flyable_over, make_world, passable_under
    from agrnav.world.primitives import Box

    for seed in range(5):
        w = make_world(name, seed)
        assert w == make_world(name, seed)
        assert feasible(w) and w.resample_count < 5
        overhead = [p for p in w.obstacles if passable_under(p)]
        assert overhead, "something to drive under"
        fence = [p for p in w.obstacles if isinstance(p, Box) and p.max_m[1] - p.min_m[1] > 10.0
                 and p.max_m[2] <= 1.1 + 1e-9]
        assert len(fence) == 1 and flyable_over(fence[0], w.bounds_max_m[2])
        fx = fence[0].min_m[0]
        # something hangs over the fence (a crown or a duct): the flight over it must respect the body
        assert any((p.min_m[0] if isinstance(p, Box) else p.center_xy_m[0] - p.radius_m) <= fx + 0.2 and
                   (p.max_m[0] if isinstance(p, Box) else p.center_xy_m[0] + p.radius_m) >= fx for p in overhead)
        if name == "indoor":
            assert 2.6 <= w.bounds_max_m[2] <= 3.0
            assert any(isinstance(p, Box) and p.min_m[2] == 0.0 and not flyable_over(p, w.bounds_max_m[2])
                       and p.max_m[2] + FLY_OVER_HEADROOM_M > w.bounds_max_m[2] and p.max_m[2] < 2.5
                       for p in w.obstacles), "a cabinet too tall to fly over under the ceiling"
