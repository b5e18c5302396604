"""Probabilistic occupancy grid fused from depth points by log-odds ray casting.

The map of the parent planners (Fast-Planner's SDF map, kept by TABV and AGRNav; docs/facts.md
section 4) with the occupancy update of Thrun, Burgard and Fox, "Probabilistic Robotics" (2005),
section 9.2, eq. 9.7: every voxel holds the log-odds l = log(p / (1 - p)); a frame adds
log(p_hit / (1 - p_hit)) to voxels that hold a measured point (hits) and log(p_miss / (1 - p_miss))
to voxels a ray passes through on its way there (misses, found with the Amanatides-Woo traversal
of `agrnav.traversal`); l is clamped to [logit(p_min), logit(p_max)] so the map stays able
to change its mind, and a voxel is occupied above logit(p_occupied).

Rules of one `integrate` call (the numbers are the parents' defaults, docs/facts.md, "Map"):
- each voxel changes at most once per frame; a voxel that is both hit and missed is a hit;
- a voxel never observed starts at the prior logit(p_prior) = logit(p_min), as in the parents, so
  a new voxel needs ceil((logit(0.80) - logit(0.12)) / logit(0.65)) = 6 hit frames to become
  occupied and a saturated one 2 miss frames to clear; `known` keeps observed and unknown apart;
- ground points (z <= ground_max_z_m) are not ray-cast: they only record their semantic class in
  `ground_class`, so the floor never becomes an obstacle;
- points nearer than min_range_m are dropped; points beyond max_range_m or outside the local update
  box around the sensor give misses along the ray cut at that range or box, and no hit;
- points outside the map give misses along the part of the ray inside it (never an index wrap);
- rays are cast once per end voxel (the first point that lands there), like the parents' ray-end
  cache: a 640 x 480 frame has many points per voxel;
- NaN/Inf points are dropped, counted, and warned about once per map.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numba
import numpy as np

from agrnav.errors import BadArgumentError, BadConfigError, is_real
from agrnav.grid import GridSpec
from agrnav.mapping.inflation import inflate
from agrnav.traversal import walk


def logit(p: float) -> float:
    """log(p / (1 - p)): a probability as log-odds."""
    return math.log(p / (1.0 - p))


@dataclass(frozen=True)
class OccupancyConfig:
    """Log-odds fusion parameters (docs/facts.md section 4 defaults) and the unknown-space policy."""

    p_hit: float = field(default=0.65, metadata={"help": "probability that a voxel holding a point is occupied"})
    p_miss: float = field(default=0.35, metadata={"help": "probability that a voxel a ray passes is occupied"})
    p_min: float = field(default=0.12, metadata={"help": "lower clamp of the occupancy probability"})
    p_max: float = field(default=0.90, metadata={"help": "upper clamp of the occupancy probability"})
    p_occupied: float = field(default=0.80, metadata={"help": "a voxel is occupied above this probability"})
    p_prior: float | None = field(
        default=None,
        metadata={"help": "probability of a never-observed voxel, below p_occupied; None = p_min (the parents)"})
    min_range_m: float = field(default=0.2, metadata={"help": "points nearer the sensor are dropped (m)"})
    max_range_m: float = field(
        default=5.0, metadata={"help": "rays are cut at this range, farther points give no hit (m)"})
    local_update_half_m: tuple[float, float, float] = field(
        default=(5.5, 5.5, 4.5),
        metadata={"help": "half sizes (m) of the box around the sensor that one frame may update; rays are cut at it"})
    ground_max_z_m: float = field(
        default=0.1, metadata={"help": "points at or below this height are ground: not ray-cast, class recorded"})
    inflation_m: float | None = field(
        default=None, metadata={"help": "obstacle inflation radius for planning (m); None = one voxel"})
    unknown_is_free: bool = field(
        default=True, metadata={"help": "planning policy for never-observed voxels: free (True) or blocked (False)"})

    def __post_init__(self) -> None:
        def prob(name: str) -> float:
            v = getattr(self, name)
            if isinstance(v, bool) or not is_real(v) or not (0.0 < v < 1.0):
                raise BadConfigError(f"OccupancyConfig.{name}: expected a probability in (0, 1), found {v!r}")
            return float(v)

        ph, pm, lo, hi, po = (prob(n) for n in ("p_hit", "p_miss", "p_min", "p_max", "p_occupied"))
        if not ph > 0.5:
            raise BadConfigError(f"OccupancyConfig.p_hit: expected > 0.5 (a hit is evidence for occupied), found {ph}")
        if not pm < 0.5:
            raise BadConfigError(f"OccupancyConfig.p_miss: expected < 0.5 (a miss is evidence for free), found {pm}")
        if not lo < po < hi:
            raise BadConfigError(
                f"OccupancyConfig: expected p_min < p_occupied < p_max, found {lo}, {po}, {hi}")
        if self.p_prior is not None:
            pp = prob("p_prior")
            # Below the threshold: a never-observed voxel must not read as occupied.
            if not lo <= pp < po:
                raise BadConfigError(f"OccupancyConfig.p_prior: expected within [p_min, p_occupied) = "
                                     f"[{lo}, {po}), found {pp}")
        r0, r1 = self.min_range_m, self.max_range_m
        if not (is_real(r0) and is_real(r1) and math.isfinite(r1)
                and 0 <= r0 < r1):
            raise BadConfigError(
                f"OccupancyConfig: expected 0 <= min_range_m < max_range_m < inf, found {r0!r}, {r1!r}")
        h = self.local_update_half_m
        if len(h) != 3 or not all(is_real(v) and math.isfinite(v) and v > 0 for v in h):
            raise BadConfigError(f"OccupancyConfig.local_update_half_m: expected 3 finite numbers > 0, found {h!r}")
        if not (isinstance(self.ground_max_z_m, (int, float)) and math.isfinite(self.ground_max_z_m)):
            raise BadConfigError(f"OccupancyConfig.ground_max_z_m: expected a finite number, found "
                                 f"{self.ground_max_z_m!r}")
        if self.inflation_m is not None and not (isinstance(self.inflation_m, (int, float))
                                                 and math.isfinite(self.inflation_m) and self.inflation_m >= 0):
            raise BadConfigError(f"OccupancyConfig.inflation_m: expected a finite number >= 0 or None, found "
                                 f"{self.inflation_m!r}")
        if not isinstance(self.unknown_is_free, bool):
            raise BadConfigError(f"OccupancyConfig.unknown_is_free: expected bool, found {self.unknown_is_free!r}")

    # Log-odds forms, derived once from the probabilities.
    @property
    def l_hit(self) -> float:
        return logit(self.p_hit)

    @property
    def l_miss(self) -> float:
        return logit(self.p_miss)

    @property
    def l_min(self) -> float:
        return logit(self.p_min)

    @property
    def l_max(self) -> float:
        return logit(self.p_max)

    @property
    def l_occupied(self) -> float:
        return logit(self.p_occupied)

    @property
    def l_prior(self) -> float:
        return logit(self.p_min if self.p_prior is None else self.p_prior)


@dataclass(frozen=True)
class IntegrateReport:
    """What one `integrate` call did with its points. Boxes are ijk, hi exclusive; lo == hi when empty."""

    n_points: int
    n_nan_dropped: int
    n_too_near: int
    n_ground: int
    n_clipped_range: int
    n_out_of_bounds: int
    n_rays_cast: int
    n_hit_voxels: int
    n_miss_voxels: int
    box_lo: tuple[int, int, int]
    box_hi: tuple[int, int, int]

    @property
    def box_empty(self) -> bool:
        return any(h <= lo for lo, h in zip(self.box_lo, self.box_hi))


# counters written by the kernel
_C_NAN, _C_NEAR, _C_GROUND, _C_FAR, _C_OOB, _C_RAYS = range(6)


@numba.njit(cache=True)
def _integrate_kernel(pts, cls, has_cls, o, org, voxel_m, nx, ny, nz, min_r, max_r, half, ground_z,
                      hit, miss, ray_stamp, stamp, ground_class, counts, bbox):
    """One frame: mark hit and miss voxels (uint8 flat scratch), record ground classes, count.

    bbox (int64 [6]) receives the min and max (inclusive) voxel index of everything marked.
    """
    qo = np.empty(3)
    for a in range(3):
        qo[a] = (o[a] - org[a]) / voxel_m
    oi = min(max(int(math.floor(qo[0])), 0), nx - 1)
    oj = min(max(int(math.floor(qo[1])), 0), ny - 1)
    ok = min(max(int(math.floor(qo[2])), 0), nz - 1)
    for n in range(pts.shape[0]):
        x = pts[n, 0]
        y = pts[n, 1]
        z = pts[n, 2]
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            counts[_C_NAN] += 1
            continue
        dx = x - o[0]
        dy = y - o[1]
        dz = z - o[2]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r < min_r:
            counts[_C_NEAR] += 1
            continue
        if z <= ground_z:
            counts[_C_GROUND] += 1
            if has_cls and r <= max_r:
                gi = int(math.floor((x - org[0]) / voxel_m))
                gj = int(math.floor((y - org[1]) / voxel_m))
                if 0 <= gi < nx and 0 <= gj < ny:
                    ground_class[gi, gj] = cls[n]
            continue
        # Cut the ray at max range and at the local update box; a cut ray has no hit.
        t = 1.0
        if r > max_r:
            t = max_r / r
        if abs(dx) > half[0]:
            t = min(t, half[0] / abs(dx))
        if abs(dy) > half[1]:
            t = min(t, half[1] / abs(dy))
        if abs(dz) > half[2]:
            t = min(t, half[2] / abs(dz))
        is_hit = t == 1.0
        if not is_hit:
            counts[_C_FAR] += 1
            x = o[0] + dx * t
            y = o[1] + dy * t
            z = o[2] + dz * t
        ei = int(math.floor((x - org[0]) / voxel_m))
        ej = int(math.floor((y - org[1]) / voxel_m))
        ek = int(math.floor((z - org[2]) / voxel_m))
        inside = 0 <= ei < nx and 0 <= ej < ny and 0 <= ek < nz
        if is_hit and not inside:
            counts[_C_OOB] += 1
            is_hit = False
        ci = min(max(ei, 0), nx - 1)
        cj = min(max(ej, 0), ny - 1)
        ck = min(max(ek, 0), nz - 1)
        if is_hit:
            hit[(ei * ny + ej) * nz + ek] = 1
        # One ray per (clamped) end voxel and frame.
        key = (ci * ny + cj) * nz + ck
        if ray_stamp[key] == stamp:
            if is_hit:
                bbox[0] = min(bbox[0], ei)
                bbox[1] = min(bbox[1], ej)
                bbox[2] = min(bbox[2], ek)
                bbox[3] = max(bbox[3], ei)
                bbox[4] = max(bbox[4], ej)
                bbox[5] = max(bbox[5], ek)
            continue
        ray_stamp[key] = stamp
        counts[_C_RAYS] += 1
        walk(o[0], o[1], o[2], x, y, z, org, voxel_m, nx, ny, nz, miss, 0, 2)
        # The ray's voxels lie in the box spanned by its clamped end voxels.
        bbox[0] = min(bbox[0], min(oi, ci))
        bbox[1] = min(bbox[1], min(oj, cj))
        bbox[2] = min(bbox[2], min(ok, ck))
        bbox[3] = max(bbox[3], max(oi, ci))
        bbox[4] = max(bbox[4], max(oj, cj))
        bbox[5] = max(bbox[5], max(ok, ck))


def _as_cloud(points_m) -> np.ndarray:
    p = np.asarray(points_m)
    if p.ndim != 2 or p.shape[1] not in (3, 4):
        raise BadArgumentError(
            f"points_m: expected shape [N, 3] (x, y, z) or [N, 4] (x, y, z, intensity), found {p.shape}")
    if not (np.issubdtype(p.dtype, np.floating) or np.issubdtype(p.dtype, np.integer)):
        raise BadArgumentError(f"points_m: expected a numeric array, found dtype {p.dtype}")
    return p


#: Points converted to float64 at a time: bounds the extra memory of a huge cloud (docs/bad_inputs.md row 7).
CHUNK_POINTS = 1 << 20


class OccupancyMap:
    """A log-odds occupancy grid on `grid`, updated one depth frame at a time."""

    def __init__(self, grid: GridSpec, cfg: OccupancyConfig | None = None) -> None:
        if not isinstance(grid, GridSpec):
            raise BadArgumentError(f"grid: expected a GridSpec, found {type(grid).__name__}")
        cfg = OccupancyConfig() if cfg is None else cfg
        if not isinstance(cfg, OccupancyConfig):
            raise BadArgumentError(f"cfg: expected an OccupancyConfig, found {type(cfg).__name__}")
        self.grid = grid
        self.cfg = cfg
        n = grid.num_voxels
        self._log_odds = np.full(grid.shape, cfg.l_prior, dtype=np.float32)
        self._known = np.zeros(grid.shape, dtype=bool)
        self._ground_class = np.full(grid.shape[:2], 255, dtype=np.uint8)
        # Frame-scratch and stamps, kept between frames so no frame pays for clearing the whole map.
        self._hit = np.zeros(n, dtype=np.uint8)
        self._miss = np.zeros(n, dtype=np.uint8)
        self._ray_stamp = np.zeros(n, dtype=np.int32)
        self._free_stamp = np.zeros(grid.shape, dtype=np.int32)
        self._frame = 0
        self._warned_nan = False

    # ----- fusion ------------------------------------------------------------------------
    def integrate(self, points_m, origin_m, classes=None) -> IntegrateReport:
        """Fuse one depth frame: points [N, 3] or [N, 4] (first 3 columns used) seen from origin_m [3].

        `classes` (optional, [N] integers 0..255) labels the points; ground points write theirs into
        `ground_class`. Inputs are never modified.
        """
        pts = _as_cloud(points_m)
        o = np.asarray(origin_m)
        if o.shape != (3,) or not np.issubdtype(o.dtype, np.number):
            raise BadArgumentError(f"origin_m: expected 3 numbers, found {origin_m!r}")
        o = o.astype(np.float64)
        if not np.all(np.isfinite(o)):
            raise BadArgumentError(f"origin_m: expected finite coordinates, found {o.tolist()}")
        if classes is None:
            cls = np.zeros(0, dtype=np.uint8)
        else:
            c = np.asarray(classes)
            if c.shape != (pts.shape[0],) or not np.issubdtype(c.dtype, np.integer):
                raise BadArgumentError(
                    f"classes: expected integers of shape ({pts.shape[0]},), found shape {c.shape} dtype {c.dtype}")
            if c.size and (c.min() < 0 or c.max() > 255):
                raise BadArgumentError(f"classes: expected values in 0..255, found {c.min()}..{c.max()}")
            cls = np.ascontiguousarray(c, dtype=np.uint8)
        n_pts = int(pts.shape[0])
        empty = (0, 0, 0)
        if n_pts == 0:
            return IntegrateReport(0, 0, 0, 0, 0, 0, 0, 0, 0, empty, empty)

        cfg = self.cfg
        self._frame += 1
        counts = np.zeros(6, dtype=np.int64)
        big = np.iinfo(np.int64).max
        bbox = np.array([big, big, big, -1, -1, -1], dtype=np.int64)
        nx, ny, nz = self.grid.shape
        half = np.asarray(cfg.local_update_half_m, dtype=np.float64)
        for start in range(0, n_pts, CHUNK_POINTS):
            stop = min(start + CHUNK_POINTS, n_pts)
            chunk = np.ascontiguousarray(pts[start:stop, :3], dtype=np.float64)
            _integrate_kernel(chunk, cls[start:stop] if classes is not None else cls, classes is not None, o,
                              self.grid.origin, self.grid.voxel_m, nx, ny, nz, float(cfg.min_range_m),
                              float(cfg.max_range_m), half, float(cfg.ground_max_z_m), self._hit, self._miss,
                              self._ray_stamp, np.int32(self._frame), self._ground_class, counts, bbox)
        if counts[_C_NAN] and not self._warned_nan:
            self._warned_nan = True
            warnings.warn(f"points_m: dropped {int(counts[_C_NAN])} of {n_pts} points with NaN or Inf "
                          f"coordinates (warned once per map)", RuntimeWarning, stacklevel=2)
        n_hit = n_miss = 0
        if bbox[3] >= 0:
            lo = bbox[:3]
            hi = bbox[3:] + 1
            region = tuple(slice(a, b) for a, b in zip(lo, hi))
            hit = self._hit.reshape(self.grid.shape)[region]
            miss = self._miss.reshape(self.grid.shape)[region]
            h = hit.view(bool)
            m = miss.view(bool) & ~h  # a hit wins over a miss within one frame
            lod = self._log_odds[region]
            lod[h] = np.minimum(lod[h] + np.float32(cfg.l_hit), np.float32(cfg.l_max))
            lod[m] = np.maximum(lod[m] + np.float32(cfg.l_miss), np.float32(cfg.l_min))
            self._known[region] |= h | m
            self._free_stamp[region][m] = self._frame
            n_hit = int(np.count_nonzero(h))
            n_miss = int(np.count_nonzero(m))
            hit[...] = 0
            miss[...] = 0
            box_lo = tuple(int(v) for v in lo)
            box_hi = tuple(int(v) for v in hi)
        else:
            box_lo = box_hi = empty
        return IntegrateReport(
            n_points=n_pts, n_nan_dropped=int(counts[_C_NAN]), n_too_near=int(counts[_C_NEAR]),
            n_ground=int(counts[_C_GROUND]), n_clipped_range=int(counts[_C_FAR]),
            n_out_of_bounds=int(counts[_C_OOB]), n_rays_cast=int(counts[_C_RAYS]),
            n_hit_voxels=n_hit, n_miss_voxels=n_miss, box_lo=box_lo, box_hi=box_hi)

    # ----- views -------------------------------------------------------------------------
    @property
    def log_odds(self) -> np.ndarray:
        """float32 [X, Y, Z] log-odds (read-only view); never-observed voxels hold the prior."""
        v = self._log_odds.view()
        v.flags.writeable = False
        return v

    @property
    def ground_class(self) -> np.ndarray:
        """uint8 [X, Y] class of the latest ground point seen in each column; 255 = unknown (read-only)."""
        v = self._ground_class.view()
        v.flags.writeable = False
        return v

    @property
    def free_stamp(self) -> np.ndarray:
        """int32 [X, Y, Z]: the frame in which each voxel was last observed free (0 = never; read-only)."""
        v = self._free_stamp.view()
        v.flags.writeable = False
        return v

    @property
    def frame_count(self) -> int:
        """How many non-empty frames were integrated."""
        return self._frame

    def occupied(self) -> np.ndarray:
        """bool [X, Y, Z]: observed and above the occupancy threshold."""
        return self._known & (self._log_odds > np.float32(self.cfg.l_occupied))

    def known(self) -> np.ndarray:
        """bool [X, Y, Z]: observed (hit or missed) at least once."""
        return self._known.copy()

    def free_observed(self) -> np.ndarray:
        """bool [X, Y, Z]: observed and not occupied."""
        return self._known & ~(self._log_odds > np.float32(self.cfg.l_occupied))

    def free_observed_last_frame(self) -> np.ndarray:
        """bool [X, Y, Z]: missed (not hit) by the latest frame and not occupied now."""
        if self._frame == 0:
            return np.zeros(self.grid.shape, dtype=bool)
        return (self._free_stamp == self._frame) & ~(self._log_odds > np.float32(self.cfg.l_occupied))

    def blocked(self) -> np.ndarray:
        """bool [X, Y, Z] for planning: occupied, plus unknown voxels unless cfg.unknown_is_free."""
        occ = self.occupied()
        if not self.cfg.unknown_is_free:
            occ |= ~self._known
        return occ

    def inflation_radius_m(self) -> float:
        return self.grid.voxel_m if self.cfg.inflation_m is None else float(self.cfg.inflation_m)

    def inflated(self, radius_m: float | None = None, rise_m: float = 0.0, walls: bool = False) -> np.ndarray:
        """`blocked()` grown by the inflation rule (agrnav.mapping.inflation): a ball of radius_m
        (centre-to-centre; default cfg.inflation_m or one voxel), lifted by the body's `rise_m`, with
        the map's sides and top as obstacles when `walls`."""
        r = self.inflation_radius_m() if radius_m is None else radius_m
        if isinstance(r, bool) or not isinstance(r, (int, float, np.floating, np.integer)) \
                or not math.isfinite(r) or r < 0:
            raise BadArgumentError(f"radius_m: expected a finite number >= 0, found {radius_m!r}")
        return inflate(self.blocked(), self.grid.voxel_m, float(r), rise_m, walls)
