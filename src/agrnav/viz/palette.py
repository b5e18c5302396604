"""Colours shared by the figures and the 3D view: one per learning class, one per locomotion mode.

Classes are the 20 SemanticKITTI learning classes of docs/CONTRACTS.md ("Conventions"); the colours
are this project's own choice (similar classes in similar hues: floors greys and browns, vehicles
blues, structure oranges, vegetation greens). Importing this module needs numpy only.
"""

from __future__ import annotations

import numpy as np

#: RGB (uint8) of each learning class 0..19; index 255 (a predicted voxel without semantics) is
#: `NO_CLASS_RGB`.
CLASS_RGB = np.array([
    (0, 0, 0),        # 0 empty
    (40, 90, 200),    # 1 car
    (90, 60, 200),    # 2 bicycle
    (120, 40, 170),   # 3 motorcycle
    (30, 60, 140),    # 4 truck
    (70, 140, 230),   # 5 other-vehicle
    (220, 40, 60),    # 6 person
    (200, 60, 140),   # 7 bicyclist
    (150, 30, 90),    # 8 motorcyclist
    (110, 110, 120),  # 9 road
    (170, 130, 170),  # 10 parking
    (190, 170, 150),  # 11 sidewalk
    (120, 80, 60),    # 12 other-ground
    (230, 140, 40),   # 13 building
    (200, 190, 60),   # 14 fence
    (40, 160, 60),    # 15 vegetation
    (120, 80, 30),    # 16 trunk
    (150, 170, 90),   # 17 terrain
    (240, 220, 120),  # 18 pole
    (240, 60, 20),    # 19 traffic-sign
], dtype=np.uint8)
NO_CLASS_RGB = np.array((200, 80, 200), dtype=np.uint8)

#: Locomotion modes as agrnav.sim.energy.Mode numbers them (0 ground, 1 hover, 2 fly), the colours
#: of agrnav.viz.bench_plots: driving green, airborne (hover or fly) orange.
GROUND_RGB = np.array((27, 158, 119), dtype=np.uint8)
AIR_RGB = np.array((217, 95, 2), dtype=np.uint8)


def class_rgb(classes) -> np.ndarray:
    """uint8 [N, 3] colours of class values (0..19; anything else, 255 included, gets NO_CLASS_RGB)."""
    c = np.asarray(classes).reshape(-1).astype(np.int64)
    out = np.empty((c.size, 3), dtype=np.uint8)
    ok = (c >= 0) & (c < len(CLASS_RGB))
    out[ok] = CLASS_RGB[c[ok]]
    out[~ok] = NO_CLASS_RGB
    return out


def mode_rgb(modes) -> np.ndarray:
    """uint8 [N, 3]: GROUND_RGB for mode 0, AIR_RGB for the airborne modes."""
    m = np.asarray(modes).reshape(-1)
    return np.where((m == 0)[:, None], GROUND_RGB[None], AIR_RGB[None]).astype(np.uint8)


def distance_rgba(d_m, max_m: float, alpha: int = 170) -> np.ndarray:
    """uint8 [..., 4] colours of signed distances: inside an obstacle (d <= 0) dark red, then red to
    yellow to blue as d grows to `max_m` (the ESDF's cap), fading to 15 % of `alpha` there."""
    d = np.asarray(d_m, dtype=np.float32)
    s = np.clip(d / np.float32(max_m), 0.0, 1.0)
    anchors = np.array([0.0, 0.35, 0.7, 1.0])
    rgb = np.array([(200, 30, 30), (250, 140, 30), (250, 230, 90), (60, 110, 220)], dtype=np.float32)
    out = np.empty((*d.shape, 4), dtype=np.uint8)
    for ch in range(3):
        out[..., ch] = np.interp(s, anchors, rgb[:, ch]).astype(np.uint8)
    out[..., 3] = (alpha * (1.0 - 0.85 * s)).astype(np.uint8)
    inside = d <= 0
    out[inside] = (110, 0, 0, alpha)
    return out
