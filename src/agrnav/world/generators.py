"""Seeded world generators in a registry: the benchmark worlds of AGRNav's Table 1 and `street`.

AGRNav (Wang et al. 2024) section V benchmarks in a 20 x 20 x 5 m square room and a 3 x 30 x 5 m
corridor, which it describes as filled with random obstacles that leave many occluded, unknown regions.
The parent planners' simulation room is 20 x 20 m with 70-80 square pillars 0.8-1.2 m wide and
0.8-1.25 m tall (low enough to fly over or drive around) and a 1 m wall across the room that forces
one take-off; the start is (-8, 0, 0). Registered worlds:

* `square_room` (parameters: `RoomParams`, defaults `ROOM`): the 20 x 20 x 5 m room, start (-8, y)
  and goal (8, y) with y drawn in [-2, 2] m, floor tiles of road / sidewalk / terrain. No wall across
  the room: one low partition (0.2 m thick, 0.8-1.25 m tall, at x in [-2, 2] m) runs from side wall
  to side wall with 1-2 openings 1.6-2.4 m wide whose centres lie 1.5-4.5 m to either side of the
  start-goal line, so the way through is off the straight line and usually hidden behind pillars;
  2-4 occluder pairs (a pillar 2.5-7 m ahead of the start within 0.5 rad of the goal's bearing, and
  another 1.3-2.0 m right behind it on the same sight line, hidden); 2-4 low cars 1.4-2.2 x 0.8-1.1 m;
  then a field of the parent's pillars up to 70-80 in all (0.8-1.2 m wide, 0.8-1.25 m tall; 15 % are
  3-4 m tall and must be driven around), each either standing free or extending an earlier low wall
  of pillars at its end (50 %; turning by 90 degrees 30 % of the time), which grows walls, corners and
  pockets. How many fit depends on the draw (58-79 pillars, 5-19 of them 3-4 m tall, over seeds 0-99).
  Screened cups (`RoomParams.cups`: a U of low fence opening towards the start with a pillar in its
  mouth hiding the back wall, a dead end that looks like a way through) are implemented but off by
  default: measured with the simulator's planner, both the full-knowledge and the observed-map
  planner fly over a 4 m cup that stands on the route, which makes it a forced flight.
* `corridor` (`CorridorParams`, defaults `CORRIDOR`): 3 x 30 x 5 m along y, start (x, -13) and goal
  (x, 13) with x drawn in [-0.4, 0.4] m. 14-20 obstacles wanted against the side walls in
  y in [-11, 11] m (10-15 fit over seeds 0-99): square pillars 0.8-1.2 m (50 %), wall blocks reaching 0.8-1.3 m
  into the corridor and 0.3-1.0 m deep (30 %), low vehicles 0.8-1.1 x 1.4-2.2 m (20 %); pillars and
  blocks are 3-4 m tall 25 % of the time, else 0.8-1.25 m. 35 % of them stand right behind an
  earlier one on the same wall (touching it, or 1.3-2.0 m behind it), hidden behind it from the
  start. One corridor in ten draws a low full-width fence (the only forced flight), placed only where
  it keeps 1.3 m from every obstacle (1 of seeds 0-99 has one); otherwise a ground way always exists.
* `square_room_wall`, `corridor_wall`: the layouts these names had before (kept for comparison and
  reproduction, draw for draw): the room with a full-width 1 m wall, pillars, round pillars, cars
  and occluder pairs; the corridor with rows of obstacles that leave a passage or span the whole width.
* `street`: a 40 x 40 x 10 m outdoor-like scene (buildings, trees, bushes, cars, poles, fences on
  road / sidewalk / terrain) for synthetic SCONet training data in SemanticKITTI's classes.

Rules of the two foresight worlds (`square_room`, `corridor`; `_Footprints`): two obstacles either
nearly touch (gap <= 0.3 m, nobody passes) or leave at least 1.3 m (drivable), never a gap in
between that one check would call open and another closed; a placement that would cut the ground
way between start and goal (passages at least 1.2 m, `GROUND_WAY_CLEARANCE_M`) is refused; nothing
stands within 1.2 m of start and goal. Obstacles meant to be driven around are at least 3 m tall
(`FORESIGHT_TALL_HEIGHT_M`), above the simulator's 3 m map. Whether the hidden obstacles matter to a
planner is measured by `benchmarks/bench_worlds.py`, not assumed here.

Every generator is deterministic for its seed. A layout that fails a check (start or goal without
clearance, start and goal disconnected for a robot that may fly over low obstacles but not over
tall ones, no obstacle hidden from the start in a benchmark world) is redrawn from the same
Generator, at most MAX_RESAMPLES times; the number of redraws is recorded on `World.resample_count`
(docs/bad_inputs.md row 25).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.registry import register
from agrnav.world.primitives import (
    CLS_BUILDING,
    CLS_CAR,
    CLS_FENCE,
    CLS_OTHER_VEHICLE,
    CLS_POLE,
    CLS_ROAD,
    CLS_SIDEWALK,
    CLS_TERRAIN,
    CLS_TRUNK,
    CLS_VEGETATION,
    FLOOR_CLASSES,
    Box,
    Cylinder,
    GroundPatch,
)
from agrnav.world.world import World

#: Seed bands. Benchmark worlds use seeds below BENCHMARK_SEED_LIMIT; synthetic training,
#: validation and test data start at these bases, so the two never share a world.
BENCHMARK_SEED_LIMIT = 1_000_000
TRAIN_SEED_BASE = 10_000_000
VALID_SEED_BASE = 20_000_000
TEST_SEED_BASE = 30_000_000

MAX_RESAMPLES = 100
#: Start and goal keep at least this horizontal distance to every obstacle (m).
START_GOAL_CLEARANCE_M = 0.6
#: Obstacles at least this tall cannot be flown over in the connectivity check (m).
TALL_OBSTACLE_M = 2.5
#: Robot radius used to inflate tall obstacles in the connectivity check (m).
ROBOT_RADIUS_M = 0.3
#: Clearance of the ground way the foresight worlds keep between start and goal (m): passages at least
#: 1.2 m wide, what the robot (0.3 m radius) and the planner's 0.4 m inflation drive through.
GROUND_WAY_CLEARANCE_M = 0.6
#: Camera height used to decide which obstacles are hidden from the start (m).
START_CAMERA_HEIGHT_M = 0.3

_REGISTRY: dict[str, Callable[[np.random.Generator], dict]] = {}
#: Benchmark worlds whose layouts must contain at least one obstacle hidden from the start.
_NEEDS_HIDDEN = frozenset({"square_room", "corridor", "square_room_wall", "corridor_wall"})


def register_world(name: str):
    """Decorator: register `fn(rng) -> layout dict` as world `name`.

    The layout dict holds the World fields other than name, seed and resample_count; `make_world`
    checks it and redraws when it is infeasible. Adding a world is one decorated function.
    """
    def deco(fn):
        register(_REGISTRY, "world", name, fn)
        return fn
    return deco


def world_names() -> list[str]:
    return sorted(_REGISTRY)


def make_world(name: str, seed: int) -> World:
    """The world `name` for `seed` (deterministic); see the module docstring for the resampling."""
    if name not in _REGISTRY:
        raise BadArgumentError(f"make_world.name: expected one of {world_names()}, found {name!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BadArgumentError(f"make_world.seed: expected an integer >= 0, found {seed!r}")
    rng = np.random.default_rng(int(seed))
    for attempt in range(MAX_RESAMPLES + 1):
        layout = _REGISTRY[name](rng)
        world = World(name=name, seed=int(seed), resample_count=attempt, **layout)
        if feasible(world, require_hidden=name in _NEEDS_HIDDEN):
            return world
    raise AgrnavError(f"make_world: no feasible {name!r} layout for seed {seed} in {MAX_RESAMPLES} redraws")


# ----- feasibility ---------------------------------------------------------------------------
def feasible(world: World, require_hidden: bool = False) -> bool:
    """Start/goal clear and inside the bounds, 2-D connected around tall obstacles (and hidden ones present)."""
    lo, hi = np.asarray(world.bounds_min_m), np.asarray(world.bounds_max_m)
    for p in (world.start_m, world.goal_m):
        if not np.all((np.asarray(p[:2]) > lo[:2]) & (np.asarray(p[:2]) < hi[:2])):
            return False
        if not world.clearance_ok(p[:2], START_GOAL_CLEARANCE_M):
            return False
    if require_hidden and not world.hidden_indices:
        return False
    return connected_around_tall(world)


def connected_around_tall(world: World, cell_m: float = 0.1) -> bool:
    """Are start and goal in one 4-connected component of the free plane, where tall obstacles
    (>= TALL_OBSTACLE_M, inflated by ROBOT_RADIUS_M) block and low ones do not (they can be flown over)?"""
    return _connected(world, TALL_OBSTACLE_M, ROBOT_RADIUS_M, cell_m)


def connected_on_ground(world: World, clearance_m: float = GROUND_WAY_CLEARANCE_M, cell_m: float = 0.1) -> bool:
    """Is there a pure ground way from start to goal: are they in one 4-connected component of the cells
    at least `clearance_m` from every obstacle, low or tall (the default: passages >= 1.2 m wide)?"""
    return _connected(world, 0.0, clearance_m, cell_m)


def _connected(world: World, min_height_m: float, r: float, cell_m: float) -> bool:
    """Start and goal in one 4-connected component of the plane where the obstacles at least
    `min_height_m` tall, inflated by `r`, block."""
    lo = np.asarray(world.bounds_min_m[:2])
    n = np.ceil((np.asarray(world.bounds_max_m[:2]) - lo) / cell_m).astype(int)
    xs = lo[0] + (np.arange(n[0]) + 0.5) * cell_m
    ys = lo[1] + (np.arange(n[1]) + 0.5) * cell_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    blocked = np.zeros(tuple(n), dtype=bool)
    for p in world.obstacles:
        if (p.max_m[2] if isinstance(p, Box) else p.z_max_m) < min_height_m:
            continue
        if isinstance(p, Box):
            b_lo, b_hi = np.asarray(p.min_m[:2]), np.asarray(p.max_m[:2])
        else:
            b_lo = np.asarray(p.center_xy_m) - p.radius_m
            b_hi = np.asarray(p.center_xy_m) + p.radius_m
        # Only the cells within reach of the obstacle's inflated bounding box can change.
        i0 = np.clip(np.floor((b_lo - r - lo) / cell_m).astype(int) - 1, 0, n)
        i1 = np.clip(np.ceil((b_hi + r - lo) / cell_m).astype(int) + 1, 0, n)
        sx, sy = slice(i0[0], i1[0]), slice(i0[1], i1[1])
        x, y = gx[sx, sy], gy[sx, sy]
        if isinstance(p, Box):
            dx = np.maximum(np.maximum(p.min_m[0] - x, x - p.max_m[0]), 0.0)
            dy = np.maximum(np.maximum(p.min_m[1] - y, y - p.max_m[1]), 0.0)
            blocked[sx, sy] |= dx * dx + dy * dy < r * r
        else:
            blocked[sx, sy] |= np.hypot(x - p.center_xy_m[0], y - p.center_xy_m[1]) < p.radius_m + r
    labels, _ = ndimage.label(~blocked)
    s = np.clip(((np.asarray(world.start_m[:2]) - lo) / cell_m).astype(int), 0, n - 1)
    g = np.clip(((np.asarray(world.goal_m[:2]) - lo) / cell_m).astype(int), 0, n - 1)
    return bool(labels[s[0], s[1]] != 0 and labels[s[0], s[1]] == labels[g[0], g[1]])


def hidden_from(prims, start_m, camera_height_m: float = START_CAMERA_HEIGHT_M) -> tuple[int, ...]:
    """Indices of obstacles whose centre, seen from the start camera, is blocked by another primitive.

    The sight line aims at the obstacle's centre at the camera's height (or the obstacle's top,
    if lower), which is what a ground robot's camera would need to see.
    """
    tmp = World(name="tmp", seed=0, bounds_min_m=(-1e3, -1e3, 0), bounds_max_m=(1e3, 1e3, 1e3),
                primitives=tuple(prims), start_m=start_m, goal_m=start_m)
    eye = np.array([start_m[0], start_m[1], camera_height_m])
    out = []
    for i, p in enumerate(prims):
        if isinstance(p, GroundPatch):
            continue
        if isinstance(p, Box):
            c = np.array([(p.min_m[0] + p.max_m[0]) / 2, (p.min_m[1] + p.max_m[1]) / 2,
                          min(camera_height_m, (p.min_m[2] + p.max_m[2]) / 2)])
        else:
            c = np.array([*p.center_xy_m, min(camera_height_m, (p.z_min_m + p.z_max_m) / 2)])
        d = c - eye
        dist = float(np.linalg.norm(d))
        if dist < 1e-6:
            continue
        t_own, _ = World(name="one", seed=0, bounds_min_m=(-1e3, -1e3, 0), bounds_max_m=(1e3, 1e3, 1e3),
                         primitives=(p,), start_m=start_m, goal_m=start_m).raycast(eye[None], d[None])
        t_all, _ = tmp.raycast(eye[None], d[None])
        if t_all[0] < t_own[0] - 1e-6:
            out.append(i)
    return tuple(out)


# ----- building blocks -----------------------------------------------------------------------
class _Placer:
    """Rejection placement of footprints (circles, and axis-aligned rectangles) with a minimum gap."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self._c = np.zeros((0, 3))   # circles: x, y, r
        self._b = np.zeros((0, 4))   # rectangles: x0, y0, x1, y1

    def fits(self, x: float, y: float, r: float, gap: float) -> bool:
        c, b = self._c, self._b
        if len(c) and np.any(np.hypot(c[:, 0] - x, c[:, 1] - y) < c[:, 2] + r + gap):
            return False
        if len(b):
            dx = np.maximum(np.maximum(b[:, 0] - x, x - b[:, 2]), 0.0)
            dy = np.maximum(np.maximum(b[:, 1] - y, y - b[:, 3]), 0.0)
            if np.any(np.hypot(dx, dy) < r + gap):
                return False
        return True

    def fits_box(self, x0: float, y0: float, x1: float, y1: float, gap: float) -> bool:
        """Does the rectangle keep `gap` to every footprint (circles by their closest point)?"""
        c, b = self._c, self._b
        if len(c):
            dx = np.maximum(np.maximum(x0 - c[:, 0], c[:, 0] - x1), 0.0)
            dy = np.maximum(np.maximum(y0 - c[:, 1], c[:, 1] - y1), 0.0)
            if np.any(np.hypot(dx, dy) < c[:, 2] + gap):
                return False
        if len(b):
            dx = np.maximum(np.maximum(b[:, 0] - x1, x0 - b[:, 2]), 0.0)
            dy = np.maximum(np.maximum(b[:, 1] - y1, y0 - b[:, 3]), 0.0)
            if np.any(np.hypot(dx, dy) < gap):
                return False
        return True

    def add(self, x: float, y: float, r: float) -> None:
        self._c = np.concatenate([self._c, [[x, y, r]]])

    def add_box(self, x0: float, y0: float, x1: float, y1: float) -> None:
        self._b = np.concatenate([self._b, [[x0, y0, x1, y1]]])


