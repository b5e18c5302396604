"""Real point clouds in: file readers, the sensor pose, and the network's input window from one scan.

Files (`read_point_cloud`; the suffix picks the reader, case-insensitive):
- `.npy`: a numeric array [N, 3] (x, y, z) or [N, 4+] (x, y, z, then columns that are ignored, e.g.
  intensity), or a structured array with fields x, y, z. (3, N) with N > 4 is refused as transposed.
- `.bin`: a KITTI Velodyne scan (`velodyne/XXXXXX.bin`, not a SemanticKITTI `voxels/` grid): float32
  little-endian x, y, z, intensity per point, so the size is a multiple of 16 bytes.
- `.ply`: `format ascii 1.0`, `binary_little_endian 1.0` or `binary_big_endian 1.0`; the `vertex`
  element's scalar properties x, y, z (any PLY number type); other vertex properties are ignored,
  elements after `vertex` too. Elements before `vertex` are skipped (in binary files only when they
  have no list property).
- `.pcd` (PCL): headers FIELDS / SIZE / TYPE / COUNT (default 1 each) / WIDTH / HEIGHT / POINTS / DATA,
  `DATA ascii` or `DATA binary` (little-endian, packed); fields x, y, z of any PCD number type.
  `DATA binary_compressed` is refused (convert the file to binary first).
Every reader returns float64 [N, 3] x, y, z exactly as stored (NaN rows included: `voxelize_scan`
drops and counts them). A missing file, an unknown suffix, a bad header, a truncated body or a
wrong shape raises BadInputFileError naming the file, what was expected and what was found.

Frame (docs/CONTRACTS.md, "Perception"): points are given in the sensor frame, metres, x forward,
y left, z up (right-handed, as a KITTI Velodyne or ROS REP-103 body frame), origin at the sensor.
`SensorPose(x_m, y_m, z_m, yaw_rad)` places the sensor in a world frame whose z = 0 is the ground
plane: p_world = Rz(yaw) p_sensor + (x, y, z), yaw counter-clockwise about +z from world +x, the
sensor level (no roll or pitch). So z_m is the sensor's height above the ground (1.73 m for the
KITTI Velodyne). The window is the simulator's robot-centred window, axis-aligned with the world
(not turned with the yaw): `GridSpec.centered((x, y, -voxel_m), voxel_m, shape)`, x-y centred on the
sensor, layer 0 = [-voxel_m, 0) the floor slab.

Voxelisation (`voxelize_scan`), the rules of the synthetic training data and of the map
(docs/bad_inputs.md rows 1-4 and 6):
- each point is moved SURFACE_PUSH_M (0.1 mm) further along its ray from the sensor, into the surface
  it hit, so that a floor point at z = 0 lands in the floor layer below and not in the air above;
- occupied = the window voxels holding a point; points outside the window are dropped and counted,
  never wrapped; NaN / Inf rows are dropped, counted and warned about;
- free = the window voxels that a ray from the sensor origin to a point crosses (Amanatides-Woo, the
  end voxel left out) and that hold no point (a voxel both hit and crossed is occupied, as in the map):
  the observed-free channel of 2-channel checkpoints;
- an empty cloud (no points, or none finite) is not an error: it gives an all-empty window, and the
  counts say so.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.grid import GridSpec
from agrnav.world.raycast import traverse_voxels

#: File suffixes `read_point_cloud` reads.
POINT_FILE_SUFFIXES = (".npy", ".bin", ".ply", ".pcd")

#: How far each point is moved along its ray, into the surface it hit (m); the synthetic data's rule.
SURFACE_PUSH_M = 1e-4

#: Longest header (bytes) a PLY or PCD file may have before the data starts.
MAX_HEADER_BYTES = 1 << 16


# ----- files ---------------------------------------------------------------------------------------------
def read_point_cloud(path: str | Path) -> np.ndarray:
    """float64 [N, 3]: the x, y, z of every point in `path` (.npy, .bin, .ply or .pcd; see the module doc)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in POINT_FILE_SUFFIXES:
        raise BadInputFileError(f"{p}: expected a point cloud file ending in one of {list(POINT_FILE_SUFFIXES)}, "
                                f"found suffix {p.suffix!r}")
    if not p.is_file():
        raise BadInputFileError(f"{p}: expected a point cloud file, found {'a folder' if p.is_dir() else 'none'}")
    if suffix == ".npy":
        return _read_npy(p)
    data = p.read_bytes()
    if suffix == ".bin":
        return _read_kitti_bin(p, data)
    if suffix == ".ply":
        return _read_ply(p, data)
    return _read_pcd(p, data)


