"""What every world generator shares: the seed bands, the registry and `make_world` with its
bounded redraws, the feasibility checks (start and goal clear, connected around tall obstacles or
on the ground, obstacles hidden from the start) and the placement building blocks.

The generators themselves live in `wall_worlds`, `foresight_worlds` and `street`;
`agrnav.world.generators` imports them all (registering them) and is where users import from. The
building blocks a world of one's own needs are public (`Placer`, `mixed_floor`, `perimeter`,
`square_pillar`, `heading`, `footprint_mask`, the checks); the layout contract, field by field, is in
docs/CONTRACTS.md, "World layout contract".
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.plugins import load_entry_points
from agrnav.registry import register
from agrnav.world.primitives import (
    CLS_BUILDING,
    CLS_POLE,
    FLOOR_CLASSES,
    Box,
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
#: Robot radius used to inflate tall obstacles in the connectivity check (m); the simulator's body
#: sphere (agrnav.sim.robot.RobotConfig.radius_m) takes its default from here.
ROBOT_RADIUS_M = 0.3
#: The planner's margin beyond the body: one 0.1 m map voxel (its inflation is ROBOT_RADIUS_M + this).
PLANNER_MARGIN_M = 0.1
#: An obstacle whose base is at least this high can be driven under: the body (a sphere whose lowest
#: point is on the floor) reaches 2 r, the planner keeps its margin above that, and one voxel more
#: absorbs the map's rounding of the base (agrnav.mapping.inflation, the capsule).
DRIVE_UNDER_CLEARANCE_M = 2 * ROBOT_RADIUS_M + 2 * PLANNER_MARGIN_M
#: An obstacle can be flown over only when at least this much room is left between its top and the
#: ceiling: the inflation below the robot's lowest point (r + margin), the body (2 r) with its
#: margin above, and one voxel of rounding.
FLY_OVER_HEADROOM_M = 3 * ROBOT_RADIUS_M + 3 * PLANNER_MARGIN_M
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


def _register_entry_point(name: str, fn: Callable) -> None:
    """How an entry point of group `agrnav.worlds` that names a callable is registered (agrnav.plugins)."""
    register_world(name)(fn)


def world_names() -> list[str]:
    """Registered world names, sorted (entry points of group `agrnav.worlds` included; agrnav.plugins)."""
    load_entry_points("worlds", _register_entry_point)
    return sorted(_REGISTRY)


def make_world(name: str, seed: int) -> World:
    """The world `name` for `seed` (deterministic); see the module docstring for the resampling."""
    load_entry_points("worlds", _register_entry_point)
    if name not in _REGISTRY:
        raise BadArgumentError(f"make_world.name: expected one of {world_names()}, found {name!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BadArgumentError(f"make_world.seed: expected an integer >= 0, found {seed!r}")
    rng = np.random.default_rng(int(seed))
    for attempt in range(MAX_RESAMPLES + 1):
        layout = _REGISTRY[name](rng)
        _check_layout(name, layout)
        world = World(name=name, seed=int(seed), resample_count=attempt, **layout)
        if feasible(world, require_hidden=name in _NEEDS_HIDDEN):
            return world
    raise AgrnavError(f"make_world: no feasible {name!r} layout for seed {seed} in {MAX_RESAMPLES} redraws")


#: The keys of a layout dict (World's fields that a generator gives; docs/CONTRACTS.md, "World layout contract").
LAYOUT_REQUIRED = ("bounds_min_m", "bounds_max_m", "primitives", "start_m", "goal_m")
LAYOUT_OPTIONAL = ("start_yaw_rad", "hidden_indices")


def _check_layout(name: str, layout) -> None:
    """A generator's return value names only World's layout fields, and all the required ones."""
    if not isinstance(layout, dict):
        raise BadArgumentError(f"world {name!r}: expected its generator to return a layout dict, found "
                               f"{type(layout).__name__}")
    missing = [k for k in LAYOUT_REQUIRED if k not in layout]
    unknown = sorted(k for k in layout if k not in LAYOUT_REQUIRED + LAYOUT_OPTIONAL)
    if missing or unknown:
        raise BadArgumentError(f"world {name!r}: expected a layout dict with {list(LAYOUT_REQUIRED)} and optionally "
                               f"{list(LAYOUT_OPTIONAL)}, found missing {missing}, unknown {unknown}")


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


def _base_top(p) -> tuple[float, float]:
    return (p.min_m[2], p.max_m[2]) if isinstance(p, Box) else (p.z_min_m, p.z_max_m)


def passable_under(p) -> bool:
    """Can the robot drive under obstacle `p` (its base at least DRIVE_UNDER_CLEARANCE_M above the floor)?"""
    return _base_top(p)[0] >= DRIVE_UNDER_CLEARANCE_M


def flyable_over(p, ceiling_m: float) -> bool:
    """Can the robot fly over obstacle `p` under a ceiling at `ceiling_m`: lower than TALL_OBSTACLE_M, and
    at least FLY_OVER_HEADROOM_M left between its top and the ceiling?"""
    top = _base_top(p)[1]
    return top < TALL_OBSTACLE_M and top + FLY_OVER_HEADROOM_M <= ceiling_m


def connected_around_tall(world: World, cell_m: float = 0.1) -> bool:
    """Are start and goal in one 4-connected component of the free plane, where the obstacles that can be
    neither driven under (`passable_under`) nor flown over under the world's top (`flyable_over`) block,
    inflated by ROBOT_RADIUS_M? A raised crown is no wall; a low box under a low ceiling may be one."""
    ceiling = float(world.bounds_max_m[2])
    walls = [p for p in world.obstacles if not passable_under(p) and not flyable_over(p, ceiling)]
    return _connected(world, walls, ROBOT_RADIUS_M, cell_m)


def connected_on_ground(world: World, clearance_m: float = GROUND_WAY_CLEARANCE_M, cell_m: float = 0.1) -> bool:
    """Is there a pure ground way from start to goal: are they in one 4-connected component of the cells
    at least `clearance_m` from every obstacle that cannot be driven under, low or tall (the default:
    passages >= 1.2 m wide)?"""
    return _connected(world, [p for p in world.obstacles if not passable_under(p)], clearance_m, cell_m)


def footprint_mask(world: World, prims, inflate_m: float, cell_m: float = 0.1, strict: bool = False) -> np.ndarray:
    """bool [X, Y] over the world's x-y extent in `cell_m` cells: the cells whose centre lies within
    `inflate_m` of the footprint of any of `prims` (closer than, with `strict`)."""
    lo = np.asarray(world.bounds_min_m[:2])
    n = np.ceil((np.asarray(world.bounds_max_m[:2]) - lo) / cell_m).astype(int)
    xs = lo[0] + (np.arange(n[0]) + 0.5) * cell_m
    ys = lo[1] + (np.arange(n[1]) + 0.5) * cell_m
    out = np.zeros(tuple(n), dtype=bool)
    r = float(inflate_m)
    for p in prims:
        if isinstance(p, Box):
            b_lo, b_hi = np.asarray(p.min_m[:2]), np.asarray(p.max_m[:2])
        else:
            b_lo = np.asarray(p.center_xy_m) - p.radius_m
            b_hi = np.asarray(p.center_xy_m) + p.radius_m
        # Only the cells within reach of the obstacle's inflated bounding box can change.
        i0 = np.clip(np.floor((b_lo - r - lo) / cell_m).astype(int) - 1, 0, n)
        i1 = np.clip(np.ceil((b_hi + r - lo) / cell_m).astype(int) + 1, 0, n)
        x, y = np.meshgrid(xs[i0[0]:i1[0]], ys[i0[1]:i1[1]], indexing="ij")
        if isinstance(p, Box):
            dx = np.maximum(np.maximum(b_lo[0] - x, x - b_hi[0]), 0.0)
            dy = np.maximum(np.maximum(b_lo[1] - y, y - b_hi[1]), 0.0)
            d2 = dx * dx + dy * dy
            hit = d2 < r * r if strict else d2 <= r * r
        else:
            d = np.hypot(x - p.center_xy_m[0], y - p.center_xy_m[1])
            hit = d < p.radius_m + r if strict else d <= p.radius_m + r
        out[i0[0]:i1[0], i0[1]:i1[1]] |= hit
    return out


def _connected(world: World, blocking, r: float, cell_m: float) -> bool:
    """Start and goal in one 4-connected component of the plane where the obstacles `blocking`, inflated
    by `r`, block."""
    blocked = footprint_mask(world, blocking, r, cell_m, strict=True)
    lo = np.asarray(world.bounds_min_m[:2])
    n = np.asarray(blocked.shape)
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
class Placer:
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


def mixed_floor(rng: np.random.Generator, lo_xy, hi_xy, tiles_xy) -> list[GroundPatch]:
    """A tiling of the floor rectangle `lo_xy`..`hi_xy` (m) by `tiles_xy` = (nx, ny) road / sidewalk / terrain
    patches, every class present when there are at least 3 tiles (draws from `rng`)."""
    nx, ny = tiles_xy
    xs = np.linspace(lo_xy[0], hi_xy[0], nx + 1)
    ys = np.linspace(lo_xy[1], hi_xy[1], ny + 1)
    cls = rng.choice(np.array(FLOOR_CLASSES), size=nx * ny)
    if nx * ny >= 3:
        idx = rng.choice(nx * ny, size=3, replace=False)
        cls[idx] = FLOOR_CLASSES
    return [GroundPatch((xs[i], ys[j]), (xs[i + 1], ys[j + 1]), int(cls[i * ny + j]))
            for i in range(nx) for j in range(ny)]


def perimeter(lo, hi, thickness: float, height: float) -> list[Box]:
    """Four building walls `thickness` m thick and `height` m tall just inside the rectangle `lo`..`hi` (x-y, m)."""
    (x0, y0), (x1, y1), t = lo, hi, thickness
    return [Box((x0, y0, 0), (x0 + t, y1, height), CLS_BUILDING), Box((x1 - t, y0, 0), (x1, y1, height), CLS_BUILDING),
            Box((x0 + t, y0, 0), (x1 - t, y0 + t, height), CLS_BUILDING),
            Box((x0 + t, y1 - t, 0), (x1 - t, y1, height), CLS_BUILDING)]


def square_pillar(x, y, w, h, cls=CLS_POLE) -> Box:
    """A `w` x `w` m pillar `h` m tall standing on the floor, centred on (x, y)."""
    return Box((x - w / 2, y - w / 2, 0), (x + w / 2, y + w / 2, h), cls)


def _low_height(rng) -> float:
    return float(rng.uniform(0.8, 1.25))


def _tall_height(rng) -> float:
    return float(rng.uniform(TALL_OBSTACLE_M, 4.0))



def heading(a, b) -> float:
    """Heading from point `a` to point `b` about z (rad; 0 = +x): a start yaw that faces the goal."""
    return float(math.atan2(b[1] - a[1], b[0] - a[0]))