def _mixed_floor(rng: np.random.Generator, lo_xy, hi_xy, tiles_xy) -> list[GroundPatch]:
    """A tiling of the floor rectangle by road / sidewalk / terrain patches, every class present."""
    nx, ny = tiles_xy
    xs = np.linspace(lo_xy[0], hi_xy[0], nx + 1)
    ys = np.linspace(lo_xy[1], hi_xy[1], ny + 1)
    cls = rng.choice(np.array(FLOOR_CLASSES), size=nx * ny)
    if nx * ny >= 3:
        idx = rng.choice(nx * ny, size=3, replace=False)
        cls[idx] = FLOOR_CLASSES
    return [GroundPatch((xs[i], ys[j]), (xs[i + 1], ys[j + 1]), int(cls[i * ny + j]))
            for i in range(nx) for j in range(ny)]


def _perimeter(lo, hi, thickness: float, height: float) -> list[Box]:
    (x0, y0), (x1, y1), t = lo, hi, thickness
    return [Box((x0, y0, 0), (x0 + t, y1, height), CLS_BUILDING), Box((x1 - t, y0, 0), (x1, y1, height), CLS_BUILDING),
            Box((x0 + t, y0, 0), (x1 - t, y0 + t, height), CLS_BUILDING),
            Box((x0 + t, y1 - t, 0), (x1 - t, y1, height), CLS_BUILDING)]