def _xyz_columns(a: np.ndarray, what: str) -> np.ndarray:
    """The first three columns of a numeric [N, 3+] array as float64 (BadInputFileError naming `what`)."""
    if a.dtype.kind not in "fiu":
        raise BadInputFileError(f"{what}: expected a numeric (float or integer) array, found dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] < 3:
        raise BadInputFileError(f"{what}: expected shape [N, 3] (x, y, z) or [N, 4+] (x, y, z, ignored columns), "
                                f"found {a.shape}")
    if a.shape[0] == 3 and a.shape[1] > 4:
        raise BadInputFileError(f"{what}: expected shape [N, 3] or [N, 4+], found {a.shape}, which looks "
                                f"transposed (3 rows of {a.shape[1]} values); save the array as [N, 3]")
    return np.array(a[:, :3], dtype=np.float64)


def _read_npy(p: Path) -> np.ndarray:
    try:
        a = np.load(p, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:
        raise BadInputFileError(f"{p}: expected a .npy array of points, found a file numpy cannot read "
                                f"({type(e).__name__}: {e})") from None
    if a.dtype.names is not None:
        missing = [n for n in "xyz" if n not in a.dtype.names]
        if missing or a.ndim != 1:
            raise BadInputFileError(f"{p}: expected a 1-D structured array with fields x, y, z, found shape "
                                    f"{a.shape} with fields {list(a.dtype.names)}")
        return np.stack([np.asarray(a[n], dtype=np.float64) for n in "xyz"], axis=1)
    return _xyz_columns(a, str(p))


def _read_kitti_bin(p: Path, data: bytes) -> np.ndarray:
    if len(data) % 16:
        raise BadInputFileError(f"{p}: expected a KITTI Velodyne scan, float32 x, y, z, intensity per point (a "
                                f"multiple of 16 bytes), found {len(data)} bytes")
    return np.frombuffer(data, dtype="<f4").reshape(-1, 4)[:, :3].astype(np.float64)


def _header_lines(p: Path, data: bytes, is_last, last_what: str) -> tuple[list[str], int]:
    """The header lines of a PLY or PCD file up to and including the one `is_last` accepts, and the
    offset of the first byte after it."""
    lines: list[str] = []
    pos = 0
    while True:
        nl = data.find(b"\n", pos, MAX_HEADER_BYTES)
        if nl < 0:
            raise BadInputFileError(f"{p}: expected a header ending with {last_what} within the first "
                                    f"{MAX_HEADER_BYTES} bytes, found none")
        line = data[pos:nl].decode("ascii", errors="replace").strip()
        pos = nl + 1
        lines.append(line)
        if is_last(line):
            return lines, pos


def _ascii_rows(p: Path, data: bytes, offset: int, skip: int, count: int, per_row: int, what: str) -> np.ndarray:
    """float64 [count, per_row]: `count` whitespace-separated rows after `skip` non-empty lines."""
    text = data[offset:].decode("ascii", errors="replace")
    rows = [r for r in text.splitlines() if r.strip()]
    body = rows[skip:skip + count]
    if len(body) < count:
        raise BadInputFileError(f"{p}: expected {count} {what} lines, found {len(body)}")
    try:
        values = np.array(" ".join(body).split(), dtype=np.float64)
    except ValueError as e:
        raise BadInputFileError(f"{p}: expected numbers in the {what} lines, found {e}") from None
    if values.size != count * per_row:
        raise BadInputFileError(f"{p}: expected {per_row} values on each of the {count} {what} lines "
                                f"({count * per_row} in all), found {values.size}")
    return values.reshape(count, per_row)


def _binary_block(p: Path, data: bytes, offset: int, dtype: np.dtype, count: int, what: str) -> np.ndarray:
    need = count * dtype.itemsize
    if len(data) - offset < need:
        raise BadInputFileError(f"{p}: expected {need} bytes of {what} data ({count} x {dtype.itemsize}) after "
                                f"byte {offset}, found {len(data) - offset}")
    return np.frombuffer(data, dtype=dtype, count=count, offset=offset)


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}


def _read_ply(p: Path, data: bytes) -> np.ndarray:
    lines, offset = _header_lines(p, data, lambda line: line == "end_header", "'end_header'")
    if lines[0] != "ply":
        raise BadInputFileError(f"{p}: expected a PLY file starting with the line 'ply', found {lines[0]!r}")
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str | None]]]] = []  # name, count, [(property, type)]
    for line in lines[1:-1]:
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        try:
            if tok[0] == "format":
                fmt = tok[1]
            elif tok[0] == "element":
                elements.append((tok[1], int(tok[2]), []))
            elif tok[0] == "property" and elements:
                if tok[1] == "list":
                    elements[-1][2].append((tok[4], None))  # a list: count type, item type, name
                else:
                    elements[-1][2].append((tok[2], _PLY_TYPES[tok[1]]))
            else:
                raise ValueError
        except (IndexError, KeyError, ValueError):
            raise BadInputFileError(f"{p}: expected PLY header lines (format, element NAME COUNT, property TYPE "
                                    f"NAME, property list ...), found {line!r}") from None
    if fmt not in _PLY_FORMATS:
        raise BadInputFileError(f"{p}: expected format one of {list(_PLY_FORMATS)}, found {fmt!r}")
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise BadInputFileError(f"{p}: expected a 'vertex' element, found elements {names}")
    k = names.index("vertex")
    _, count, props = elements[k]
    prop_names = [n for n, _ in props]
    if any(t is None for _, t in props) or not all(a in prop_names for a in "xyz"):
        raise BadInputFileError(f"{p}: expected scalar vertex properties including x, y, z, found "
                                f"{[(n, 'list' if t is None else t) for n, t in props]}")
    order = _PLY_FORMATS[fmt]
    if order is None:
        skip = sum(e[1] for e in elements[:k])  # one line per item of every element before the vertices
        rows = _ascii_rows(p, data, offset, skip, count, len(props), "vertex")
        return rows[:, [prop_names.index(a) for a in "xyz"]]
    for name, n_items, eprops in elements[:k]:
        if any(t is None for _, t in eprops):
            raise BadInputFileError(f"{p}: expected no list property in binary element {name!r} before 'vertex' "
                                    f"(it cannot be skipped without parsing it), found one")
        offset += n_items * sum(np.dtype(t).itemsize for _, t in eprops)
    try:
        dtype = np.dtype([(n, order + t) for n, t in props])
    except ValueError as e:  # duplicate property names
        raise BadInputFileError(f"{p}: expected distinct vertex property names, found {prop_names} ({e})") from None
    block = _binary_block(p, data, offset, dtype, count, "vertex")
    return np.stack([block[a].astype(np.float64) for a in "xyz"], axis=1)


