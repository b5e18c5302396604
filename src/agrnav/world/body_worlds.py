"""Worlds that test the body, not only the floor plan: `overhang` (things to drive under, and not to
fly into from below) and `indoor` (a ceiling 2.6-3.0 m high, so that a box may be too tall to fly
over and a duct hangs where a flight would pass).

The benchmark worlds are a floor with obstacles standing on it, and a 5 m top the robot never
nears. A robot body is a sphere whose lowest point is the planned position (agrnav.sim.robot), so it
reaches 0.6 m above it: an obstacle overhead, or a ceiling, meets the top of the body first. These
two worlds hold exactly such geometry, with the paper's room size for `overhang`; they judge the
planner's clearance (agrnav.mapping.inflation, the capsule) and the world checks
(`agrnav.world.layout.passable_under`, `flyable_over`), and are not benchmark worlds of the
prediction question. Parameters are module constants, listed in the README ("Worlds").
"""

from __future__ import annotations

import numpy as np

from agrnav.world.layout import Placer, heading, mixed_floor, perimeter, register_world
from agrnav.world.primitives import (
    CLS_BUILDING,
    CLS_FENCE,
    CLS_POLE,
    CLS_TRUNK,
    CLS_VEGETATION,
    Box,
    Cylinder,
)

#: `overhang`: half size and height of the room (m), and the counts (low, high) drawn per world.
OVERHANG_HALF_M, OVERHANG_HEIGHT_M = 10.0, 5.0
OVERHANG_TREES, OVERHANG_TABLES, OVERHANG_GATES, OVERHANG_LOW, OVERHANG_TALL = (5, 9), (3, 5), (2, 3), (3, 6), (2, 4)
#: Tree crowns: base and top heights, radius (m); a crown's base is always high enough to drive under.
CROWN_BASE_M, CROWN_TOP_M, CROWN_RADIUS_M = (1.0, 1.8), (2.8, 3.6), (0.8, 1.4)
#: Tables: top height (m; below what the body drives under, low enough to fly over), size (m).
TABLE_TOP_M, TABLE_SIZE_M = (0.68, 0.76), ((1.2, 2.0), (0.8, 1.2))
#: Gates (a beam on two posts, as a shelf or a footbridge): beam base, beam depth, span (m).
GATE_BASE_M, GATE_DEPTH_M, GATE_SPAN_M = (1.1, 1.6), (0.2, 0.4), (2.5, 4.0)
#: `indoor`: half size (m), ceiling height range (m), counts (low, high).
INDOOR_HALF_M, INDOOR_CEILING_M = 8.0, (2.6, 3.0)
INDOOR_SHELVES, INDOOR_CABINETS, INDOOR_CRATES, INDOOR_TABLES, INDOOR_DUCTS = (2, 3), (2, 4), (4, 7), (2, 3), (2, 4)
#: Cabinets: too tall to fly over under the ceiling (m). Crates: low enough to fly over (m).
CABINET_HEIGHT_M, CRATE_HEIGHT_M = (1.7, 2.0), (0.8, 1.2)
#: Ducts hanging from the ceiling: base height, width, length (m).
DUCT_BASE_M, DUCT_WIDTH_M, DUCT_LENGTH_M = (1.7, 2.1), (0.4, 0.8), (2.0, 5.0)
#: A low fence across the whole room, so that every trip flies once: its x range and height (m). Next to it,
#: `overhang` grows trees whose crowns reach over it, and `indoor` hangs ducts across it.
BARRIER_X_M, BARRIER_HEIGHT_M, BARRIER_TREES = (-2.5, 2.5), (0.8, 1.1), (2, 3)
#: The gap kept between footprints that stand on the floor (m): a drivable passage for the body.
FLOOR_GAP_M = 1.3
_TRIES = 60


def _u(rng: np.random.Generator, lo_hi) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _n(rng: np.random.Generator, lo_hi) -> int:
    return int(rng.integers(lo_hi[0], lo_hi[1] + 1))


def _ends(rng, inner: float, x_m: float, y_span_m: float, placer: Placer):
    start = (-x_m, _u(rng, (-y_span_m, y_span_m)), 0.0)
    goal = (x_m, _u(rng, (-y_span_m, y_span_m)), 0.0)
    for p in (start, goal):
        placer.add(p[0], p[1], 1.2)
    return start, goal


def _spot(rng, placer: Placer, inner: float, r: float, gap: float = FLOOR_GAP_M):
    """A centre inside the room whose circle of radius r keeps `gap` to what is placed (None: no room)."""
    for _ in range(_TRIES):
        x, y = _u(rng, (-inner + r, inner - r)), _u(rng, (-inner + r, inner - r))
        if placer.fits(x, y, r, gap):
            return x, y
    return None


def _box_spot(rng, placer: Placer, inner: float, lx: float, ly: float, gap: float = FLOOR_GAP_M):
    for _ in range(_TRIES):
        x, y = _u(rng, (-inner + lx / 2, inner - lx / 2)), _u(rng, (-inner + ly / 2, inner - ly / 2))
        if placer.fits_box(x - lx / 2, y - ly / 2, x + lx / 2, y + ly / 2, gap):
            return x, y
    return None


