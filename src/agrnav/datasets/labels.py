"""SemanticKITTI label maps for semantic scene completion.

Source: the SemanticKITTI benchmark definition (Behley et al., ICCV 2019, "SemanticKITTI: A Dataset
for Semantic Scene Understanding of LiDAR Sequences", section 4 and its scene-completion task), as
pinned in docs/facts.md section 3. Raw ids are the uint16 values stored in `.label` files;
learning classes are the 20 classes (0 empty .. 19 traffic-sign) a network predicts; 255 = ignore.

- `LEARNING_MAP`: every raw id of the benchmark -> learning class.
- `LEARNING_MAP_INV`: learning class -> the raw id predictions are written with.
- `completion_lut()`: dense raw-id -> class table for scene completion targets; raw ids that map to
  class 0 (outlier 1, other-structure 52, other-object 99) become 255 because the benchmark does not
  score them, and so do raw ids the map does not know. Only raw 0 (unlabeled = empty space) stays 0.
- `CLASS_FREQUENCIES`: voxel counts per learning class over the SemanticKITTI training split
  (docs/facts.md section 2, the numbers behind the class-weighted cross-entropy of LMSCNet / SCONet).
"""

from __future__ import annotations

import functools

import numpy as np

from agrnav.errors import BadArgumentError

NUM_CLASSES = 20
IGNORE_INDEX = 255
#: Raw ids are uint16, so a dense table over all of them has this many entries.
NUM_RAW_IDS = 65536

CLASS_NAMES: tuple[str, ...] = (
    "empty", "car", "bicycle", "motorcycle", "truck", "other-vehicle", "person", "bicyclist",
    "motorcyclist", "road", "parking", "sidewalk", "other-ground", "building", "fence",
    "vegetation", "trunk", "terrain", "pole", "traffic-sign",
)

LEARNING_MAP: dict[int, int] = {
    0: 0, 1: 0, 52: 0, 99: 0,
    10: 1, 252: 1,
    11: 2,
    15: 3,
    18: 4, 258: 4,
    13: 5, 16: 5, 20: 5, 256: 5, 257: 5, 259: 5,
    30: 6, 254: 6,
    31: 7, 253: 7,
    32: 8, 255: 8,
    40: 9, 60: 9,
    44: 10,
    48: 11,
    49: 12,
    50: 13,
    51: 14,
    70: 15,
    71: 16,
    72: 17,
    80: 18,
    81: 19,
}

LEARNING_MAP_INV: dict[int, int] = {
    0: 0, 1: 10, 2: 11, 3: 15, 4: 18, 5: 20, 6: 30, 7: 31, 8: 32, 9: 40,
    10: 44, 11: 48, 12: 49, 13: 50, 14: 51, 15: 70, 16: 71, 17: 72, 18: 80, 19: 81,
}

#: Voxel counts per learning class 0..19 on the SemanticKITTI training split (docs/facts.md section 2).
CLASS_FREQUENCIES = np.array([
    5.41773033e9, 1.57835390e7, 1.25136e5, 1.18809e5, 6.46799e5, 8.21951e5, 2.62978e5,
    2.83696e5, 2.0475e5, 6.16887030e7, 4.502961e6, 4.48836500e7, 2.269923e6, 5.68402180e7,
    1.57196520e7, 1.58442623e8, 2.061623e6, 3.69705220e7, 1.151988e6, 3.34146e5,
], dtype=np.float64)
CLASS_FREQUENCIES.setflags(write=False)


def _dense(mapping: dict[int, int], size: int, fill: int, dtype) -> np.ndarray:
    lut = np.full(size, fill, dtype=dtype)
    keys = np.fromiter(mapping.keys(), dtype=np.int64)
    vals = np.fromiter(mapping.values(), dtype=np.int64)
    lut[keys] = vals
    lut.setflags(write=False)
    return lut


# Built once: the tables are small (64 KiB) and read-only, so sharing them is safe.
_LEARNING_LUT = _dense(LEARNING_MAP, NUM_RAW_IDS, IGNORE_INDEX, np.uint8)
_COMPLETION_LUT = _LEARNING_LUT.copy()
_COMPLETION_LUT[[raw for raw, cls in LEARNING_MAP.items() if cls == 0 and raw != 0]] = IGNORE_INDEX
_COMPLETION_LUT.setflags(write=False)
_INV_LUT = _dense(LEARNING_MAP_INV, NUM_CLASSES, 0, np.uint16)
_KNOWN_RAW = np.zeros(NUM_RAW_IDS, dtype=bool)
_KNOWN_RAW[list(LEARNING_MAP)] = True
_KNOWN_RAW.setflags(write=False)


@functools.cache
def _lut_kernel():
    # Compiled on first use so that importing the label maps stays cheap.
    import numba

    @numba.njit(cache=True, nogil=True)
    def apply(lut, raw, out):
        for i in range(raw.size):
            out[i] = lut[raw[i]]

    return apply


def apply_lut(lut: np.ndarray, raw: np.ndarray) -> np.ndarray:
    """`lut[raw]` for a uint8 table over uint16 raw ids, in one pass (numba).

    numpy's fancy indexing first widens every uint16 index to intp (8 bytes per voxel); the
    compiled loop is about 8x faster on a 256 x 256 x 32 grid. Other dtypes use `np.take`.
    """
    r = np.asarray(raw)
    if r.dtype != np.uint16 or lut.dtype != np.uint8 or lut.shape != (NUM_RAW_IDS,):
        return np.take(lut, r)
    flat = np.ascontiguousarray(r).reshape(-1)
    out = np.empty(flat.shape, dtype=np.uint8)
    _lut_kernel()(lut, flat, out)
    return out.reshape(r.shape)