def _square_pillar(x, y, w, h, cls=CLS_POLE) -> Box:
    return Box((x - w / 2, y - w / 2, 0), (x + w / 2, y + w / 2, h), cls)


def _low_height(rng) -> float:
    return float(rng.uniform(0.8, 1.25))


def _tall_height(rng) -> float:
    return float(rng.uniform(TALL_OBSTACLE_M, 4.0))


# ----- square room ---------------------------------------------------------------------------
@register_world("square_room_wall")
def _square_room_wall(rng: np.random.Generator) -> dict:
    """20 x 20 x 5 m; pillars low and tall, cars, a 1 m wall across the room (no gap), occluder pairs."""
    half, height, wall_t = 10.0, 5.0, 0.2
    prims: list = _mixed_floor(rng, (-half, -half), (half, half), (4, 4))
    prims += _perimeter((-half, -half), (half, half), wall_t, height)
    start = (-8.0, float(rng.uniform(-2, 2)), 0.0)
    goal = (8.0, float(rng.uniform(-2, 2)), 0.0)
    x_wall = float(rng.uniform(-1.5, 1.5))
    # The wall spans the room from wall to wall: a ground robot cannot pass, so it must take off.
    prims.append(Box((x_wall - 0.1, -half + wall_t, 0), (x_wall + 0.1, half - wall_t, 1.0), CLS_BUILDING))
    placer = _Placer(rng)
    placer.add(start[0], start[1], 1.2)
    placer.add(goal[0], goal[1], 1.2)
    inner = half - wall_t

    def ok_xy(x, y, r):
        return abs(x - x_wall) > r + 0.7 and abs(x) + r < inner - 0.5 and abs(y) + r < inner - 0.5

    # Occluder pairs: a wide obstacle ahead of the start and a narrower one right behind it.
    n_pairs = int(rng.integers(3, 6))
    for k in range(n_pairs):
        for _ in range(50):
            ang = float(rng.uniform(-0.5, 0.5))
            d_front = float(rng.uniform(2.5, 5.5))
            w_front = float(rng.uniform(1.0, 1.2))
            d_back = d_front + w_front / 2 + float(rng.uniform(1.0, 2.0))
            w_back = float(rng.uniform(0.5, 0.8))
            fx, fy = start[0] + d_front * math.cos(ang), start[1] + d_front * math.sin(ang)
            bx, by = start[0] + d_back * math.cos(ang), start[1] + d_back * math.sin(ang)
            rf, rb = w_front / math.sqrt(2), w_back / math.sqrt(2)
            if not (ok_xy(fx, fy, rf) and ok_xy(bx, by, rb) and placer.fits(fx, fy, rf, 0.9)
                    and placer.fits(bx, by, rb, 0.9) and math.hypot(fx - bx, fy - by) >= rf + rb + 0.5):
                continue
            h_front = _tall_height(rng) if k % 2 == 0 else _low_height(rng)
            h_back = min(h_front, _low_height(rng))
            prims.append(_square_pillar(fx, fy, w_front, h_front))
            prims.append(_square_pillar(bx, by, w_back, h_back))
            placer.add(fx, fy, rf)
            placer.add(bx, by, rb)
            break
    n_obstacles = int(rng.integers(36, 50))
    # Candidates are drawn in one batch (the room fills up long before they run out).
    m = n_obstacles * 30
    kind = np.searchsorted(np.cumsum([0.6, 0.25, 0.15]), rng.random(m), side="right")
    tall = rng.random(m) < 0.35
    xy = rng.uniform(-inner, inner, size=(m, 2))
    size = rng.uniform(0.0, 1.0, size=(m, 3))
    swap = rng.random(m) < 0.5
    heights = np.where(tall & (kind != 2), rng.uniform(TALL_OBSTACLE_M, 4.0, m), rng.uniform(0.8, 1.25, m))
    vehicle_cls = np.where(rng.random(m) < 0.6, CLS_CAR, CLS_OTHER_VEHICLE)
    placed = 0
    for i in range(m):
        if placed >= n_obstacles:
            break
        x, y, h = float(xy[i, 0]), float(xy[i, 1]), float(heights[i])
        if kind[i] == 0:  # square pillar 0.8-1.2 m wide, as in the parent world
            w = 0.8 + 0.4 * float(size[i, 0])
            r = w / math.sqrt(2)
        elif kind[i] == 1:  # round pillar
            r = 0.25 + 0.25 * float(size[i, 0])
        else:  # a low vehicle-like box, along x or y
            lx, ly = 1.4 + 0.8 * float(size[i, 1]), 0.8 + 0.3 * float(size[i, 2])
            if swap[i]:
                lx, ly = ly, lx
            r = 0.5 * math.hypot(lx, ly)
        if not (ok_xy(x, y, r) and placer.fits(x, y, r, 0.9)):
            continue
        if kind[i] == 0:
            prims.append(_square_pillar(x, y, w, h))
        elif kind[i] == 1:
            prims.append(Cylinder((x, y), r, 0.0, h, CLS_POLE))
        else:
            prims.append(Box((x - lx / 2, y - ly / 2, 0), (x + lx / 2, y + ly / 2, h), int(vehicle_cls[i])))
        placer.add(x, y, r)
        placed += 1
    return {"bounds_min_m": (-half, -half, 0.0), "bounds_max_m": (half, half, height), "primitives": tuple(prims),
            "start_m": start, "goal_m": goal, "start_yaw_rad": _heading(start, goal),
            "hidden_indices": hidden_from(prims, start)}


