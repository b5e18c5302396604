"""The benchmark worlds where hidden obstacles can change the route: `square_room` (`RoomParams`)
and `corridor` (`CorridorParams`), with their shared footprint rules. See
`agrnav.world.generators` for what each draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from agrnav.world.layout import (
    GROUND_WAY_CLEARANCE_M,
    heading,
    hidden_from,
    mixed_floor,
    perimeter,
    register_world,
    square_pillar,
)
from agrnav.world.primitives import (
    CLS_BUILDING,
    CLS_CAR,
    CLS_FENCE,
    CLS_OTHER_VEHICLE,
    CLS_POLE,
    Box,
)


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


class _Room:
    """One `square_room` draw in progress: the random stream, the parameters, what is placed so far and the
    placement rule (inside the room, clear of start and goal, and the gap rules of `_Footprints`)."""

    def __init__(self, rng: np.random.Generator, prm: RoomParams) -> None:
        self.rng, self.prm = rng, prm
        half, t = prm.half_size_m, prm.wall_thickness_m
        self.half, self.inner = half, half - t
        self.prims: list = mixed_floor(rng, (-half, -half), (half, half), prm.floor_tiles)
        walls = perimeter((-half, -half), (half, half), t, prm.height_m)
        self.prims += walls
        self.start = (prm.start_x_m, _uniform(rng, prm.end_y_range_m), 0.0)
        self.goal = (prm.goal_x_m, _uniform(rng, prm.end_y_range_m), 0.0)
        self.ends = (self.start[:2], self.goal[:2])
        self.fp = _Footprints((-half, -half), (half, half), self.start[:2], self.goal[:2], prm.closed_gap_max_m,
                              prm.open_gap_min_m, prm.ground_clearance_m)
        self.fp.add([_footprint(w) for w in walls])
        self.yaw = heading(self.start, self.goal)
        self.pillars: list[Box] = []

    def low(self) -> float:
        return _uniform(self.rng, self.prm.low_height_m)

    def count(self, bounds: tuple[int, int]) -> int:
        return int(self.rng.integers(bounds[0], bounds[1] + 1))

    def line_y(self, x: float) -> float:
        """y of the straight start-goal line at x."""
        return self.start[1] + (x - self.start[0]) * math.tan(self.yaw)

    def place(self, boxes, margin_m: float = 1e-6) -> bool:
        rects = [_footprint(b) for b in boxes]
        lo, hi = -self.inner + margin_m - 1e-6, self.inner - margin_m + 1e-6
        if not all(lo <= r[0] and r[2] <= hi and lo <= r[1] and r[3] <= hi and
                   _far_from(r, self.ends, self.prm.end_clear_radius_m) for r in rects):
            return False
        if self.fp.try_add(rects):
            self.prims.extend(boxes)
            return True
        return False


def _room_occluder_pairs(r: _Room) -> None:
    """A pillar ahead of the start and another right behind it on the same sight line."""
    prm, rng, start = r.prm, r.rng, r.start
    for k in range(r.count(prm.occluder_pairs)):
        for _ in range(prm.tries):
            ang = r.yaw + _uniform(rng, (-prm.occluder_bearing_rad, prm.occluder_bearing_rad))
            d = _uniform(rng, prm.occluder_distance_m)
            wf, wb = _uniform(rng, (1.0, prm.pillar_width_m[1])), _uniform(rng, (prm.pillar_width_m[0], 1.0))
            db = d + wf / 2 + _uniform(rng, prm.occluder_back_gap_m) + wb / 2
            hf = _uniform(rng, FORESIGHT_TALL_HEIGHT_M) if k % 3 == 0 else r.low()
            front = square_pillar(start[0] + d * math.cos(ang), start[1] + d * math.sin(ang), wf, hf)
            back_p = square_pillar(start[0] + db * math.cos(ang), start[1] + db * math.sin(ang), wb, r.low())
            # a sight line at an angle brings the squares' corners closer than the gap along it
            pair_gap = _rect_gaps(np.array([_footprint(front)]), _footprint(back_p))[0]
            if pair_gap >= prm.open_gap_min_m and r.place([front, back_p]):
                r.pillars += [front, back_p]
                break


def _room_partitions(r: _Room) -> None:
    """A low wall from side wall to side wall with a few openings, none on the straight line."""
    prm, rng, inner = r.prm, r.rng, r.inner
    for _ in range(r.count(prm.partitions)):
        for _ in range(prm.tries):
            xp = _uniform(rng, prm.partition_x_m)
            line_y = r.line_y(xp)
            holes = []
            for _ in range(r.count(prm.openings)):
                off = _uniform(rng, prm.opening_offset_m) * (1 if rng.random() < 0.5 else -1)
                wo = _uniform(rng, prm.opening_width_m)
                holes.append((line_y + off - wo / 2, line_y + off + wo / 2))
            holes.sort()
            edges = [-inner, *[v for hole in holes for v in hole], inner]
            segs = [(edges[i], edges[i + 1]) for i in range(0, len(edges), 2)]
            # every piece of wall at least 0.2 m long (this also drops holes that overlap or leave the room)
            if any(b - a < 0.2 for a, b in segs):
                continue
            h = r.low()
            ft = prm.low_wall_thickness_m
            wall = [Box((xp - ft / 2, a, 0), (xp + ft / 2, b, h), CLS_BUILDING) for a, b in segs]
            if r.place(wall, margin_m=0.0):
                break


def _room_cups(r: _Room) -> None:
    """Screened cups: a U of low fence open towards the start, a pillar standing in its mouth. From outside the
    screen hides the middle of the back wall, so the cup looks like a way through; the robot sees it is closed
    only once beside the screen, inside the cup."""
    prm, rng = r.prm, r.rng
    for _ in range(r.count(prm.cups)):
        for _ in range(prm.tries):
            ws = _uniform(rng, prm.pillar_width_m)
            side, back = _uniform(rng, prm.cup_side_gap_m), _uniform(rng, prm.cup_back_gap_m)
            x0 = _uniform(rng, prm.cup_x_m)
            yc = r.line_y(x0) + _uniform(rng, (-prm.cup_y_offset_m, prm.cup_y_offset_m))
            w_in, d_in, ft, h = ws + 2 * side, ws + back, prm.low_wall_thickness_m, r.low()
            y0, y1 = yc - w_in / 2, yc + w_in / 2
            screen = square_pillar(x0 + ws / 2, yc, ws, r.low())
            cup = [Box((x0, y0 - ft, 0), (x0 + d_in + ft, y0, h), CLS_FENCE),
                   Box((x0, y1, 0), (x0 + d_in + ft, y1 + ft, h), CLS_FENCE),
                   Box((x0 + d_in, y0, 0), (x0 + d_in + ft, y1, h), CLS_FENCE)]
            if r.place([*cup, screen]):
                r.pillars.append(screen)
                break


def _room_vehicles(r: _Room) -> None:
    """Low vehicles, along x or y."""
    prm, rng, inner = r.prm, r.rng, r.inner
    for _ in range(r.count(prm.vehicles)):
        for _ in range(prm.tries):
            lx, ly = _uniform(rng, prm.vehicle_size_m[0]), _uniform(rng, prm.vehicle_size_m[1])
            if rng.random() < 0.5:
                lx, ly = ly, lx
            x, y = _uniform(rng, (-inner, inner)), _uniform(rng, (-inner, inner))
            cls = CLS_CAR if rng.random() < 0.6 else CLS_OTHER_VEHICLE
            if r.place([Box((x - lx / 2, y - ly / 2, 0), (x + lx / 2, y + ly / 2, r.low()), cls)]):
                break


def _room_field(r: _Room) -> None:
    """The field: each pillar either starts a new low wall where it stands, or extends a wall at its end,
    straight on or turning by 90 degrees, which grows walls with corners and pockets of every shape."""
    prm, rng, inner = r.prm, r.rng, r.inner
    chains: list[list] = []   # per wall: its pillars, the direction it grows in (unit x-y)
    n_target = r.count(prm.pillars)
    # One budget of tries for the whole field (a wall whose end is boxed in must not stop the others);
    # a full room ends the field with fewer pillars than the target.
    for _ in range(prm.tries * n_target):
        if len(r.pillars) >= n_target:
            break
        w = _uniform(rng, prm.pillar_width_m)
        h = _uniform(rng, FORESIGHT_TALL_HEIGHT_M) if rng.random() < prm.tall_share else r.low()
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
        p = square_pillar(x, y, w, h)
        if r.place([p]):
            r.pillars.append(p)
            if chain is None:
                chains.append([[p], (ux, uy)])
            else:
                chain[0].append(p)
                chain[1] = (ux, uy)


@register_world("square_room")
def _square_room(rng: np.random.Generator, prm: RoomParams = ROOM) -> dict:
    """20 x 20 x 5 m: a low partition with openings off the straight line, occluder pairs, cars, and a field
    of the parent's pillars grown into low walls, some tall; a ground way always. See the module docstring.
    The parts are drawn in this order from one random stream (the order is part of the layout)."""
    r = _Room(rng, prm)
    for part in (_room_occluder_pairs, _room_partitions, _room_cups, _room_vehicles, _room_field):
        part(r)
    return {"bounds_min_m": (-r.half, -r.half, 0.0), "bounds_max_m": (r.half, r.half, prm.height_m),
            "primitives": tuple(r.prims), "start_m": r.start, "goal_m": r.goal, "start_yaw_rad": r.yaw,
            "hidden_indices": hidden_from(r.prims, r.start)}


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
    prims: list = mixed_floor(rng, (-hx, -hy), (hx, hy), prm.floor_tiles)
    walls = perimeter((-hx, -hy), (hx, hy), t, prm.height_m)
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
            "start_m": start, "goal_m": goal, "start_yaw_rad": heading(start, goal),
            "hidden_indices": hidden_from(prims, start)}
