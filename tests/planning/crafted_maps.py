"""Crafted maps shared by the planning tests: the 20 x 20 x 5 m room at 0.1 m, empty or with a wall."""

import numpy as np

from agrnav.grid import GridSpec

ROOM = GridSpec((-10.0, -10.0, 0.0), 0.1, (200, 200, 50))


def empty_room():
    return np.zeros(ROOM.shape, dtype=bool)


def wall_room(height_m=1.0, x_m=-4.0, thick_m=0.4, gap_y=None):
    """A wall across the whole room at x = x_m; optional door (y0, y1) through it."""
    occ = empty_room()
    i0 = int(round((x_m - thick_m / 2 + 10) / 0.1))
    i1 = int(round((x_m + thick_m / 2 + 10) / 0.1))
    occ[i0:i1, :, : int(round(height_m / 0.1))] = True
    if gap_y is not None:
        j0, j1 = (int(round((y + 10) / 0.1)) for y in gap_y)
        occ[i0:i1, j0:j1, :] = False
    return occ
