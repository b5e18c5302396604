"""Signed Euclidean distance field (ESDF) over a voxel grid, with trilinear distance and gradient.

The parents (Fast-Planner, TABV, AGRNav; docs/facts.md section 4) keep an exact Euclidean distance
transform of the occupancy grid, signed, and read it with trilinear interpolation for the
B-spline collision cost. The exact transform is computed in numba with the separable
lower-envelope-of-parabolas algorithm of Felzenszwalb and Huttenlocher 2012 ("Distance transforms
of sampled functions", Theory of Computing 8, section 3), exact and linear in the voxels: once with
the occupied voxels as sites (distance outside) and once with the free ones (distance inside).
scipy's `distance_transform_edt` (Maurer et al. 2003) gives the same numbers (the tests compare
both and a brute force) but is several times slower than the local update budget allows.

Zero level (the one convention every function here follows):
    A free voxel's value is the distance between its centre and the nearest occupied voxel
    centre, minus half a voxel. An occupied voxel's value is minus (the distance between its
    centre and the nearest free voxel centre, minus half a voxel).
So a free voxel face-adjacent to an obstacle holds +voxel/2, the occupied voxel on the other side
holds -voxel/2, and the trilinear interpolant crosses zero exactly on the shared face: the zero
level approximates the obstacle surface, and the value approximates the distance to it. Values are
clipped to [-max_distance_m, +max_distance_m]. A grid with no occupied voxel is +max_distance_m
everywhere; a grid with no free voxel is -max_distance_m everywhere (docs/bad_inputs.md row 13). Voxels outside
the grid are neither: they are no obstacle to measure from and no free space to escape to.

Queries (`EsdfMap.query`, `trilinear`): the field is sampled at voxel centres and interpolated
trilinearly. A query outside the box of centres is clamped to it on each axis; on a clamped axis
the returned gradient component is 0 (the exact derivative of the clamped function), on the others
it is the derivative of the interpolant; at a point exactly on a cell boundary the cell above is
used, at the last centre the last cell (a one-sided derivative; docs/bad_inputs.md row 15). An axis of size 1
has no slope. The gradient is thus always finite and matches finite differences of `query` away
from cell boundaries.

The planner's numba code may read `EsdfMap.distance` (float32 [X, Y, Z], read-only) together with
`EsdfMap.grid` and call `trilinear(dist, origin, voxel_m, p)` itself.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec


def _check_max_distance(max_distance_m: float) -> float:
    try:
        m = float(max_distance_m)
    except (TypeError, ValueError):
        raise BadArgumentError(f"max_distance_m: expected a finite number > 0, found {max_distance_m!r}") from None
    if not math.isfinite(m) or m <= 0:
        raise BadArgumentError(f"max_distance_m: expected a finite number > 0, found {max_distance_m!r}")
    return m


def _check_occupied(occupied, name: str = "occupied") -> np.ndarray:
    a = np.asarray(occupied)
    if a.ndim != 3:
        raise BadArgumentError(f"{name}: expected a 3-D array [X, Y, Z], found shape {a.shape}")
    if a.size == 0:
        raise BadArgumentError(f"{name}: expected every size >= 1, found shape {a.shape}")
    if a.dtype != np.bool_:
        if not (np.issubdtype(a.dtype, np.number)):
            raise BadArgumentError(f"{name}: expected a bool or numeric array, found dtype {a.dtype}")
        if np.issubdtype(a.dtype, np.floating) and not np.all(np.isfinite(a)):
            raise BadArgumentError(f"{name}: expected finite values, found NaN or Inf")
        a = a != 0
    return a


#: "No site on this line yet" in squared voxel units; exact in float64 when q^2 (< 2^32) is added.
_FAR = 1.0e12


@numba.njit(cache=True)
def _envelope_1d(f, n, out, v, z):
    """out[q] = min_p (q - p)^2 + f[p] for q, p in 0..n-1 (Felzenszwalb-Huttenlocher, algorithm DT(f))."""
    k = 0
    v[0] = 0
    z[0] = -np.inf
    z[1] = np.inf
    for q in range(1, n):
        fq = f[q] + q * q
        p = v[k]
        s = (fq - (f[p] + p * p)) / (2.0 * (q - p))
        # z[0] = -inf stops this before k goes negative: every s is finite.
        while s <= z[k]:
            k -= 1
            p = v[k]
            s = (fq - (f[p] + p * p)) / (2.0 * (q - p))
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        p = v[k]
        out[q] = (q - p) * (q - p) + f[p]


@numba.njit(cache=True)
def _pass(d, axis, limit_sq, f, g, v, z):
    """One separable pass of the envelope along `axis` (1 or 2) of d [X, Y, Z], in place.

    Lines that are all zero or all beyond the limit do not change and are skipped: in a room most
    lines are, which is where the time of a dense transform goes.
    """
    nx, ny, nz = d.shape
    n = ny if axis == 1 else nx
    n_a = nx if axis == 1 else ny
    for a in range(n_a):
        for k in range(nz):
            all_far = True
            all_zero = True
            for q in range(n):
                val = d[a, q, k] if axis == 1 else d[q, a, k]
                f[q] = val
                if val < _FAR:
                    all_far = False
                if val != 0.0:
                    all_zero = False
            if all_far or all_zero:
                continue
            _envelope_1d(f, n, g, v, z)
            for q in range(n):
                val = g[q] if g[q] <= limit_sq else _FAR
                if axis == 1:
                    d[a, q, k] = val
                else:
                    d[q, a, k] = val


@numba.njit(cache=True)
def _sq_edt(sites, limit_vox):
    """Squared distance (voxel units) from each voxel centre to the nearest site centre.

    Exact where it is at most limit_vox**2; beyond that (and where there is no site) the value is
    >= _FAR. Pass 1 along z is a two-sweep 1-D distance; passes along y and x take the lower
    envelope of parabolas (Felzenszwalb-Huttenlocher). Values beyond the limit can never give a
    result within it, so they are set to _FAR as they appear, which makes whole lines skippable.
    """
    nx, ny, nz = sites.shape
    limit_sq = float(limit_vox) * float(limit_vox)
    d = np.empty((nx, ny, nz), dtype=np.float64)
    m = max(nx, max(ny, nz))
    f = np.empty(m)
    g = np.empty(m)
    v = np.empty(m, dtype=np.int64)
    z = np.empty(m + 1)
    for i in range(nx):
        for j in range(ny):
            last = -1
            for k in range(nz):
                if sites[i, j, k]:
                    last = k
                f[k] = (k - last) if last >= 0 else _FAR
            last = -1
            for k in range(nz - 1, -1, -1):
                if sites[i, j, k]:
                    last = k
                t = (last - k) if last >= 0 else _FAR
                r = min(f[k], t)
                d[i, j, k] = r * r if r <= limit_vox else _FAR
    _pass(d, 1, limit_sq, f, g, v, z)
    _pass(d, 0, limit_sq, f, g, v, z)
    return d


@numba.njit(cache=True)
def _combine(occ, outside_sq, inside_sq, voxel_m, cap, out):
    half = 0.5 * voxel_m
    nx, ny, nz = occ.shape
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if occ[i, j, k]:
                    d = half - math.sqrt(inside_sq[i, j, k]) * voxel_m
                else:
                    d = math.sqrt(outside_sq[i, j, k]) * voxel_m - half
                out[i, j, k] = min(max(d, -cap), cap)


def _signed_distance_raw(occ: np.ndarray, voxel_m: float, max_distance_m: float) -> np.ndarray:
    """Signed distance of a validated bool grid (no argument checks)."""
    n_occ = int(np.count_nonzero(occ))
    if n_occ == 0:
        return np.full(occ.shape, max_distance_m, dtype=np.float32)
    if n_occ == occ.size:
        return np.full(occ.shape, -max_distance_m, dtype=np.float32)
    occ = np.ascontiguousarray(occ)
    # Occupied voxels as sites: the distance from a free centre to the nearest occupied centre;
    # free voxels as sites: the other way round. Exact up to one voxel past the cap, which is all
    # that the clipped result can show.
    limit = int(min(math.ceil(max_distance_m / voxel_m + 0.5) + 1, 2 * max(occ.shape) + 2))
    outside = _sq_edt(occ, limit)
    inside = _sq_edt(~occ, limit)
    out = np.empty(occ.shape, dtype=np.float32)
    _combine(occ, outside, inside, float(voxel_m), float(max_distance_m), out)
    return out


def signed_distance(occupied, voxel_m: float, max_distance_m: float) -> np.ndarray:
    """Signed Euclidean distance (metres, float32 [X, Y, Z]) of a bool occupancy grid.

    Positive outside obstacles, negative inside, zero level on the faces between free and
    occupied voxels (see the module docstring), clipped to +-max_distance_m. Any numeric dtype is
    accepted (nonzero = occupied); the input is never modified.
    """
    occ = _check_occupied(occupied)
    try:
        v = float(voxel_m)
    except (TypeError, ValueError):
        raise BadArgumentError(f"voxel_m: expected a finite number > 0, found {voxel_m!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise BadArgumentError(f"voxel_m: expected a finite number > 0, found {voxel_m!r}")
    return _signed_distance_raw(occ, v, _check_max_distance(max_distance_m))


# ----- trilinear interpolation (numba, shared with the planner) ----------------------------------

@numba.njit(cache=True, inline="always")
def _axis(u: float, n: int):
    """Cell index, fraction and whether the coordinate was clamped, for one axis of centres."""
    if n == 1:
        return 0, 0, 0.0, True
    hi = n - 1.0
    clamped = False
    if u < 0.0:
        u = 0.0
        clamped = True
    elif u > hi:
        u = hi
        clamped = True
    i0 = int(math.floor(u))
    if i0 > n - 2:
        i0 = n - 2
    return i0, i0 + 1, u - i0, clamped


@numba.njit(cache=True)
def trilinear(dist, origin, voxel_m, p):
    """Trilinear distance and gradient of `dist` (float [X, Y, Z]) at one point `p` (float[3]).

    `origin` is the grid's min corner (float64[3]), `voxel_m` its voxel size. Returns the tuple
    (d, gx, gy, gz). Clamping and gradient rules: see the module docstring.
    """
    nx, ny, nz = dist.shape
    inv = 1.0 / voxel_m
    x0, x1, tx, cx = _axis((p[0] - origin[0]) * inv - 0.5, nx)
    y0, y1, ty, cy = _axis((p[1] - origin[1]) * inv - 0.5, ny)
    z0, z1, tz, cz = _axis((p[2] - origin[2]) * inv - 0.5, nz)
    c000 = dist[x0, y0, z0]
    c001 = dist[x0, y0, z1]
    c010 = dist[x0, y1, z0]
    c011 = dist[x0, y1, z1]
    c100 = dist[x1, y0, z0]
    c101 = dist[x1, y0, z1]
    c110 = dist[x1, y1, z0]
    c111 = dist[x1, y1, z1]
    # Interpolate along z, then y, then x; keep the partial results for the derivatives.
    c00 = c000 + (c001 - c000) * tz
    c01 = c010 + (c011 - c010) * tz
    c10 = c100 + (c101 - c100) * tz
    c11 = c110 + (c111 - c110) * tz
    c0 = c00 + (c01 - c00) * ty
    c1 = c10 + (c11 - c10) * ty
    d = c0 + (c1 - c0) * tx
    gx = 0.0
    gy = 0.0
    gz = 0.0
    if not cx:
        gx = (c1 - c0) * inv
    if not cy:
        gy = ((c01 - c00) * (1.0 - tx) + (c11 - c10) * tx) * inv
    if not cz:
        dz0 = (c001 - c000) * (1.0 - ty) + (c011 - c010) * ty
        dz1 = (c101 - c100) * (1.0 - ty) + (c111 - c110) * ty
        gz = (dz0 * (1.0 - tx) + dz1 * tx) * inv
    return d, gx, gy, gz


@numba.njit(cache=True)
def _query_many(dist, origin, voxel_m, pts, d_out, g_out):
    for n in range(pts.shape[0]):
        d, gx, gy, gz = trilinear(dist, origin, voxel_m, pts[n])
        d_out[n] = d
        g_out[n, 0] = gx
        g_out[n, 1] = gy
        g_out[n, 2] = gz


def _as_points(xyz, name: str = "xyz") -> np.ndarray:
    p = np.asarray(xyz)
    if p.ndim == 1 and p.shape == (3,):
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise BadArgumentError(f"{name}: expected shape [N, 3], found {np.shape(xyz)}")
    if not np.issubdtype(p.dtype, np.number):
        raise BadArgumentError(f"{name}: expected numbers, found dtype {p.dtype}")
    p = np.ascontiguousarray(p, dtype=np.float64)
    if not np.all(np.isfinite(p)):
        raise BadArgumentError(f"{name}: expected finite coordinates, found NaN or Inf")
    return p


class EsdfMap:
    """The signed distance field of an occupancy grid on a GridSpec, with local updates.

    `distance` (float32 [X, Y, Z], read-only) and `grid` are public so numba code can read them.
    """

    def __init__(self, grid: GridSpec, occupied, max_distance_m: float) -> None:
        if not isinstance(grid, GridSpec):
            raise BadArgumentError(f"grid: expected a GridSpec, found {type(grid).__name__}")
        self.grid = grid
        self.max_distance_m = _check_max_distance(max_distance_m)
        occ = grid.with_shape_check(_check_occupied(occupied), "occupied")
        self._occupied = np.array(occ, dtype=bool, copy=True)
        self._dist = _signed_distance_raw(self._occupied, grid.voxel_m, self.max_distance_m)
        self._dist.flags.writeable = False
        self._origin = grid.origin.astype(np.float64)

    # ----- read-only views ---------------------------------------------------------------
    @property
    def distance(self) -> np.ndarray:
        """float32 [X, Y, Z] signed distance at voxel centres (read-only)."""
        return self._dist

    @property
    def occupied(self) -> np.ndarray:
        """bool [X, Y, Z] occupancy this field was computed from (read-only view)."""
        v = self._occupied.view()
        v.flags.writeable = False
        return v

    @property
    def margin_voxels(self) -> int:
        """How far (voxels) an occupancy change can move the clipped field: ceil(max/voxel + 1/2)."""
        return int(math.ceil(self.max_distance_m / self.grid.voxel_m + 0.5))

    # ----- queries -----------------------------------------------------------------------
    def query(self, xyz) -> tuple[np.ndarray, np.ndarray]:
        """Trilinear distance (float64 [N]) and gradient (float64 [N, 3]) at points [N, 3]."""
        p = _as_points(xyz)
        d = np.empty(p.shape[0], dtype=np.float64)
        g = np.empty((p.shape[0], 3), dtype=np.float64)
        if p.shape[0]:
            _query_many(self._dist, self._origin, self.grid.voxel_m, p, d, g)
        return d, g

    def query_one(self, xyz) -> tuple[float, np.ndarray]:
        """Distance (float) and gradient (float64 [3]) at one point."""
        p = _as_points(xyz).reshape(-1, 3)
        if p.shape[0] != 1:
            raise BadArgumentError(f"xyz: expected one point [3], found shape {np.shape(xyz)}")
        d, gx, gy, gz = trilinear(self._dist, self._origin, self.grid.voxel_m, p[0])
        return float(d), np.array([gx, gy, gz])

    # ----- local update ------------------------------------------------------------------
    def update_box(self, occupied, lo_ijk, hi_ijk) -> tuple[np.ndarray, np.ndarray]:
        """Take a new occupancy grid whose changes lie in the box [lo_ijk, hi_ijk) and refresh the field.

        A change inside the box can only move the clipped field within `margin_voxels` of it, and
        the field there only depends on occupancy within another margin, so the EDT runs on the
        box grown by two margins and the result is written to the box grown by one. The whole
        field then equals a global recompute of `occupied` (tested), provided no voxel changed
        outside the box. Returns the refreshed region (lo, hi), int64 [3] each, hi exclusive.
        """
        occ = self.grid.with_shape_check(_check_occupied(occupied), "occupied")
        shape = np.asarray(self.grid.shape, dtype=np.int64)
        lo = np.asarray(lo_ijk)
        hi = np.asarray(hi_ijk)
        if lo.shape != (3,) or hi.shape != (3,) or not np.issubdtype(lo.dtype, np.integer) \
                or not np.issubdtype(hi.dtype, np.integer):
            raise BadArgumentError(f"lo_ijk, hi_ijk: expected two integer 3-vectors, found {lo_ijk!r}, {hi_ijk!r}")
        lo = np.clip(lo.astype(np.int64), 0, shape)
        hi = np.clip(hi.astype(np.int64), 0, shape)
        if np.any(hi <= lo):
            return lo, lo.copy()  # an empty box: nothing changed, nothing to refresh
        m = self.margin_voxels
        out_lo = np.maximum(lo - m, 0)
        out_hi = np.minimum(hi + m, shape)
        win_lo = np.maximum(lo - 2 * m, 0)
        win_hi = np.minimum(hi + 2 * m, shape)
        win = tuple(slice(a, b) for a, b in zip(win_lo, win_hi))
        box = tuple(slice(a, b) for a, b in zip(lo, hi))
        self._occupied[box] = occ[box]
        local = _signed_distance_raw(self._occupied[win], self.grid.voxel_m, self.max_distance_m)
        # A window cut by the grid's own edge sees what the global transform sees there; a window
        # cut inside the grid only lacks voxels farther than the margin, which cannot change a
        # clipped value in the output region.
        rel = tuple(slice(a - w, b - w) for a, b, w in zip(out_lo, out_hi, win_lo))
        # In place (the array is ours): views handed out by `distance` see the refreshed field.
        self._dist.flags.writeable = True
        self._dist[tuple(slice(a, b) for a, b in zip(out_lo, out_hi))] = local[rel]
        self._dist.flags.writeable = False
        return out_lo, out_hi
