"""Seeded world generators in a registry: `square_room`, `corridor` (AGRNav Table 1) and `street`.

AGRNav section V evaluates in a 20 x 20 x 5 m square room and a 3 x 30 x 5 m corridor. The square
room follows the parent planners' world (FACTS.md section 4): square pillars 0.8-1.2 m wide and
0.8-1.25 m tall that the robot may fly over, plus a 1 m high wall across the whole room that forces
one take-off; we add tall pillars (>= 2.5 m) that must be driven or flown around, and occluder
pairs (an obstacle placed right behind another, seen from the start) so that occlusion prediction
matters. The corridor has rows of obstacles that either leave a passage or are low enough to fly
over. `street` is an outdoor-like scene (buildings, trees, bushes, cars, poles, fences on road /
sidewalk / terrain) used for synthetic SCONet training data in SemanticKITTI's classes.

Every generator is deterministic for its seed. A layout that fails a check (start or goal without
clearance, start and goal disconnected for a robot that may fly over low obstacles but not over
tall ones) is redrawn from the same Generator, at most MAX_RESAMPLES times; the number of redraws
is recorded on `World.resample_count` (BAD_INPUTS.md row 25).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from agrnav.errors import AgrnavError, BadArgumentError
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
        if name in _REGISTRY:
            raise ValueError(f"world {name!r} registered twice")
        _REGISTRY[name] = fn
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
    lo = np.asarray(world.bounds_min_m[:2])
    n = np.ceil((np.asarray(world.bounds_max_m[:2]) - lo) / cell_m).astype(int)
    xs = lo[0] + (np.arange(n[0]) + 0.5) * cell_m
    ys = lo[1] + (np.arange(n[1]) + 0.5) * cell_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    blocked = np.zeros(tuple(n), dtype=bool)
    r = ROBOT_RADIUS_M
    for p in world.obstacles:
        if (p.max_m[2] if isinstance(p, Box) else p.z_max_m) < TALL_OBSTACLE_M:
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


# Until the new generators land, the old names still draw the old layouts.
register_world("square_room")(_square_room_wall)
register_world("corridor")(_corridor_wall)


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