# ----- corridor ------------------------------------------------------------------------------
@register_world("corridor_wall")
def _corridor_wall(rng: np.random.Generator) -> dict:
    """3 x 30 x 5 m along y; rows of obstacles that leave a passage (tall) or span it (low)."""
    hx, hy, height, wall_t = 1.5, 15.0, 5.0, 0.2
    prims: list = _mixed_floor(rng, (-hx, -hy), (hx, hy), (1, 10))
    prims += _perimeter((-hx, -hy), (hx, hy), wall_t, height)
    inner = hx - wall_t
    start = (float(rng.uniform(-0.4, 0.4)), -13.0, 0.0)
    goal = (float(rng.uniform(-0.4, 0.4)), 13.0, 0.0)
    y = -10.5
    while True:
        y += float(rng.uniform(1.8, 3.2))
        if y > 10.5:
            break
        kind = rng.choice(4, p=[0.4, 0.25, 0.2, 0.15])
        depth = float(rng.uniform(0.3, 0.9))
        if kind == 0:  # tall block from one wall, leaving a passage of 0.9-1.4 m on the other side
            gap = float(rng.uniform(0.9, 1.4))
            if rng.random() < 0.5:
                lo_x, hi_x = -inner, inner - gap
            else:
                lo_x, hi_x = -inner + gap, inner
            prims.append(Box((lo_x, y, 0), (hi_x, y + depth, _tall_height(rng)), CLS_BUILDING))
        elif kind == 1:  # low barrier across the whole width: fly over it
            prims.append(Box((-inner, y, 0), (inner, y + depth, _low_height(rng)), CLS_FENCE))
        elif kind == 2:  # tall round pillar in the middle, passages on both sides
            r = float(rng.uniform(0.2, 0.35))
            x = float(rng.uniform(-0.3, 0.3))
            prims.append(Cylinder((x, y + r), r, 0.0, _tall_height(rng), CLS_POLE))
            depth = 2 * r
        else:  # a low box on one side
            w = float(rng.uniform(0.8, 1.3))
            x0 = -inner if rng.random() < 0.5 else inner - w
            cls = CLS_CAR if rng.random() < 0.5 else CLS_OTHER_VEHICLE
            prims.append(Box((x0, y, 0), (x0 + w, y + depth, _low_height(rng)), cls))
        y += depth
    return {"bounds_min_m": (-hx, -hy, 0.0), "bounds_max_m": (hx, hy, height), "primitives": tuple(prims),
            "start_m": start, "goal_m": goal, "start_yaw_rad": _heading(start, goal),
            "hidden_indices": hidden_from(prims, start)}




# ----- foresight worlds: shared pieces -------------------------------------------------------
def _rect_gaps(rects: np.ndarray, r) -> np.ndarray:
    """Euclidean gaps (m) between the rectangle r = (x0, y0, x1, y1) and each row of rects [N, 4]; 0 on overlap."""
    dx = np.maximum(np.maximum(rects[:, 0] - r[2], r[0] - rects[:, 2]), 0.0)
    dy = np.maximum(np.maximum(rects[:, 1] - r[3], r[1] - rects[:, 3]), 0.0)
    return np.hypot(dx, dy)


class _Footprints:
    """Footprints (axis-aligned rectangles) placed so far, the two-band gap rule between them, and the
    ground connectivity of start and goal that every placement must keep.

    Two-band rule: two footprints either nearly touch (gap <= closed_max_m: no robot passes, the
    pair acts as one obstacle) or leave a drivable passage (gap >= open_min_m). Gaps in between
    would be passable for some checks and not for others (the 0.3 m body, the planner's 0.4 m
    inflation, voxel rounding), which makes "is there a ground way" depend on the tool that asks.
    Connectivity: the cells whose centres are at least `clearance_m` from every footprint, with
    start and goal in one 4-connected component; a placement that would split them is refused, so
    a pure ground way always exists however long or hidden it is.
    """

    def __init__(self, lo_xy, hi_xy, start_xy, goal_xy, closed_max_m: float, open_min_m: float,
                 clearance_m: float, cell_m: float = 0.1):
        self.rects = np.zeros((0, 4))
        self.closed_max_m, self.open_min_m, self.clearance_m = closed_max_m, open_min_m, clearance_m
        self.lo = np.asarray(lo_xy, dtype=float)
        self.cell_m = cell_m
        n = np.ceil((np.asarray(hi_xy, dtype=float) - self.lo) / cell_m).astype(int)
        self.n = n
        self.xs = self.lo[0] + (np.arange(n[0]) + 0.5) * cell_m
        self.ys = self.lo[1] + (np.arange(n[1]) + 0.5) * cell_m
        self.blocked = np.zeros(tuple(n), dtype=bool)
        self.ends = [tuple(np.clip(((np.asarray(p, dtype=float) - self.lo) / cell_m).astype(int), 0, n - 1))
                     for p in (start_xy, goal_xy)]

    def rule_ok(self, rects) -> bool:
        """Do the new rectangles keep the two-band rule with every placed one (not among themselves)?"""
        if not len(self.rects):
            return True
        for r in rects:
            g = _rect_gaps(self.rects, r)
            if np.any((g > self.closed_max_m) & (g < self.open_min_m)):
                return False
            # no overlap either: a joined obstacle stands next to the other, not inside it
            inside_x = (self.rects[:, 0] < r[2] - 1e-9) & (r[0] < self.rects[:, 2] - 1e-9)
            inside_y = (self.rects[:, 1] < r[3] - 1e-9) & (r[1] < self.rects[:, 3] - 1e-9)
            if np.any(inside_x & inside_y):
                return False
        return True

    def _stamp(self, blocked: np.ndarray, r) -> None:
        c = self.clearance_m
        i0 = np.clip(np.floor((np.array(r[:2]) - c - self.lo) / self.cell_m).astype(int) - 1, 0, self.n)
        i1 = np.clip(np.ceil((np.array(r[2:]) + c - self.lo) / self.cell_m).astype(int) + 1, 0, self.n)
        x, y = np.meshgrid(self.xs[i0[0]:i1[0]], self.ys[i0[1]:i1[1]], indexing="ij")
        dx = np.maximum(np.maximum(r[0] - x, x - r[2]), 0.0)
        dy = np.maximum(np.maximum(r[1] - y, y - r[3]), 0.0)
        blocked[i0[0]:i1[0], i0[1]:i1[1]] |= dx * dx + dy * dy < c * c

    def keeps_ground_way(self, rects) -> bool:
        trial = self.blocked.copy()
        for r in rects:
            self._stamp(trial, r)
        (s, g) = self.ends
        if trial[s] or trial[g]:
            return False
        labels, _ = ndimage.label(~trial)
        return bool(labels[s] == labels[g])

    def try_add(self, rects) -> bool:
        """Add the rectangles if they keep the rule and the ground way; returns whether they were added."""
        rects = [tuple(float(v) for v in r) for r in rects]
        if not (self.rule_ok(rects) and self.keeps_ground_way(rects)):
            return False
        self.add(rects)
        return True

    def add(self, rects) -> None:
        """Add without any check (the perimeter, which every world has)."""
        for r in rects:
            self._stamp(self.blocked, r)
        self.rects = np.concatenate([self.rects, np.asarray(rects, dtype=float).reshape(-1, 4)])