def table(x: float, y: float, lx: float, ly: float, top_m: float, leg_m: float = 0.06) -> list[Box]:
    """A table centred on (x, y): four legs and a 0.05 m top whose upper face is at `top_m`."""
    x0, x1, y0, y1 = x - lx / 2, x + lx / 2, y - ly / 2, y + ly / 2
    base = top_m - 0.05
    legs = [Box((cx, cy, 0.0), (cx + leg_m, cy + leg_m, base), CLS_POLE)
            for cx in (x0, x1 - leg_m) for cy in (y0, y1 - leg_m)]
    return [*legs, Box((x0, y0, base), (x1, y1, top_m), CLS_BUILDING)]


def _tables(rng, placer: Placer, inner: float, count) -> list[Box]:
    out: list[Box] = []
    for _ in range(_n(rng, count)):
        lx, ly = _u(rng, TABLE_SIZE_M[0]), _u(rng, TABLE_SIZE_M[1])
        if rng.random() < 0.5:
            lx, ly = ly, lx
        spot = _box_spot(rng, placer, inner, lx, ly)
        if spot is not None:
            placer.add_box(spot[0] - lx / 2, spot[1] - ly / 2, spot[0] + lx / 2, spot[1] + ly / 2)
            out += table(spot[0], spot[1], lx, ly, _u(rng, TABLE_TOP_M))
    return out


def _barrier(rng, placer: Placer, inner: float) -> tuple[float, Box]:
    """The full-width fence (x of its face, the box); its footprint is registered with the placer."""
    xb, h = _u(rng, BARRIER_X_M), _u(rng, BARRIER_HEIGHT_M)
    placer.add_box(xb, -inner, xb + 0.2, inner)
    return xb, Box((xb, -inner, 0.0), (xb + 0.2, inner, h), CLS_FENCE)


def _tree(rng, x: float, y: float, trunk_m: float, crown_m: float) -> list[Cylinder]:
    base = _u(rng, CROWN_BASE_M)
    return [Cylinder((x, y), trunk_m, 0.0, base, CLS_TRUNK),
            Cylinder((x, y), crown_m, base, _u(rng, CROWN_TOP_M), CLS_VEGETATION)]


def _pillars(rng, placer: Placer, inner: float, count, height_m) -> list[Box]:
    out: list[Box] = []
    for _ in range(_n(rng, count)):
        w = _u(rng, (0.4, 0.9))
        spot = _spot(rng, placer, inner, w / 2 * 1.42)
        if spot is not None:
            placer.add(spot[0], spot[1], w / 2 * 1.42)
            out.append(Box((spot[0] - w / 2, spot[1] - w / 2, 0.0), (spot[0] + w / 2, spot[1] + w / 2,
                                                                        _u(rng, height_m)), CLS_POLE))
    return out


def _fenced_room(rng, half: float, height: float, tiles, end_x: float, end_y: float):
    """What both worlds start from: floor tiles, perimeter walls 0.2 m thick and `height` tall, start (-end_x, y)
    and goal (end_x, y) with y in [-end_y, end_y], the fence across. (prims, placer, inner half size, start,
    goal, x of the fence's face)."""
    t = 0.2
    inner = half - t
    prims: list = mixed_floor(rng, (-half, -half), (half, half), tiles)
    prims += perimeter((-half, -half), (half, half), t, height)
    placer = Placer(rng)
    start, goal = _ends(rng, inner, end_x, end_y, placer)
    xb, fence = _barrier(rng, placer, inner)
    prims.append(fence)
    return prims, placer, inner, start, goal, xb