def learning_lut() -> np.ndarray:
    """uint8 [65536], read-only: raw id -> learning class by `LEARNING_MAP`; unknown raw ids -> 255."""
    return _LEARNING_LUT


def completion_lut() -> np.ndarray:
    """uint8 [65536], read-only: raw id -> scene-completion target class.

    Raw 0 -> 0 (empty); other raw ids whose learning class is 0 -> 255; unknown raw ids -> 255.
    """
    return _COMPLETION_LUT


def learning_map_inv_lut() -> np.ndarray:
    """uint16 [20], read-only: learning class -> raw id (`LEARNING_MAP_INV`)."""
    return _INV_LUT


def unknown_raw_ids(raw) -> np.ndarray:
    """Sorted unique raw ids in `raw` that `LEARNING_MAP` does not contain (int64 [K])."""
    r = np.asarray(raw)
    if r.size == 0:
        return np.zeros(0, dtype=np.int64)
    if r.dtype == np.bool_:
        r = r.astype(np.uint8)
    if int(r.min()) >= 0 and int(r.max()) < NUM_RAW_IDS:
        # Every known raw id maps to a class 0..19, so 255 in the learning table marks exactly the
        # unknown ones; a table look-up per voxel is far cheaper than np.unique (a sort) over a grid.
        bad = apply_lut(_LEARNING_LUT, r.astype(np.uint16, copy=False)) == IGNORE_INDEX
        if not bad.any():
            return np.zeros(0, dtype=np.int64)
    else:
        inside = (r >= 0) & (r < NUM_RAW_IDS)
        bad = ~inside
        bad[inside] = ~_KNOWN_RAW[r[inside]]
    return np.unique(r[bad]).astype(np.int64)


def unknown_raw_ids_message(source, unknown) -> str:
    """The one wording of "these raw ids are not in `LEARNING_MAP`": `source` (a file or a function name) first,
    then the first ten unknown ids and how many more there are."""
    u = np.asarray(unknown).ravel()
    more = f" (and {u.size - 10} more)" if u.size > 10 else ""
    return f"{source}: expected raw ids from LEARNING_MAP, found unknown ids {u[:10].tolist()}{more}"


def _check_raw(raw, name: str) -> np.ndarray:
    r = np.asarray(raw)
    if r.dtype.kind not in "ui" and r.dtype != np.bool_:
        raise BadArgumentError(f"{name}: expected an integer array of raw ids, found dtype {r.dtype}")
    if r.size and (int(r.min()) < 0 or int(r.max()) >= NUM_RAW_IDS):
        raise BadArgumentError(
            f"{name}: expected raw ids in [0, {NUM_RAW_IDS - 1}], found values in [{int(r.min())}, {int(r.max())}]")
    return r.astype(np.uint8) if r.dtype == np.bool_ else r


def raw_to_completion(raw, strict: bool = False) -> np.ndarray:
    """uint8 array of scene-completion targets (0..19, 255 ignore) for raw ids of any shape.

    With `strict`, raw ids outside `LEARNING_MAP` raise BadArgumentError listing them instead of
    becoming 255 (file readers turn that into a BadInputFileError naming the file).
    """
    r = _check_raw(raw, "raw_to_completion: raw")
    if strict:
        unknown = unknown_raw_ids(r)
        if unknown.size:
            raise BadArgumentError(unknown_raw_ids_message("raw_to_completion", unknown))
    return apply_lut(_COMPLETION_LUT, r)


def raw_to_learning(raw, strict: bool = True) -> np.ndarray:
    """uint8 array of learning classes (0..19) by `LEARNING_MAP`; used for predictions.

    Raw ids outside the map raise BadArgumentError when `strict` (the default, because a prediction
    file should only ever hold ids written through `LEARNING_MAP_INV`), else become 255.
    """
    r = _check_raw(raw, "raw_to_learning: raw")
    out = apply_lut(_LEARNING_LUT, r)
    if strict and (out == IGNORE_INDEX).any():  # only unknown raw ids map to 255 here
        raise BadArgumentError(unknown_raw_ids_message("raw_to_learning", unknown_raw_ids(r)))
    return out


def learning_to_raw(classes) -> np.ndarray:
    """uint16 raw ids (`LEARNING_MAP_INV`) for learning classes 0..19 of any shape.

    Classes must be integers in 0..19; 255 (ignore) has no raw id, so it is an error here.
    """
    c = np.asarray(classes)
    if c.dtype.kind not in "ui" and c.dtype != np.bool_:
        raise BadArgumentError(f"learning_to_raw: classes: expected an integer array, found dtype {c.dtype}")
    if c.size and (int(c.min()) < 0 or int(c.max()) >= NUM_CLASSES):
        bad = np.unique(c[(c < 0) | (c >= NUM_CLASSES)])
        raise BadArgumentError(
            f"learning_to_raw: classes: expected values in 0..{NUM_CLASSES - 1}, found {bad[:10].tolist()}")
    return _INV_LUT[c.astype(np.intp, copy=False)]


def class_weights(frequencies=CLASS_FREQUENCIES) -> np.ndarray:
    """float64 [C]: w_c = 1 / ln(f_c + 0.001), the class weighting of LMSCNet / SCONet (docs/facts.md section 2).

    `f_c` are voxel counts (as in `CLASS_FREQUENCIES`); counts must be > 1 - 0.001 so the log is positive.
    """
    f = np.asarray(frequencies, dtype=np.float64)
    if f.ndim != 1 or not np.all(np.isfinite(f)):
        raise BadArgumentError(f"class_weights: frequencies: expected a finite 1-D array, found {f!r}")
    if np.any(f + 0.001 <= 1.0):
        raise BadArgumentError(
            f"class_weights: frequencies: expected every count > 0.999 (ln must be positive), found min {f.min()}")
    return 1.0 / np.log(f + 0.001)