def _footprint(p) -> tuple[float, float, float, float]:
    return (p.min_m[0], p.min_m[1], p.max_m[0], p.max_m[1])


def _far_from(rect, points, radius_m: float) -> bool:
    """Is every point at least radius_m from the rectangle (x0, y0, x1, y1)?"""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return bool(np.all(_rect_gaps(pts[:, [0, 1, 0, 1]], rect) >= radius_m))


def _uniform(rng: np.random.Generator, lo_hi) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


#: Heights of obstacles meant to be driven around in the foresight worlds: at least 3 m, so that the
#: simulator's 3 m map (EpisodeConfig.map_height_m) leaves no way over them even before inflation.
#: (TALL_OBSTACLE_M = 2.5 m is the feasibility check's threshold; 2.5-3.0 m would be ambiguous there.)
FORESIGHT_TALL_HEIGHT_M = (3.0, 4.0)


# ----- square room (foresight) ---------------------------------------------------------------
@dataclass(frozen=True)
class RoomParams:
    """Parameters of `square_room` (lengths in m; ranges are (low, high) of a uniform draw)."""

    half_size_m: float = 10.0             # the room is 20 x 20 m (AGRNav section V)
    height_m: float = 5.0
    wall_thickness_m: float = 0.2
    floor_tiles: tuple[int, int] = (4, 4)
    start_x_m: float = -8.0               # start (-8, y), as in the parent world
    goal_x_m: float = 8.0
    end_y_range_m: tuple[float, float] = (-2.0, 2.0)
    end_clear_radius_m: float = 1.2       # nothing within this of start and goal
    pillars: tuple[int, int] = (70, 80)   # the parent world's count, including pairs and screens
    pillar_width_m: tuple[float, float] = (0.8, 1.2)
    low_height_m: tuple[float, float] = (0.8, 1.25)
    tall_share: float = 0.15              # of the free and joined pillars: FORESIGHT_TALL_HEIGHT_M
    join_share: float = 0.5               # a pillar extends a low wall (else it starts one)
    turn_share: float = 0.3               # an extension turns by 90 degrees (corners, pockets)
    join_gap_m: tuple[float, float] = (0.0, 0.1)
    closed_gap_max_m: float = 0.3         # two-band gap rule, see _Footprints
    open_gap_min_m: float = 1.3
    ground_clearance_m: float = GROUND_WAY_CLEARANCE_M  # a ground way with passages >= 1.2 m always exists
    occluder_pairs: tuple[int, int] = (2, 4)
    occluder_distance_m: tuple[float, float] = (2.5, 7.0)   # front pillar from the start
    occluder_bearing_rad: float = 0.5     # |bearing| from the start's heading
    occluder_back_gap_m: tuple[float, float] = (1.3, 2.0)    # back pillar behind the front one
    partitions: tuple[int, int] = (1, 1)  # low walls across the room with openings off the straight line
    partition_x_m: tuple[float, float] = (-2.0, 2.0)
    openings: tuple[int, int] = (1, 2)
    opening_width_m: tuple[float, float] = (1.6, 2.4)
    opening_offset_m: tuple[float, float] = (1.5, 4.5)      # opening centre from the start-goal line
    cups: tuple[int, int] = (0, 0)        # screened dead-end pockets opening towards the start (off: see
    #                                       the module docstring for what they measured)
    cup_x_m: tuple[float, float] = (-5.0, 3.0)               # mouth
    cup_side_gap_m: tuple[float, float] = (1.3, 1.6)         # screen to either arm
    cup_back_gap_m: tuple[float, float] = (1.3, 1.6)         # screen to the back wall
    cup_y_offset_m: float = 1.5           # cup axis from the start-goal line
    low_wall_thickness_m: float = 0.2     # the partition and the cups' fences
    vehicles: tuple[int, int] = (2, 4)
    vehicle_size_m: tuple[tuple[float, float], tuple[float, float]] = ((1.4, 2.2), (0.8, 1.1))
    tries: int = 40                       # rejection tries per obstacle before it is left out (the field
    #                                       shares tries x its wanted count among its pillars)


ROOM = RoomParams()


