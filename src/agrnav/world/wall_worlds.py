"""The benchmark's earlier layouts, draw for draw: `square_room_wall` (a full-width 1 m wall that
forces every method to fly) and `corridor_wall` (rows that leave a passage or span the width).
See `agrnav.world.generators` for what each draws.
"""

from __future__ import annotations

import math

import numpy as np

from agrnav.world.layout import (
    TALL_OBSTACLE_M,
    Placer,
    _low_height,
    _tall_height,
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
    Cylinder,
)


# ----- square room ---------------------------------------------------------------------------
@register_world("square_room_wall")
def _square_room_wall(rng: np.random.Generator) -> dict:
    """20 x 20 x 5 m; pillars low and tall, cars, a 1 m wall across the room (no gap), occluder pairs."""
    half, height, wall_t = 10.0, 5.0, 0.2
    prims: list = mixed_floor(rng, (-half, -half), (half, half), (4, 4))
    prims += perimeter((-half, -half), (half, half), wall_t, height)
    start = (-8.0, float(rng.uniform(-2, 2)), 0.0)
    goal = (8.0, float(rng.uniform(-2, 2)), 0.0)
    x_wall = float(rng.uniform(-1.5, 1.5))
    # The wall spans the room from wall to wall: a ground robot cannot pass, so it must take off.
    prims.append(Box((x_wall - 0.1, -half + wall_t, 0), (x_wall + 0.1, half - wall_t, 1.0), CLS_BUILDING))
    placer = Placer(rng)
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
            prims.append(square_pillar(fx, fy, w_front, h_front))
            prims.append(square_pillar(bx, by, w_back, h_back))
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
            prims.append(square_pillar(x, y, w, h))
        elif kind[i] == 1:
            prims.append(Cylinder((x, y), r, 0.0, h, CLS_POLE))
        else:
            prims.append(Box((x - lx / 2, y - ly / 2, 0), (x + lx / 2, y + ly / 2, h), int(vehicle_cls[i])))
        placer.add(x, y, r)
        placed += 1
    return {"bounds_min_m": (-half, -half, 0.0), "bounds_max_m": (half, half, height), "primitives": tuple(prims),
            "start_m": start, "goal_m": goal, "start_yaw_rad": heading(start, goal),
            "hidden_indices": hidden_from(prims, start)}


# ----- corridor ------------------------------------------------------------------------------
@register_world("corridor_wall")
def _corridor_wall(rng: np.random.Generator) -> dict:
    """3 x 30 x 5 m along y; rows of obstacles that leave a passage (tall) or span it (low)."""
    hx, hy, height, wall_t = 1.5, 15.0, 5.0, 0.2
    prims: list = mixed_floor(rng, (-hx, -hy), (hx, hy), (1, 10))
    prims += perimeter((-hx, -hy), (hx, hy), wall_t, height)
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
            "start_m": start, "goal_m": goal, "start_yaw_rad": heading(start, goal),
            "hidden_indices": hidden_from(prims, start)}