_PCD_KINDS = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
              ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}


def _read_pcd(p: Path, data: bytes) -> np.ndarray:
    lines, offset = _header_lines(p, data, lambda line: line.upper().startswith("DATA"), "a 'DATA' line")
    head: dict[str, list[str]] = {}
    for line in lines:
        if line and not line.startswith("#"):
            key, *values = line.split()
            head[key.upper()] = values
    fields = head.get("FIELDS", [])
    n = len(fields)
    try:
        sizes = [int(s) for s in head["SIZE"]]
        types = [t.upper() for t in head["TYPE"]]
        counts = [int(c) for c in head.get("COUNT", ["1"] * n)]
        width = int(head["WIDTH"][0])
        height = int(head.get("HEIGHT", ["1"])[0])
        points = int(head["POINTS"][0]) if "POINTS" in head else width * height
        kind = head["DATA"][0].lower()
    except (KeyError, IndexError, ValueError):
        raise BadInputFileError(f"{p}: expected PCD header lines FIELDS, SIZE, TYPE, WIDTH and DATA with numbers "
                                f"where numbers belong, found {lines}") from None
    if not (len(sizes) == len(types) == len(counts) == n) or not all(a in fields for a in "xyz"):
        raise BadInputFileError(f"{p}: expected FIELDS including x, y, z and one SIZE, TYPE and COUNT per field, "
                                f"found FIELDS {fields}, SIZE {sizes}, TYPE {types}, COUNT {counts}")
    if kind == "binary_compressed":
        raise BadInputFileError(f"{p}: expected DATA ascii or binary, found binary_compressed (not supported; "
                                f"convert the file, e.g. with PCL's pcl_convert_pcd_ascii_binary ... 1)")
    if kind not in ("ascii", "binary"):
        raise BadInputFileError(f"{p}: expected DATA ascii or binary, found {kind!r}")
    columns = [sum(counts[:i]) for i in range(n)]  # first value column of each field
    if kind == "ascii":
        rows = _ascii_rows(p, data, offset, 0, points, sum(counts), "point")
        return rows[:, [columns[fields.index(a)] for a in "xyz"]]
    parts = []
    for i, (s, t, c) in enumerate(zip(sizes, types, counts)):
        if (t, s) not in _PCD_KINDS or c < 1:
            raise BadInputFileError(f"{p}: field {fields[i]!r}: expected TYPE F (SIZE 4 or 8), I or U (SIZE 1, 2, "
                                    f"4 or 8) and COUNT >= 1, found TYPE {t} SIZE {s} COUNT {c}")
        parts.append((f"f{i}", "<" + _PCD_KINDS[(t, s)], (c,) if c > 1 else ()))
    block = _binary_block(p, data, offset, np.dtype(parts), points, "point")
    cols = [block[f"f{fields.index(a)}"] for a in "xyz"]
    return np.stack([(c[:, 0] if c.ndim == 2 else c).astype(np.float64) for c in cols], axis=1)