@register_world("square_room")
def _square_room(rng: np.random.Generator, prm: RoomParams = ROOM) -> dict:
    """20 x 20 x 5 m: a low partition with openings off the straight line, occluder pairs, cars, and a field
    of the parent's pillars grown into low walls, some tall; a ground way always. See the module docstring."""
    half, t = prm.half_size_m, prm.wall_thickness_m
    inner = half - t
    prims: list = _mixed_floor(rng, (-half, -half), (half, half), prm.floor_tiles)
    walls = _perimeter((-half, -half), (half, half), t, prm.height_m)
    prims += walls
    start = (prm.start_x_m, _uniform(rng, prm.end_y_range_m), 0.0)
    goal = (prm.goal_x_m, _uniform(rng, prm.end_y_range_m), 0.0)
    ends = (start[:2], goal[:2])
    fp = _Footprints((-half, -half), (half, half), start[:2], goal[:2], prm.closed_gap_max_m, prm.open_gap_min_m,
                     prm.ground_clearance_m)
    fp.add([_footprint(w) for w in walls])
    heading = _heading(start, goal)

    def low() -> float:
        return _uniform(rng, prm.low_height_m)

    def place(boxes, margin_m: float = 1e-6) -> bool:
        rects = [_footprint(b) for b in boxes]
        lo, hi = -inner + margin_m - 1e-6, inner - margin_m + 1e-6
        if not all(lo <= r[0] and r[2] <= hi and lo <= r[1] and r[3] <= hi and
                   _far_from(r, ends, prm.end_clear_radius_m) for r in rects):
            return False
        if fp.try_add(rects):
            prims.extend(boxes)
            return True
        return False

    pillars: list[Box] = []
    # Occluder pairs: a pillar ahead of the start and another right behind it on the same sight line.
    for k in range(int(rng.integers(prm.occluder_pairs[0], prm.occluder_pairs[1] + 1))):
        for _ in range(prm.tries):
            ang = heading + _uniform(rng, (-prm.occluder_bearing_rad, prm.occluder_bearing_rad))
            d = _uniform(rng, prm.occluder_distance_m)
            wf, wb = _uniform(rng, (1.0, prm.pillar_width_m[1])), _uniform(rng, (prm.pillar_width_m[0], 1.0))
            db = d + wf / 2 + _uniform(rng, prm.occluder_back_gap_m) + wb / 2
            hf = _uniform(rng, FORESIGHT_TALL_HEIGHT_M) if k % 3 == 0 else low()
            front = _square_pillar(start[0] + d * math.cos(ang), start[1] + d * math.sin(ang), wf, hf)
            back_p = _square_pillar(start[0] + db * math.cos(ang), start[1] + db * math.sin(ang), wb, low())
            # a sight line at an angle brings the squares' corners closer than the gap along it
            pair_gap = _rect_gaps(np.array([_footprint(front)]), _footprint(back_p))[0]
            if pair_gap >= prm.open_gap_min_m and place([front, back_p]):
                pillars += [front, back_p]
                break
    # Partitions: a low wall from side wall to side wall with a few openings, none on the straight line.
    for _ in range(int(rng.integers(prm.partitions[0], prm.partitions[1] + 1))):
        for _ in range(prm.tries):
            xp = _uniform(rng, prm.partition_x_m)
            line_y = start[1] + (xp - start[0]) * math.tan(heading)
            holes = []
            for _ in range(int(rng.integers(prm.openings[0], prm.openings[1] + 1))):
                off = _uniform(rng, prm.opening_offset_m) * (1 if rng.random() < 0.5 else -1)
                wo = _uniform(rng, prm.opening_width_m)
                holes.append((line_y + off - wo / 2, line_y + off + wo / 2))
            holes.sort()
            edges = [-inner, *[v for hole in holes for v in hole], inner]
            segs = [(edges[i], edges[i + 1]) for i in range(0, len(edges), 2)]
            # every piece of wall at least 0.2 m long (this also drops holes that overlap or leave the room)
            if any(b - a < 0.2 for a, b in segs):
                continue
            h = low()
            ft = prm.low_wall_thickness_m
            wall = [Box((xp - ft / 2, a, 0), (xp + ft / 2, b, h), CLS_BUILDING) for a, b in segs]
            if place(wall, margin_m=0.0):
                break
    # Screened cups: a U of low fence open towards the start, a pillar standing in its mouth. From
    # outside the screen hides the middle of the back wall, so the cup looks like a way through; the
    # robot sees it is closed only once beside the screen, inside the cup.
    for _ in range(int(rng.integers(prm.cups[0], prm.cups[1] + 1))):
        for _ in range(prm.tries):
            ws = _uniform(rng, prm.pillar_width_m)
            side, back = _uniform(rng, prm.cup_side_gap_m), _uniform(rng, prm.cup_back_gap_m)
            x0 = _uniform(rng, prm.cup_x_m)
            line_y = start[1] + (x0 - start[0]) * math.tan(heading)
            yc = line_y + _uniform(rng, (-prm.cup_y_offset_m, prm.cup_y_offset_m))
            w_in, d_in, ft, h = ws + 2 * side, ws + back, prm.low_wall_thickness_m, low()
            y0, y1 = yc - w_in / 2, yc + w_in / 2
            screen = _square_pillar(x0 + ws / 2, yc, ws, low())
            cup = [Box((x0, y0 - ft, 0), (x0 + d_in + ft, y0, h), CLS_FENCE),
                   Box((x0, y1, 0), (x0 + d_in + ft, y1 + ft, h), CLS_FENCE),
                   Box((x0 + d_in, y0, 0), (x0 + d_in + ft, y1, h), CLS_FENCE)]
            if place([*cup, screen]):
                pillars.append(screen)
                break
    # Low vehicles, along x or y.
    for _ in range(int(rng.integers(prm.vehicles[0], prm.vehicles[1] + 1))):
        for _ in range(prm.tries):
            lx, ly = _uniform(rng, prm.vehicle_size_m[0]), _uniform(rng, prm.vehicle_size_m[1])
            if rng.random() < 0.5:
                lx, ly = ly, lx
            x, y = _uniform(rng, (-inner, inner)), _uniform(rng, (-inner, inner))
            cls = CLS_CAR if rng.random() < 0.6 else CLS_OTHER_VEHICLE
            if place([Box((x - lx / 2, y - ly / 2, 0), (x + lx / 2, y + ly / 2, low()), cls)]):
                break
    # The field: each pillar either starts a new low wall where it stands, or extends a wall at its end,
    # straight on or turning by 90 degrees, which grows walls with corners and pockets of every shape.
    chains: list[list] = []   # per wall: its pillars, the direction it grows in (unit x-y)
    n_target = int(rng.integers(prm.pillars[0], prm.pillars[1] + 1))
    # One budget of tries for the whole field (a wall whose end is boxed in must not stop the others);
    # a full room ends the field with fewer pillars than the target.
    for _ in range(prm.tries * n_target):
        if len(pillars) >= n_target:
            break
        w = _uniform(rng, prm.pillar_width_m)
        h = _uniform(rng, FORESIGHT_TALL_HEIGHT_M) if rng.random() < prm.tall_share else low()
        chain = None
        if chains and rng.random() < prm.join_share:
            chain = chains[int(rng.integers(len(chains)))]
            end, (ux, uy) = chain[0][-1], chain[1]
            if rng.random() < prm.turn_share:
                ux, uy = (-uy, ux) if rng.random() < 0.5 else (uy, -ux)
            we = end.max_m[0] - end.min_m[0]
            step = (we + w) / 2 + _uniform(rng, prm.join_gap_m)
            x = (end.min_m[0] + end.max_m[0]) / 2 + ux * step
            y = (end.min_m[1] + end.max_m[1]) / 2 + uy * step
        else:
            x, y = _uniform(rng, (-inner, inner)), _uniform(rng, (-inner, inner))
            ux, uy = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)][int(rng.integers(4))]
        p = _square_pillar(x, y, w, h)
        if place([p]):
            pillars.append(p)
            if chain is None:
                chains.append([[p], (ux, uy)])
            else:
                chain[0].append(p)
                chain[1] = (ux, uy)
    return {"bounds_min_m": (-half, -half, 0.0), "bounds_max_m": (half, half, prm.height_m),
            "primitives": tuple(prims), "start_m": start, "goal_m": goal, "start_yaw_rad": heading,
            "hidden_indices": hidden_from(prims, start)}


