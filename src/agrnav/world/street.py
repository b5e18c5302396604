"""`street`: an outdoor-like scene for synthetic SCONet training data. See
`agrnav.world.generators` for what it draws.
"""

from __future__ import annotations

import numpy as np

from agrnav.world.layout import Placer, heading, register_world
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
    Box,
    Cylinder,
    GroundPatch,
)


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
    placer = Placer(rng)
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
            "start_m": start, "goal_m": goal, "start_yaw_rad": heading(start, goal)}