# ----- pose and window -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class SensorPose:
    """Where the sensor is in the world frame (z = 0 the ground): position (m) and yaw (rad, about +z, 0 =
    world +x); level, no roll or pitch. See the module doc for the frames."""

    x_m: float = 0.0
    y_m: float = 0.0
    z_m: float = 0.0
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "z_m", "yaw_rad"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(float(v)):
                raise BadArgumentError(f"SensorPose.{name}: expected a finite number, found {v!r}")
            object.__setattr__(self, name, float(v))

    @property
    def position_m(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])

    def rotation(self) -> np.ndarray:
        """Sensor-to-world rotation Rz(yaw), float64 [3, 3]."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def to_world(self, points_sensor) -> np.ndarray:
        """float64 [N, 3]: sensor-frame points [N, 3] in the world frame (Rz(yaw) p + position)."""
        p = np.asarray(points_sensor, dtype=np.float64).reshape(-1, 3)
        return p @ self.rotation().T + self.position_m

    def to_list(self) -> list[float]:
        return [self.x_m, self.y_m, self.z_m, self.yaw_rad]


def scan_window_grid(pose: SensorPose, voxel_m: float, shape) -> GridSpec:
    """The window around the sensor: `GridSpec.centered((x, y, -voxel_m), voxel_m, shape)` (layer 0 = floor)."""
    return GridSpec.centered((pose.x_m, pose.y_m, -float(voxel_m)), voxel_m, shape)


@dataclass(frozen=True)
class ScanWindow:
    """One scan voxelised into a window: the network's input channels and what became of the points."""

    grid: GridSpec
    occupied: np.ndarray   # bool [X, Y, Z]: voxels holding a point
    free: np.ndarray       # bool [X, Y, Z]: voxels a ray crossed that hold no point
    n_points: int          # rows given
    n_nonfinite: int       # rows with NaN / Inf coordinates, dropped
    n_outside: int         # finite points outside the window, dropped

    @property
    def n_inside(self) -> int:
        return self.n_points - self.n_nonfinite - self.n_outside


def voxelize_scan(points_sensor, pose: SensorPose, grid: GridSpec, source: str = "points") -> ScanWindow:
    """Voxelise sensor-frame points [N, 3] (or [N, 4+], first three columns) seen from `pose` into `grid`
    (normally `scan_window_grid`); the rules are in the module doc. `source` names the points in the
    warning and in errors. The caller's array is never modified."""
    a = np.asarray(points_sensor)
    if a.dtype.kind not in "fiu" or a.ndim != 2 or a.shape[1] < 3:
        raise BadArgumentError(f"{source}: expected a numeric array [N, 3] or [N, 4+], found shape {a.shape} "
                               f"dtype {a.dtype}")
    p = np.asarray(a[:, :3], dtype=np.float64)
    n = int(p.shape[0])
    finite = np.all(np.isfinite(p), axis=1)
    n_bad = n - int(finite.sum())
    if n_bad:
        warnings.warn(f"{source}: dropped {n_bad} of {n} points with NaN or Inf coordinates", RuntimeWarning,
                      stacklevel=2)
    origin = pose.position_m
    ray = pose.to_world(p[finite]) - origin
    length = np.linalg.norm(ray, axis=1)
    scale = 1.0 + SURFACE_PUSH_M / np.where(length > 0, length, np.inf)  # a point at the sensor stays put
    ends = origin + ray * scale[:, None]
    inside = grid.contains_point(ends)
    occupied = grid.points_to_occupancy(ends[inside])
    free = traverse_voxels(grid, np.broadcast_to(origin, ends.shape), ends - origin, 1.0, include_end=False)
    free &= ~occupied
    return ScanWindow(grid, occupied, free, n, n_bad, int((~inside).sum()))


__all__ = ["POINT_FILE_SUFFIXES", "SURFACE_PUSH_M", "ScanWindow", "SensorPose", "read_point_cloud",
           "scan_window_grid", "voxelize_scan"]