# ----- corridor (foresight) ------------------------------------------------------------------
@dataclass(frozen=True)
class CorridorParams:
    """Parameters of `corridor` (lengths in m; ranges are (low, high) of a uniform draw)."""

    half_width_m: float = 1.5             # 3 x 30 m along y (AGRNav section V)
    half_length_m: float = 15.0
    height_m: float = 5.0
    wall_thickness_m: float = 0.2
    floor_tiles: tuple[int, int] = (1, 10)
    start_y_m: float = -13.0
    goal_y_m: float = 13.0
    end_x_range_m: tuple[float, float] = (-0.4, 0.4)
    end_clear_radius_m: float = 1.2
    obstacle_y_range_m: tuple[float, float] = (-11.0, 11.0)
    obstacles: tuple[int, int] = (14, 20)  # against the side walls
    kind_shares: tuple[float, float, float] = (0.5, 0.3, 0.2)  # square pillar, wall block, vehicle
    pillar_width_m: tuple[float, float] = (0.8, 1.2)
    block_reach_m: tuple[float, float] = (0.8, 1.3)  # across the corridor, from the wall
    block_depth_m: tuple[float, float] = (0.3, 1.0)  # along the corridor
    vehicle_size_m: tuple[tuple[float, float], tuple[float, float]] = ((0.8, 1.1), (1.4, 2.2))  # across, along
    low_height_m: tuple[float, float] = (0.8, 1.25)
    tall_share: float = 0.25              # pillars and blocks drawn FORESIGHT_TALL_HEIGHT_M tall
    join_share: float = 0.35              # an obstacle put right behind an earlier one on the same wall
    behind_joined_share: float = 0.5      # of those: touching it (a longer block), else a gap of behind_gap_m
    join_gap_m: tuple[float, float] = (0.0, 0.1)
    behind_gap_m: tuple[float, float] = (1.3, 2.0)
    closed_gap_max_m: float = 0.3
    open_gap_min_m: float = 1.3
    ground_clearance_m: float = GROUND_WAY_CLEARANCE_M
    barrier_share: float = 0.1            # corridors with one low full-width fence (the only forced flight)
    barrier_depth_m: tuple[float, float] = (0.2, 0.5)
    tries: int = 40


CORRIDOR = CorridorParams()


@register_world("corridor")
def _corridor(rng: np.random.Generator, prm: CorridorParams = CORRIDOR) -> dict:
    """3 x 30 x 5 m along y; low and tall obstacles against the side walls, in chicanes and blocks that hide
    what stands right behind them; a drivable way always, a full-width low fence rarely."""
    hx, hy, t = prm.half_width_m, prm.half_length_m, prm.wall_thickness_m
    inner = hx - t
    prims: list = _mixed_floor(rng, (-hx, -hy), (hx, hy), prm.floor_tiles)
    walls = _perimeter((-hx, -hy), (hx, hy), t, prm.height_m)
    prims += walls
    start = (_uniform(rng, prm.end_x_range_m), prm.start_y_m, 0.0)
    goal = (_uniform(rng, prm.end_x_range_m), prm.goal_y_m, 0.0)
    ends = (start[:2], goal[:2])
    fp = _Footprints((-hx, -hy), (hx, hy), start[:2], goal[:2], prm.closed_gap_max_m, prm.open_gap_min_m,
                     prm.ground_clearance_m)
    fp.add([_footprint(w) for w in walls])
    placed: list[Box] = []

    def height(tall_ok: bool) -> float:
        if tall_ok and rng.random() < prm.tall_share:
            return _uniform(rng, FORESIGHT_TALL_HEIGHT_M)
        return _uniform(rng, prm.low_height_m)

    for _ in range(int(rng.integers(prm.obstacles[0], prm.obstacles[1] + 1))):
        for _ in range(prm.tries):
            kind = int(np.searchsorted(np.cumsum(prm.kind_shares), rng.random(), side="right"))
            if kind == 0:
                across = along = _uniform(rng, prm.pillar_width_m)
                cls = CLS_POLE
            elif kind == 1:
                across, along = _uniform(rng, prm.block_reach_m), _uniform(rng, prm.block_depth_m)
                cls = CLS_BUILDING
            else:
                across, along = _uniform(rng, prm.vehicle_size_m[0]), _uniform(rng, prm.vehicle_size_m[1])
                cls = CLS_CAR if rng.random() < 0.6 else CLS_OTHER_VEHICLE
            if placed and rng.random() < prm.join_share:
                # Right behind an earlier obstacle, against the same wall: seen from the start, the
                # first one hides it.
                a = placed[int(rng.integers(len(placed)))]
                left = a.min_m[0] <= -inner + 1e-9
                gap = prm.join_gap_m if rng.random() < prm.behind_joined_share else prm.behind_gap_m
                y0 = a.max_m[1] + _uniform(rng, gap)
            else:
                left = rng.random() < 0.5
                y0 = _uniform(rng, prm.obstacle_y_range_m)
            x0, x1 = (-inner, -inner + across) if left else (inner - across, inner)
            if y0 + along > prm.obstacle_y_range_m[1]:
                continue
            b = Box((x0, y0, 0), (x1, y0 + along, height(kind != 2)), cls)
            r = _footprint(b)
            if _far_from(r, ends, prm.end_clear_radius_m) and fp.try_add([r]):
                prims.append(b)
                placed.append(b)
                break
    if rng.random() < prm.barrier_share:
        # A low fence across the whole width, where it touches nothing: the robot must fly over it.
        for _ in range(prm.tries):
            y0 = _uniform(rng, prm.obstacle_y_range_m)
            r = (-inner, y0, inner, y0 + _uniform(rng, prm.barrier_depth_m))
            if _far_from(r, ends, prm.end_clear_radius_m) and np.all(_rect_gaps(fp.rects[4:], r) >= prm.open_gap_min_m):
                prims.append(Box((r[0], r[1], 0), (r[2], r[3], _uniform(rng, prm.low_height_m)), CLS_FENCE))
                break
    return {"bounds_min_m": (-hx, -hy, 0.0), "bounds_max_m": (hx, hy, prm.height_m), "primitives": tuple(prims),
            "start_m": start, "goal_m": goal, "start_yaw_rad": _heading(start, goal),
            "hidden_indices": hidden_from(prims, start)}