@register_world("overhang")
def _overhang(rng: np.random.Generator) -> dict:
    """20 x 20 x 5 m: a low fence across the room with trees whose crowns reach over it; more trees with
    raised crowns, tables, gates (a beam on posts), low and tall pillars."""
    half = OVERHANG_HALF_M
    prims, placer, inner, start, goal, xb = _fenced_room(rng, half, OVERHANG_HEIGHT_M, (4, 4), 8.0, 6.0)
    for _ in range(_n(rng, BARRIER_TREES)):  # crowns over the fence, trunks 0.4-1.2 m from it
        cr, tr = _u(rng, CROWN_RADIUS_M), _u(rng, (0.12, 0.2))
        side = 1.0 if rng.random() < 0.5 else -1.0
        x = xb + 0.1 + side * (0.1 + _u(rng, (0.4, 1.2)))
        y = _u(rng, (-inner + cr, inner - cr))
        if placer.fits(x, y, tr, 0.3):
            placer.add(x, y, tr)
            prims += _tree(rng, x, y, tr, cr)
    for _ in range(_n(rng, OVERHANG_TREES)):
        cr, tr = _u(rng, CROWN_RADIUS_M), _u(rng, (0.12, 0.2))
        spot = _spot(rng, placer, inner, cr, gap=0.2)  # crowns may overhang passages, trunks keep them open
        if spot is None or not placer.fits(spot[0], spot[1], tr, FLOOR_GAP_M):
            continue
        placer.add(spot[0], spot[1], tr)
        prims += _tree(rng, spot[0], spot[1], tr, cr)
    prims += _tables(rng, placer, inner, OVERHANG_TABLES)
    for _ in range(_n(rng, OVERHANG_GATES)):
        span, depth, post = _u(rng, GATE_SPAN_M), _u(rng, GATE_DEPTH_M), 0.2
        along_x = rng.random() < 0.5
        lx, ly = (span, depth) if along_x else (depth, span)
        spot = _box_spot(rng, placer, inner, lx, ly, gap=0.3)
        if spot is None:
            continue
        x0, y0, x1, y1 = spot[0] - lx / 2, spot[1] - ly / 2, spot[0] + lx / 2, spot[1] + ly / 2
        base = _u(rng, GATE_BASE_M)
        top = base + depth
        ends = ((x0, y0, x0 + post, y1), (x1 - post, y0, x1, y1)) if along_x else \
            ((x0, y0, x1, y0 + post), (x0, y1 - post, x1, y1))
        if not all(placer.fits_box(*e, FLOOR_GAP_M) for e in ends):
            continue
        for e in ends:
            placer.add_box(*e)
            prims.append(Box((e[0], e[1], 0.0), (e[2], e[3], top), CLS_POLE))
        prims.append(Box((x0, y0, base), (x1, y1, top), CLS_FENCE))
    prims += _pillars(rng, placer, inner, OVERHANG_LOW, (0.8, 1.25))
    prims += _pillars(rng, placer, inner, OVERHANG_TALL, (2.5, 4.0))
    return {"bounds_min_m": (-half, -half, 0.0), "bounds_max_m": (half, half, OVERHANG_HEIGHT_M),
            "primitives": tuple(prims), "start_m": start, "goal_m": goal, "start_yaw_rad": heading(start, goal)}


@register_world("indoor")
def _indoor(rng: np.random.Generator) -> dict:
    """16 x 16 m under a 2.6-3.0 m ceiling: a low fence across the room, shelves to the ceiling, cabinets too
    tall to fly over, crates, tables, and ducts hanging from the ceiling (two of them across the fence)."""
    half = INDOOR_HALF_M
    ceiling = _u(rng, INDOOR_CEILING_M)
    prims, placer, inner, start, goal, xb = _fenced_room(rng, half, ceiling, (2, 2), 6.5, 5.0)
    for _ in range(_n(rng, INDOOR_SHELVES)):
        lx, ly = _u(rng, (2.0, 4.0)), _u(rng, (0.4, 0.6))
        if rng.random() < 0.5:
            lx, ly = ly, lx
        spot = _box_spot(rng, placer, inner, lx, ly)
        if spot is not None:
            placer.add_box(spot[0] - lx / 2, spot[1] - ly / 2, spot[0] + lx / 2, spot[1] + ly / 2)
            prims.append(Box((spot[0] - lx / 2, spot[1] - ly / 2, 0.0), (spot[0] + lx / 2, spot[1] + ly / 2,
                                                                          ceiling), CLS_BUILDING))
    for count, height in ((INDOOR_CABINETS, CABINET_HEIGHT_M), (INDOOR_CRATES, CRATE_HEIGHT_M)):
        for _ in range(_n(rng, count)):
            lx, ly = _u(rng, (0.6, 1.0)), _u(rng, (0.6, 1.0))
            spot = _box_spot(rng, placer, inner, lx, ly)
            if spot is not None:
                placer.add_box(spot[0] - lx / 2, spot[1] - ly / 2, spot[0] + lx / 2, spot[1] + ly / 2)
                prims.append(Box((spot[0] - lx / 2, spot[1] - ly / 2, 0.0),
                                 (spot[0] + lx / 2, spot[1] + ly / 2, _u(rng, height)), CLS_BUILDING))
    prims += _tables(rng, placer, inner, INDOOR_TABLES)
    for k in range(_n(rng, INDOOR_DUCTS)):  # overhead: they do not take floor space; the first ones cross the fence
        w, ln = _u(rng, DUCT_WIDTH_M), _u(rng, DUCT_LENGTH_M)
        lx, ly = (ln, w) if (k < 2 or rng.random() < 0.5) else (w, ln)
        x = xb + 0.1 if k < 2 else _u(rng, (-inner + lx / 2, inner - lx / 2))
        y = _u(rng, (-inner + ly / 2, inner - ly / 2))
        prims.append(Box((x - lx / 2, y - ly / 2, _u(rng, DUCT_BASE_M)), (x + lx / 2, y + ly / 2, ceiling),
                         CLS_BUILDING))
    return {"bounds_min_m": (-half, -half, 0.0), "bounds_max_m": (half, half, ceiling),
            "primitives": tuple(prims), "start_m": start, "goal_m": goal, "start_yaw_rad": heading(start, goal)}
