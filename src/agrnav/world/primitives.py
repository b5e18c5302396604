"""Ground-truth primitives of the simulated worlds, each carrying a SemanticKITTI learning class.

AGRNav (Wang et al., 2024) evaluates in a 20 x 20 x 5 m room of square pillars and a low wall
(the parent planners' world, docs/facts.md section 4) and trains SCONet on SemanticKITTI; labelling our
primitives with the 20 SemanticKITTI learning classes (docs/CONTRACTS.md, "Conventions") lets one model and one
metric serve both. Three shapes suffice for those scenes:

* `Box`: an axis-aligned box (walls, pillars, cars, fences, building blocks).
* `Cylinder`: a vertical cylinder (poles, tree trunks, round canopies and bushes).
* `GroundPatch`: a floor slab occupying z in [-GROUND_THICKNESS_M, 0] (road, sidewalk, terrain).

Every primitive is a closed solid; "interior" below means the open set, which is what the
voxeliser's overlap test uses so that touching faces do not occupy a neighbouring voxel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agrnav.errors import BadArgumentError

#: Thickness of floor slabs. At least one perception voxel (0.2 m) so that the window's layer 0,
#: z in [-voxel_m, 0), is occupied by the floor for any voxel size up to this value.
GROUND_THICKNESS_M = 0.2

#: SemanticKITTI learning classes used by the generators (docs/facts.md section 3).
CLS_EMPTY = 0
CLS_CAR = 1
CLS_OTHER_VEHICLE = 5
CLS_ROAD = 9
CLS_SIDEWALK = 11
CLS_BUILDING = 13
CLS_FENCE = 14
CLS_VEGETATION = 15
CLS_TRUNK = 16
CLS_TERRAIN = 17
CLS_POLE = 18

FLOOR_CLASSES = (CLS_ROAD, CLS_SIDEWALK, CLS_TERRAIN)


def _vec(value, n: int, what: str) -> tuple[float, ...]:
    if isinstance(value, tuple) and len(value) == n and all(type(v) is float and math.isfinite(v) for v in value):
        return value  # the common case, already checked (primitives are built by the thousand)
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise BadArgumentError(f"{what}: expected {n} finite numbers, found {value!r}") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise BadArgumentError(f"{what}: expected {n} finite numbers, found {value!r}")
    return tuple(float(v) for v in a)


def _class(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) <= 19:
        raise BadArgumentError(f"{what}: expected a SemanticKITTI learning class 0..19, found {value!r}")
    return int(value)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box [min_m, max_m] (metres, world frame) of learning class `cls`."""

    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]
    cls: int

    def __post_init__(self) -> None:
        lo = _vec(self.min_m, 3, "Box.min_m")
        hi = _vec(self.max_m, 3, "Box.max_m")
        if any(h <= low for low, h in zip(lo, hi)):
            raise BadArgumentError(f"Box: expected max_m > min_m on every axis, found min_m={lo}, max_m={hi}")
        object.__setattr__(self, "min_m", lo)
        object.__setattr__(self, "max_m", hi)
        object.__setattr__(self, "cls", _class(self.cls, "Box.cls"))

    @property
    def height_m(self) -> float:
        return self.max_m[2] - self.min_m[2]


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder of axis `center_xy_m`, radius `radius_m`, spanning z in [z_min_m, z_max_m]."""

    center_xy_m: tuple[float, float]
    radius_m: float
    z_min_m: float
    z_max_m: float
    cls: int

    def __post_init__(self) -> None:
        c = _vec(self.center_xy_m, 2, "Cylinder.center_xy_m")
        r, z0, z1 = (_vec(v, 1, f"Cylinder.{n}")[0] for v, n in
                     ((self.radius_m, "radius_m"), (self.z_min_m, "z_min_m"), (self.z_max_m, "z_max_m")))
        if not r > 0:
            raise BadArgumentError(f"Cylinder.radius_m: expected > 0, found {r}")
        if not z1 > z0:
            raise BadArgumentError(f"Cylinder: expected z_max_m > z_min_m, found z_min_m={z0}, z_max_m={z1}")
        object.__setattr__(self, "center_xy_m", c)
        object.__setattr__(self, "radius_m", r)
        object.__setattr__(self, "z_min_m", z0)
        object.__setattr__(self, "z_max_m", z1)
        object.__setattr__(self, "cls", _class(self.cls, "Cylinder.cls"))

    @property
    def height_m(self) -> float:
        return self.z_max_m - self.z_min_m


@dataclass(frozen=True)
class GroundPatch:
    """Floor slab over the rectangle [min_xy_m, max_xy_m], z in [-GROUND_THICKNESS_M, 0]."""

    min_xy_m: tuple[float, float]
    max_xy_m: tuple[float, float]
    cls: int

    def __post_init__(self) -> None:
        lo = _vec(self.min_xy_m, 2, "GroundPatch.min_xy_m")
        hi = _vec(self.max_xy_m, 2, "GroundPatch.max_xy_m")
        if any(h <= low for low, h in zip(lo, hi)):
            raise BadArgumentError(
                f"GroundPatch: expected max_xy_m > min_xy_m on both axes, found min_xy_m={lo}, max_xy_m={hi}")
        object.__setattr__(self, "min_xy_m", lo)
        object.__setattr__(self, "max_xy_m", hi)
        object.__setattr__(self, "cls", _class(self.cls, "GroundPatch.cls"))

    def as_box(self) -> Box:
        """The slab as a box (ray casting and voxelising treat it as one)."""
        return Box((*self.min_xy_m, -GROUND_THICKNESS_M), (*self.max_xy_m, 0.0), self.cls)


Primitive = Box | Cylinder | GroundPatch


def pack_boxes(boxes) -> tuple[np.ndarray, np.ndarray]:
    """float64 [B, 6] (min xyz, max xyz) and uint8 [B] classes of a sequence of Boxes."""
    arr = np.array([(*b.min_m, *b.max_m) for b in boxes], dtype=np.float64).reshape(-1, 6)
    cls = np.array([b.cls for b in boxes], dtype=np.uint8)
    return arr, cls


def pack_cylinders(cyls) -> tuple[np.ndarray, np.ndarray]:
    """float64 [C, 5] (cx, cy, r, z_min, z_max) and uint8 [C] classes of a sequence of Cylinders."""
    arr = np.array([(*c.center_xy_m, c.radius_m, c.z_min_m, c.z_max_m) for c in cyls],
                   dtype=np.float64).reshape(-1, 5)
    cls = np.array([c.cls for c in cyls], dtype=np.uint8)
    return arr, cls


def footprint_radius_m(p: Primitive) -> float:
    """Radius of the smallest vertical circle around the primitive's footprint (for spacing checks)."""
    if isinstance(p, Cylinder):
        return p.radius_m
    lo, hi = (p.min_m, p.max_m) if isinstance(p, Box) else (p.min_xy_m, p.max_xy_m)
    return 0.5 * math.hypot(hi[0] - lo[0], hi[1] - lo[1])