# ----- street --------------------------------------------------------------------------------
@register_world("street")
def _street(rng: np.random.Generator) -> dict:
    """40 x 40 x 10 m street along x: road, sidewalks, terrain; buildings, trees, bushes, cars, poles, fences."""
    half, height = 20.0, 10.0
    road_w = float(rng.uniform(6.0, 9.0))
    walk_w = float(rng.uniform(1.5, 3.0))
    r0, r1 = -road_w / 2, road_w / 2
    w0, w1 = r0 - walk_w, r1 + walk_w
    prims: list = [GroundPatch((-half, r0), (half, r1), CLS_ROAD),
                   GroundPatch((-half, w0), (half, r0), CLS_SIDEWALK),
                   GroundPatch((-half, r1), (half, w1), CLS_SIDEWALK),
                   GroundPatch((-half, -half), (half, w0), CLS_TERRAIN),
                   GroundPatch((-half, w1), (half, half), CLS_TERRAIN)]
    placer = _Placer(rng)
    lane = road_w / 4
    start = (-14.0 + float(rng.uniform(-2, 2)), float(rng.uniform(-lane, lane) * 0.5), 0.0)
    goal = (14.0 + float(rng.uniform(-2, 2)), float(rng.uniform(-lane, lane) * 0.5), 0.0)
    placer.add(start[0], start[1], 1.5)
    placer.add(goal[0], goal[1], 1.5)
    # Buildings in a row on each side behind the terrain strip's front, with gaps between them.
    for side in (-1, 1):
        x = -half + float(rng.uniform(0, 3))
        while x < half - 3:
            length = float(rng.uniform(5, 12))
            depth = float(rng.uniform(4, 8))
            setback = float(rng.uniform(1.5, 5.0))
            x1 = min(x + length, half)
            yb0 = (w1 + setback) if side > 0 else (w0 - setback - depth)
            yb1 = min(yb0 + depth, half) if side > 0 else yb0 + depth
            yb0 = max(yb0, -half)
            if yb1 - yb0 > 0.5:
                prims.append(Box((x, yb0, 0), (x1, yb1, float(rng.uniform(3.5, 9.5))), CLS_BUILDING))
                placer.add_box(x, yb0, x1, yb1)
            x = x1 + float(rng.uniform(1.5, 6))
    # Cars parked along both kerbs and a few in the lanes.
    n_cars, cars = int(rng.integers(3, 9)), 0
    for _ in range(n_cars * 5):
        if cars >= n_cars:
            break
        big = rng.random() < 0.2
        lx = float(rng.uniform(5.0, 7.0) if big else rng.uniform(3.8, 4.6))
        ly = float(rng.uniform(2.2, 2.5) if big else rng.uniform(1.7, 1.9))
        hz = float(rng.uniform(2.5, 3.2) if big else rng.uniform(1.4, 1.6))
        x = float(rng.uniform(-half + 3, half - 3))
        y = float(rng.choice([r0 + ly / 2 + 0.2, r1 - ly / 2 - 0.2, rng.uniform(r0 + ly / 2, r1 - ly / 2)]))
        if placer.fits_box(x - lx / 2, y - ly / 2, x + lx / 2, y + ly / 2, 0.5):
            prims.append(Box((x - lx / 2, y - ly / 2, 0), (x + lx / 2, y + ly / 2, hz),
                             CLS_OTHER_VEHICLE if big else CLS_CAR))
            placer.add_box(x - lx / 2, y - ly / 2, x + lx / 2, y + ly / 2)
            cars += 1
    # Poles at the kerb, trees on the sidewalk's outer edge and on the terrain, bushes and fences.
    for _ in range(int(rng.integers(3, 8))):
        side = 1 if rng.random() < 0.5 else -1
        x, y = float(rng.uniform(-half + 1, half - 1)), (r1 + 0.3) if side > 0 else (r0 - 0.3)
        r = float(rng.uniform(0.07, 0.15))
        if placer.fits(x, y, r, 0.8):
            prims.append(Cylinder((x, y), r, 0.0, float(rng.uniform(3.0, 6.0)), CLS_POLE))
            placer.add(x, y, r)
    n_trees, trees = int(rng.integers(4, 12)), 0
    for _ in range(n_trees * 10):
        if trees >= n_trees:
            break
        side = 1 if rng.random() < 0.5 else -1
        y_lo, y_hi = (w1 - 0.5, half - 1.0) if side > 0 else (-half + 1.0, w0 + 0.5)
        x, y = float(rng.uniform(-half + 1, half - 1)), float(rng.uniform(y_lo, y_hi))
        crown = float(rng.uniform(0.8, 1.6))
        if not placer.fits(x, y, crown, 0.3):
            continue
        trunk_r = float(rng.uniform(0.1, 0.22))
        trunk_h = float(rng.uniform(1.6, 2.8))
        prims.append(Cylinder((x, y), trunk_r, 0.0, trunk_h, CLS_TRUNK))
        prims.append(Cylinder((x, y), crown, trunk_h - 0.3, trunk_h + float(rng.uniform(1.5, 3.0)), CLS_VEGETATION))
        placer.add(x, y, crown)
        trees += 1
    for _ in range(int(rng.integers(3, 10)) * 3):
        side = 1 if rng.random() < 0.5 else -1
        y_lo, y_hi = (w1 + 0.3, half - 0.5) if side > 0 else (-half + 0.5, w0 - 0.3)
        x, y = float(rng.uniform(-half + 1, half - 1)), float(rng.uniform(y_lo, y_hi))
        if rng.random() < 0.5:
            r = float(rng.uniform(0.4, 1.0))
            if placer.fits(x, y, r, 0.2):
                prims.append(Cylinder((x, y), r, 0.0, float(rng.uniform(0.4, 1.2)), CLS_VEGETATION))
                placer.add(x, y, r)
        else:
            lx = float(rng.uniform(2.0, 6.0))
            if placer.fits_box(x - lx / 2, y - 0.04, x + lx / 2, y + 0.04, 0.2):
                prims.append(Box((x - lx / 2, y - 0.04, 0), (x + lx / 2, y + 0.04, float(rng.uniform(0.9, 1.6))),
                                 CLS_FENCE))
                placer.add_box(x - lx / 2, y - 0.04, x + lx / 2, y + 0.04)
    # hidden_indices stay empty: the street is for training data, where nobody asks for them.
    return {"bounds_min_m": (-half, -half, 0.0), "bounds_max_m": (half, half, height), "primitives": tuple(prims),
            "start_m": start, "goal_m": goal, "start_yaw_rad": _heading(start, goal)}


def _heading(a, b) -> float:
    return float(math.atan2(b[1] - a[1], b[0] - a[0]))
