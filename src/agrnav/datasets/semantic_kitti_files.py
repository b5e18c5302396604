"""SemanticKITTI scene-completion files: bit-packed voxel grids, raw-id labels, frames, folders, splits.

Format (SemanticKITTI semantic scene completion task, Behley et al. ICCV 2019, section 4.2; pinned in
docs/facts.md section 3):

- `root/sequences/NN/voxels/XXXXXX.{bin,invalid,occluded}`: one bit per voxel, packed 8 to a byte,
  most significant bit first (numpy `packbits`/`unpackbits` default). `.bin` = input occupancy,
  `.invalid` = voxels never observed (not scored), `.occluded` = voxels hidden from the scan.
- `XXXXXX.label`: uint16 little-endian raw SemanticKITTI ids, one per voxel.
- Voxel order: C order over [x, y, z], z fastest: flat = x * Y * Z + y * Z + z. The default grid is
  256 x 256 x 32 (262,144 packed bytes, 4,194,304 label bytes); any shape works.
- `XXXXXX.free` (our extension, optional; written for the simulator's loop data): bit-packed
  exactly like `.bin`, the voxels the robot's map has OBSERVED FREE in the input window. In loop
  data `.occluded` holds the voxels never observed (neither occupied in `.bin` nor free in `.free`)
  and `.invalid` only the voxels without ground truth (outside the map); the `.label` is complete
  elsewhere, never-observed space included. Two-channel models read `.bin` as channel 0 and `.free`
  as channel 1 (`SemanticKittiDataset(in_channels=2)`).
- Predictions: `root/sequences/NN/predictions/XXXXXX.label`, raw ids via `LEARNING_MAP_INV`.
- Splits: train 00-07, 09, 10; valid 08; test 11-21 (test has `.bin` only).

Every file-level problem (wrong size, missing partner file, unknown raw id in strict mode, empty
sequence folder, a root without `sequences/`) raises BadInputFileError naming the file and the
expected and found value. The torch Dataset over these files is in `agrnav.datasets.semantic_kitti`,
which re-exports every name of this module.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agrnav.datasets.labels import (
    IGNORE_INDEX,
    learning_to_raw,
    raw_to_completion,
    raw_to_learning,
    unknown_raw_ids,
    unknown_raw_ids_message,
)
from agrnav.errors import BadArgumentError, BadInputFileError

DEFAULT_SHAPE: tuple[int, int, int] = (256, 256, 32)

SPLITS: dict[str, tuple[str, ...]] = {
    "train": ("00", "01", "02", "03", "04", "05", "06", "07", "09", "10"),
    "valid": ("08",),
    "test": tuple(f"{i:02d}" for i in range(11, 22)),
}

_LABEL_DTYPE = np.dtype("<u2")  # SemanticKITTI files are little-endian whatever the host is
_FRAME_RE = re.compile(r"^\d{6}$")
_SEQ_RE = re.compile(r"^\d{2}$")
#: A named sequence (SSCBench-KITTI-360 style, e.g. 2013_05_28_drive_0000_sync): letters, digits, _ . -, not
#: all digits (a number is SemanticKITTI's two-digit form), not "." or "..".
_SEQ_NAME_RE = re.compile(r"^(?=.*[^\d])(?!\.{1,2}$)[A-Za-z0-9_.\-]{1,128}$")

PathLike = str | Path


# ----- sizes and names ---------------------------------------------------------------------------
def _check_shape(shape, name: str = "shape") -> tuple[int, int, int]:
    try:
        items = tuple(shape)
    except TypeError:
        items = ()
    ok = len(items) == 3 and all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1
                                 for n in items)
    if not ok:
        raise BadArgumentError(f"{name}: expected 3 positive integers, found {shape!r}")
    return tuple(int(n) for n in items)


def packed_nbytes(shape=DEFAULT_SHAPE) -> int:
    """Bytes of a bit-packed grid of `shape` (one bit per voxel, the last byte zero-padded)."""
    s = _check_shape(shape)
    return math.ceil(s[0] * s[1] * s[2] / 8)


def label_nbytes(shape=DEFAULT_SHAPE) -> int:
    """Bytes of a `.label` file of `shape` (uint16 per voxel)."""
    s = _check_shape(shape)
    return 2 * s[0] * s[1] * s[2]


def frame_name(frame_id) -> str:
    """'000005' for 5 or '000005'; anything else is a BadArgumentError."""
    if isinstance(frame_id, (int, np.integer)) and not isinstance(frame_id, bool):
        if not 0 <= int(frame_id) <= 999_999:
            raise BadArgumentError(f"frame_id: expected an integer in [0, 999999], found {frame_id!r}")
        return f"{int(frame_id):06d}"
    if isinstance(frame_id, str) and _FRAME_RE.match(frame_id):
        return frame_id
    raise BadArgumentError(f"frame_id: expected an int or a 6-digit string like '000005', found {frame_id!r}")


def sequence_name(sequence) -> str:
    """'08' for 8 or '08'; a named sequence folder (SSCBench-KITTI-360 style, e.g.
    '2013_05_28_drive_0000_sync') as it is; anything else (a number not in two digits such as '8', a
    path, '..') is a BadArgumentError."""
    if isinstance(sequence, (int, np.integer)) and not isinstance(sequence, bool):
        if not 0 <= int(sequence) <= 99:
            raise BadArgumentError(f"sequence: expected an integer in [0, 99], found {sequence!r}")
        return f"{int(sequence):02d}"
    if isinstance(sequence, str) and (_SEQ_RE.match(sequence) or _SEQ_NAME_RE.match(sequence)):
        return sequence
    raise BadArgumentError(f"sequence: expected an int, a 2-digit string like '08' or a folder name of letters, "
                           f"digits, '_', '.', '-' (not all digits), found {sequence!r}")


def _read_exact(path: PathLike, nbytes: int, what: str) -> bytes:
    p = Path(path)
    if not p.is_file():
        raise BadInputFileError(f"{p}: {what} file not found")
    size = p.stat().st_size
    if size != nbytes:
        raise BadInputFileError(f"{p}: expected {nbytes} bytes for a {what} file, found {size} bytes")
    data = p.read_bytes()
    if len(data) != nbytes:  # the file changed between stat and read
        raise BadInputFileError(f"{p}: expected {nbytes} bytes for a {what} file, found {len(data)} bytes")
    return data


def _grid_3d(array, name: str) -> np.ndarray:
    a = np.asarray(array)
    if a.ndim != 3:
        raise BadArgumentError(f"{name}: expected a 3-D [X, Y, Z] grid, found shape {a.shape}")
    return a


# ----- bit-packed grids ------------------------------------------------------------------------------
def pack_grid(grid) -> bytes:
    """Bit-pack a 3-D grid (nonzero = 1) in C order, MSB first; bool, uint8, int or float all work."""
    g = _grid_3d(grid, "pack_grid: grid")
    return np.packbits(g.reshape(-1) != 0).tobytes()


def unpack_grid(data: bytes, shape=DEFAULT_SHAPE) -> np.ndarray:
    """bool [X, Y, Z] from the bytes of a bit-packed grid of `shape`."""
    s = _check_shape(shape)
    n = s[0] * s[1] * s[2]
    if len(data) != math.ceil(n / 8):
        raise BadArgumentError(f"unpack_grid: expected {math.ceil(n / 8)} bytes for shape {s}, found {len(data)}")
    bits = np.unpackbits(np.frombuffer(data, dtype=np.uint8), count=n)
    return bits.reshape(s).astype(bool)


def read_bin(path: PathLike, shape=DEFAULT_SHAPE) -> np.ndarray:
    """bool [X, Y, Z] from a bit-packed `.bin`, `.invalid`, `.occluded` or `.free` file."""
    s = _check_shape(shape)
    return unpack_grid(_read_exact(path, packed_nbytes(s), f"bit-packed {s} grid"), s)


def write_bin(path: PathLike, grid) -> Path:
    """Write a 3-D grid (nonzero = occupied) as a bit-packed file; parent folders are created."""
    data = pack_grid(grid)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(data)
    return p


# Same format, names that say what the file holds.
read_invalid = read_occluded = read_free = read_bin
write_invalid = write_occluded = write_free = write_bin


# ----- labels ----------------------------------------------------------------------------------------
def read_label(path: PathLike, shape=DEFAULT_SHAPE) -> np.ndarray:
    """uint16 [X, Y, Z] raw SemanticKITTI ids from a `.label` file (native byte order in memory)."""
    s = _check_shape(shape)
    data = _read_exact(path, label_nbytes(s), f"uint16 {s} label")
    return np.frombuffer(data, dtype=_LABEL_DTYPE).astype(np.uint16).reshape(s)


def write_label(path: PathLike, raw) -> Path:
    """Write a 3-D grid of raw ids as a uint16 little-endian `.label` file.

    Values must be integers in [0, 65535] (the raw-id range); they are not checked against the
    label map, because the format itself allows any id (readers decide how strict to be).
    """
    r = _grid_3d(raw, "write_label: raw")
    if r.dtype.kind not in "uib":
        raise BadArgumentError(f"write_label: raw: expected an integer array of raw ids, found dtype {r.dtype}")
    if r.size and (int(r.min()) < 0 or int(r.max()) > 65535):
        raise BadArgumentError(
            f"write_label: raw: expected values in [0, 65535], found [{int(r.min())}, {int(r.max())}]")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(np.ascontiguousarray(r, dtype=_LABEL_DTYPE).tobytes())
    return p


def completion_target(label_raw, invalid=None, strict: bool = False, source: PathLike | None = None) -> np.ndarray:
    """uint8 [X, Y, Z] scene-completion target: completion LUT of the raw ids, invalid voxels -> 255.

    With `strict`, raw ids outside the label map raise BadInputFileError naming `source`.
    """
    raw = _grid_3d(label_raw, "completion_target: label_raw")
    if strict:
        unknown = unknown_raw_ids(raw)
        if unknown.size:
            raise BadInputFileError(unknown_raw_ids_message(source if source is not None else "label", unknown))
    target = raw_to_completion(raw)
    if invalid is not None:
        inv = np.asarray(invalid)
        if inv.shape != raw.shape:
            raise BadArgumentError(f"completion_target: invalid: expected shape {raw.shape}, found {inv.shape}")
        # max(target, 255 * invalid): branch-free, several times faster than masked assignment.
        target = np.maximum(target, (inv != 0).view(np.uint8) * np.uint8(IGNORE_INDEX))
    return target


# ----- frames ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Frame:
    """One scene-completion frame as stored: input occupancy, raw labels, invalid and occluded masks,
    and the observed-free grid of our `.free` extension.

    `label` and `invalid` are None for a frame without ground truth (the test split); `occluded`
    and `free` are None when their files are absent (both are optional in the format).
    """

    input: np.ndarray
    label: np.ndarray | None
    invalid: np.ndarray | None
    occluded: np.ndarray | None
    free: np.ndarray | None = None

    def target(self, strict: bool = False, source: PathLike | None = None) -> np.ndarray | None:
        """uint8 completion target (see `completion_target`), or None without ground truth."""
        if self.label is None:
            return None
        return completion_target(self.label, self.invalid, strict=strict, source=source)


FRAME_EXTENSIONS = ("bin", "label", "invalid", "occluded", "free")
#: Our extension: a sequence's `voxels_fine/` holds the same frames on a finer lattice (the loop data's windows
#: at the map's 0.1 m, `agrnav data loop --fine-voxel`), in the same file formats.
FINE_VOXELS_DIR = "voxels_fine"


def frame_paths(voxels_dir: PathLike, frame_id) -> dict[str, Path]:
    """Paths of the five files of a frame: keys 'bin', 'label', 'invalid', 'occluded', 'free'."""
    d = Path(voxels_dir)
    name = frame_name(frame_id)
    return {ext: d / f"{name}.{ext}" for ext in FRAME_EXTENSIONS}


def read_frame(voxels_dir: PathLike, frame_id, shape=DEFAULT_SHAPE, require_labels: bool = False,
               strict_labels: bool = False) -> Frame:
    """Read a frame from `voxels_dir` (a `sequences/NN/voxels` folder).

    `.bin` is required. `.label` and `.invalid` come as a pair: one without the other is an error
    (the missing one is named). With `require_labels`, a frame without them is an error too. With
    `strict_labels`, raw ids outside `LEARNING_MAP` are an error naming the `.label` file. `.occluded`
    and `.free` are read when present (Frame.occluded / Frame.free None otherwise).
    """
    s = _check_shape(shape)
    paths = frame_paths(voxels_dir, frame_id)
    grid = read_bin(paths["bin"], s)
    has_label, has_invalid = paths["label"].is_file(), paths["invalid"].is_file()
    if has_label != has_invalid:
        present, missing = ("label", "invalid") if has_label else ("invalid", "label")
        raise BadInputFileError(
            f"{paths[missing]}: expected a .{missing} file beside {paths[present].name}, found none")
    if require_labels and not has_label:
        raise BadInputFileError(f"{paths['label']}: expected ground-truth .label and .invalid files, found none")
    label = read_label(paths["label"], s) if has_label else None
    if label is not None and strict_labels:
        unknown = unknown_raw_ids(label)
        if unknown.size:
            raise BadInputFileError(unknown_raw_ids_message(paths["label"], unknown))
    invalid = read_bin(paths["invalid"], s) if has_invalid else None
    occluded = read_bin(paths["occluded"], s) if paths["occluded"].is_file() else None
    free = read_bin(paths["free"], s) if paths["free"].is_file() else None
    return Frame(grid, label, invalid, occluded, free)


def read_target(voxels_dir: PathLike, frame_id, shape=DEFAULT_SHAPE, strict_labels: bool = False) -> np.ndarray:
    """uint8 [X, Y, Z] completion target of a frame from its `.label` and `.invalid` files only
    (the `.bin` input is not needed to score predictions). Either file missing is an error naming it."""
    s = _check_shape(shape)
    paths = frame_paths(voxels_dir, frame_id)
    for ext, other in (("label", "invalid"), ("invalid", "label")):
        if not paths[ext].is_file():
            raise BadInputFileError(f"{paths[ext]}: expected the ground-truth .{ext} file "
                                    f"(partner of {paths[other].name}), found none")
    label = read_label(paths["label"], s)
    return completion_target(label, read_bin(paths["invalid"], s), strict=strict_labels, source=paths["label"])


def write_frame(voxels_dir: PathLike, frame_id, input, label=None, invalid=None, occluded=None,
                free=None) -> dict[str, Path]:
    """Write a frame's files (those given) into `voxels_dir`; returns the paths written.

    `label` holds RAW ids (convert learning classes with `labels.learning_to_raw`). `label` and
    `invalid` must be given together, because readers reject one without the other. `free` (our
    extension: the observed-free voxels, nonzero = free) goes to `XXXXXX.free`. All grids must have
    the shape of `input`.
    """
    grid = _grid_3d(input, "write_frame: input")
    if (label is None) != (invalid is None):
        raise BadArgumentError("write_frame: expected label and invalid together (both or neither), found only "
                               + ("label" if invalid is None else "invalid"))
    for name, arr in (("label", label), ("invalid", invalid), ("occluded", occluded), ("free", free)):
        if arr is not None and np.shape(arr) != grid.shape:
            raise BadArgumentError(f"write_frame: {name}: expected shape {grid.shape}, found {np.shape(arr)}")
    paths = frame_paths(voxels_dir, frame_id)
    out = {"bin": write_bin(paths["bin"], grid)}
    if label is not None:
        out["label"] = write_label(paths["label"], label)
        out["invalid"] = write_bin(paths["invalid"], invalid)
    if occluded is not None:
        out["occluded"] = write_bin(paths["occluded"], occluded)
    if free is not None:
        out["free"] = write_bin(paths["free"], free)
    return out


# ----- folders and splits ----------------------------------------------------------------------------
def sequences_dir(root: PathLike) -> Path:
    """`root/sequences`, or BadInputFileError when the root has none."""
    r = Path(root)
    if not r.is_dir():
        raise BadInputFileError(f"{r}: expected a SemanticKITTI root folder, found no such folder")
    d = r / "sequences"
    if not d.is_dir():
        found = sorted(p.name for p in r.iterdir())[:10]
        raise BadInputFileError(f"{d}: expected a 'sequences' folder in the dataset root, found only {found}")
    return d


def list_frames(voxels_dir: PathLike, labelled_only: bool = False) -> list[str]:
    """Sorted frame ids (6-digit strings) of the `.bin` files in `voxels_dir` (or `.label` files if
    `labelled_only`). A missing or empty folder is a BadInputFileError."""
    d = Path(voxels_dir)
    if not d.is_dir():
        raise BadInputFileError(f"{d}: expected a voxels folder, found no such folder")
    ext = ".label" if labelled_only else ".bin"
    frames = sorted(p.stem for p in d.iterdir() if p.suffix == ext and _FRAME_RE.match(p.stem))
    if not frames:
        raise BadInputFileError(f"{d}: expected at least one XXXXXX{ext} frame file, found none")
    return frames


def resolve_sequences(root: PathLike, split: str | None = None, sequences: Sequence | None = None) -> list[str]:
    """The sequence names to read from `root`, from a named split or an explicit list.

    An explicit list must exist entirely. For a named split, sequences absent from the root are
    skipped (a synthetic dataset only writes a few of them), but at least one must exist.
    """
    seq_dir = sequences_dir(root)
    if split is not None and sequences is not None:
        raise BadArgumentError(f"expected either split or sequences, found both ({split!r} and {list(sequences)!r})")
    if sequences is not None:
        names = [sequence_name(s) for s in sequences]
        if not names:
            raise BadArgumentError("sequences: expected at least one sequence, found an empty list")
        for n in names:
            if not (seq_dir / n).is_dir():
                raise BadInputFileError(f"{seq_dir / n}: expected sequence folder {n!r}, found none")
        return names
    split = "train" if split is None else split
    if split not in SPLITS:
        raise BadArgumentError(f"split: expected one of {sorted(SPLITS)}, found {split!r}")
    names = [n for n in SPLITS[split] if (seq_dir / n).is_dir()]
    if not names:
        found = sorted(p.name for p in seq_dir.iterdir() if p.is_dir())
        raise BadInputFileError(
            f"{seq_dir}: expected at least one sequence of split {split!r} {list(SPLITS[split])}, found {found}")
    return names


def prediction_path(out_root: PathLike, sequence, frame_id) -> Path:
    """`out_root/sequences/NN/predictions/XXXXXX.label`."""
    return Path(out_root) / "sequences" / sequence_name(sequence) / "predictions" / f"{frame_name(frame_id)}.label"


def write_prediction(out_root: PathLike, sequence, frame_id, classes) -> Path:
    """Write predicted learning classes (integers 0..19, [X, Y, Z]) as raw ids under
    `out_root/sequences/NN/predictions/XXXXXX.label`; returns the path."""
    c = _grid_3d(classes, "write_prediction: classes")
    try:
        raw = learning_to_raw(c)
    except BadArgumentError as e:
        raise BadArgumentError(f"write_prediction: {e}") from None
    return write_label(prediction_path(out_root, sequence, frame_id), raw)


def read_prediction(out_root: PathLike, sequence, frame_id, shape=DEFAULT_SHAPE) -> np.ndarray:
    """uint8 [X, Y, Z] learning classes from a prediction file (raw ids mapped by `LEARNING_MAP`).

    A raw id outside the map is a BadInputFileError naming the file: predictions are written
    through `LEARNING_MAP_INV`, so such an id means the file is not what it claims to be.
    """
    path = prediction_path(out_root, sequence, frame_id)
    if not path.is_file():
        raise BadInputFileError(f"{path}: expected a prediction file for sequence {sequence_name(sequence)} "
                                f"frame {frame_name(frame_id)}, found none")
    raw = read_label(path, shape)
    unknown = unknown_raw_ids(raw)
    if unknown.size:
        raise BadInputFileError(unknown_raw_ids_message(path, unknown))
    return raw_to_learning(raw)
