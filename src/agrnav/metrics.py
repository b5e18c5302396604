"""Semantic scene-completion metrics: a streaming confusion matrix and the scores derived from it.

Definitions from the SemanticKITTI scene-completion benchmark (Behley et al., ICCV 2019, section 4.2;
SSCNet, Song et al., CVPR 2017, section 5 for the completion IoU), as pinned in
docs/facts.md section 3:

- Scored voxels: target != 255 and invalid != 1.
- Confusion matrix C (num_classes x num_classes), rows = prediction, columns = truth, summed over
  all frames (not averaged per frame).
- Per-class IoU_c = C[c,c] / (sum_row_c + sum_col_c - C[c,c]) = TP / (TP + FP + FN).
- mIoU = mean of IoU_c over classes 1..C-1 (class 0 "empty" is not part of it); a class absent
  from both prediction and truth has IoU 0 and still counts in the mean.
- Completion (classes 1.. are "occupied", 0 is "empty"):
  precision = C[1:,1:].sum() / C[1:,:].sum(), recall = C[1:,1:].sum() / C[:,1:].sum(),
  IoU = C[1:,1:].sum() / (C.sum() - C[0,0]).

Beyond the benchmark (our loop data, `SSCMetrics`):

- Above the floor: the same scores over the z layers >= `floor_layers` only (keys `*_above_floor`).
  Layer 0 of the robot's window is the floor slab, nearly always one class, and it inflates IoU.
- Never observed: occupied (class != 0) against empty, on the voxels of the `.occluded` mask
  (never observed in loop data) that are scored and above the floor layers: `unobserved_precision`,
  `unobserved_recall`, `unobserved_iou` (None when no such voxel was scored).

Safe division: every ratio whose denominator is 0 is 0 (the numerator is then 0 as well, since each
numerator here is a part of its denominator). Scores are fractions in [0, 1], not percentages.
Memory is one num_classes^2 int64 matrix, independent of the number of frames.
"""

from __future__ import annotations

import functools

import numpy as np

from agrnav.errors import BadArgumentError

IGNORE_INDEX = 255


def _safe_div(num, den):
    num = np.asarray(num, dtype=np.float64)
    den = np.asarray(den, dtype=np.float64)
    out = np.zeros(np.broadcast(num, den).shape, dtype=np.float64)
    np.divide(num, den, out=out, where=den != 0)
    return out


def scores_from_confusion(confusion) -> dict:
    """The SSC scores of a confusion matrix (rows prediction, columns truth); see the module doc."""
    c = np.asarray(confusion, dtype=np.int64)
    if c.ndim != 2 or c.shape[0] != c.shape[1] or c.shape[0] < 2:
        raise BadArgumentError(f"confusion: expected a square matrix of size >= 2, found shape {c.shape}")
    tp = np.diag(c)
    per_class = _safe_div(tp, c.sum(axis=1) + c.sum(axis=0) - tp)
    occ_tp = c[1:, 1:].sum()
    return {
        "iou": float(_safe_div(occ_tp, c.sum() - c[0, 0])),
        "precision": float(_safe_div(occ_tp, c[1:, :].sum())),
        "recall": float(_safe_div(occ_tp, c[:, 1:].sum())),
        "miou": float(per_class[1:].mean()),
        "per_class_iou": [float(v) for v in per_class],
    }


@functools.cache
def _pair_histogram_kernel():
    # Compiled on first use, so importing the metrics stays cheap.
    import numba

    @numba.njit(cache=True, nogil=True)
    def hist(pred, target, invalid, out):
        # Bin (p << 8) | t over uint8 pairs: 65536 bins hold every pair, so the loop needs no bounds
        # checks and no branches; an invalid voxel gets t = 255 (t | 255), the ignore column.
        if invalid.size:
            for i in range(target.size):
                out[(np.uint32(pred[i]) << 8) | (target[i] | (invalid[i] * np.uint8(255)))] += 1
        else:
            for i in range(target.size):
                out[(np.uint32(pred[i]) << 8) | target[i]] += 1

    return hist


def _to_numpy(a) -> np.ndarray:
    # Duck-typed so that torch tensors (on any device) work without importing torch here.
    if hasattr(a, "detach") and hasattr(a, "cpu"):
        a = a.detach().cpu().numpy()
    return np.asarray(a)


class SSCConfusion:
    """Streaming confusion matrix over scene-completion frames.

        conf = SSCConfusion()
        for pred, target, invalid in frames:
            conf.update(pred, target, invalid)
        conf.compute()["miou"]

    `merge(other)` adds another accumulator (e.g. from another rank or worker).
    """

    def __init__(self, num_classes: int = 20):
        if isinstance(num_classes, bool) or not isinstance(num_classes, (int, np.integer)) or num_classes < 2:
            raise BadArgumentError(f"SSCConfusion: num_classes: expected an int >= 2, found {num_classes!r}")
        if num_classes > IGNORE_INDEX:
            raise BadArgumentError(
                f"SSCConfusion: num_classes: expected at most {IGNORE_INDEX} (255 is the ignore label), "
                f"found {num_classes}")
        self.num_classes = int(num_classes)
        self._matrix = np.zeros((self.num_classes, self.num_classes), dtype=np.int64)
        self.frames = 0

    @property
    def matrix(self) -> np.ndarray:
        """A copy of the accumulated matrix, int64 [C, C], rows prediction, columns truth."""
        return self._matrix.copy()

    def reset(self) -> None:
        self._matrix[:] = 0
        self.frames = 0

    def update(self, pred, target, invalid=None, frames: int | None = None) -> None:
        """Add frame(s): `pred` (classes 0..C-1), `target` (0..C-1 or 255), `invalid` (1 = not scored).

        Arrays of any equal shape; a leading batch axis counts as that many frames, unless `frames`
        says otherwise (a single [X, Y, Z] frame counts 1 by default when its ndim is 3 or less).
        Accepts numpy arrays, torch tensors on any device, or anything `np.asarray` reads.
        """
        p = _to_numpy(pred)
        t = _to_numpy(target)
        if p.shape != t.shape:
            raise BadArgumentError(f"SSCConfusion.update: pred: expected the target's shape {t.shape}, found {p.shape}")
        for name, a in (("pred", p), ("target", t)):
            if a.dtype.kind not in "uib":
                raise BadArgumentError(f"SSCConfusion.update: {name}: expected integer classes, found dtype {a.dtype}")
        inv = None
        if invalid is not None:
            inv = _to_numpy(invalid)
            if inv.shape != t.shape:
                raise BadArgumentError(
                    f"SSCConfusion.update: invalid: expected the target's shape {t.shape}, found {inv.shape}")
        n = self.num_classes
        if t.size:
            t8, p8 = self._as_uint8(t, p, inv)
            inv8 = (np.zeros(0, np.uint8) if inv is None
                    else np.ascontiguousarray(inv == 1).view(np.uint8).reshape(-1))
            counts = np.zeros(256 * 256, dtype=np.int64)
            _pair_histogram_kernel()(p8, t8, inv8, counts)
            counts = counts.reshape(256, 256)  # [pred, target]
            # Scored voxels outside the classes: targets n..254 (column 255 is ignore) or predictions >= n.
            if counts[:, n:IGNORE_INDEX].any() or counts[n:, :n].any():
                self._raise_out_of_range(p, t, inv)
            self._matrix += counts[:n, :n]
        if frames is None:
            frames = 1 if t.ndim <= 3 else int(np.prod(t.shape[:-3]))
        self.frames += int(frames)

    def _scored(self, t, inv) -> np.ndarray:
        scored = t != IGNORE_INDEX
        if inv is not None:
            scored &= inv != 1
        return scored

    def _as_uint8(self, t, p, inv) -> tuple[np.ndarray, np.ndarray]:
        """Flat contiguous uint8 copies (or views) of target and prediction for the kernel."""
        if t.dtype != np.uint8:
            if int(t.min()) < 0 or int(t.max()) > 255:
                self._raise_out_of_range(p, t, inv)
            t = t.astype(np.uint8)
        if p.dtype != np.uint8:
            if int(p.min()) < 0 or int(p.max()) > 255:
                # Only scored voxels must hold a class; elsewhere any value goes, so park them at 255,
                # which the range check after the kernel flags if such a voxel is scored.
                p = np.where((p < 0) | (p > 255), 255, p)
            p = p.astype(np.uint8)
        return np.ascontiguousarray(t).reshape(-1), np.ascontiguousarray(p).reshape(-1)

    def _raise_out_of_range(self, p, t, inv) -> None:
        n = self.num_classes
        scored = self._scored(t, inv)
        for name, a, allowed in (("target", t, f"classes 0..{n - 1} or {IGNORE_INDEX}"),
                                 ("pred", p, f"classes 0..{n - 1}")):
            bad = scored & ((a < 0) | (a >= n))
            if bad.any():
                raise BadArgumentError(
                    f"SSCConfusion.update: {name}: expected {allowed}, found {np.unique(a[bad])[:10].tolist()}")

    def merge(self, other: SSCConfusion) -> SSCConfusion:
        """Add `other`'s counts into this accumulator (returns self)."""
        if not isinstance(other, SSCConfusion):
            raise BadArgumentError(f"SSCConfusion.merge: expected an SSCConfusion, found {type(other).__name__}")
        if other.num_classes != self.num_classes:
            raise BadArgumentError(
                f"SSCConfusion.merge: expected num_classes {self.num_classes}, found {other.num_classes}")
        self._matrix += other._matrix
        self.frames += other.frames
        return self

    @classmethod
    def from_matrix(cls, matrix, frames: int = 0) -> SSCConfusion:
        """An accumulator holding `matrix` (e.g. a confusion matrix summed across ranks)."""
        m = np.asarray(matrix)
        if m.ndim != 2 or m.shape[0] != m.shape[1]:
            raise BadArgumentError(f"SSCConfusion.from_matrix: expected a square matrix, found shape {m.shape}")
        if m.dtype.kind not in "ui" and not np.all(m == np.round(m)):
            raise BadArgumentError("SSCConfusion.from_matrix: expected integer counts, found non-integers")
        if np.any(m < 0):
            raise BadArgumentError("SSCConfusion.from_matrix: expected counts >= 0, found negative counts")
        conf = cls(m.shape[0])
        conf._matrix += m.astype(np.int64)
        conf.frames = int(frames)
        return conf

    def compute(self) -> dict:
        """dict(iou, precision, recall, miou, per_class_iou [C], frames, voxels): fractions in [0, 1]."""
        out = scores_from_confusion(self._matrix)
        out["frames"] = int(self.frames)
        out["voxels"] = int(self._matrix.sum())
        return out


#: Headline keys of `SSCMetrics.compute()` beyond `SSCConfusion.compute()`'s.
ABOVE_FLOOR_KEYS = ("iou_above_floor", "precision_above_floor", "recall_above_floor", "miou_above_floor")
UNOBSERVED_KEYS = ("unobserved_precision", "unobserved_recall", "unobserved_iou")


def ssc_metrics(confusion, above_floor, unobserved, frames: int = 0, floor_layers: int = 0) -> dict:
    """The scores of `SSCMetrics.compute()` from its three matrices (rows prediction, columns truth):
    the all-layer confusion [C, C], the above-floor one [C, C] and the never-observed occupancy
    one [2, 2] (0 empty, 1 occupied)."""
    u = np.asarray(unobserved, dtype=np.int64)
    if u.shape != (2, 2):
        raise BadArgumentError(f"ssc_metrics: unobserved: expected a 2 x 2 occupancy matrix, found shape {u.shape}")
    out = scores_from_confusion(confusion)
    out["frames"] = int(frames)
    out["voxels"] = int(np.asarray(confusion).sum())
    floor = scores_from_confusion(above_floor)
    out["floor_layers"] = int(floor_layers)
    for key in ("iou", "precision", "recall", "miou", "per_class_iou"):
        out[f"{key}_above_floor"] = floor[key]
    out["voxels_above_floor"] = int(np.asarray(above_floor).sum())
    n_unobserved = int(u.sum())
    occ = scores_from_confusion(u)
    for key in ("precision", "recall", "iou"):
        out[f"unobserved_{key}"] = occ[key] if n_unobserved else None
    out["unobserved_voxels"] = n_unobserved
    return out


class SSCMetrics:
    """All-layer, above-floor and never-observed scores of scene-completion frames (see the module doc).

        m = SSCMetrics(num_classes=20, floor_layers=1)
        for pred, target, invalid, unobserved in frames:
            m.update(pred, target, invalid, unobserved)
        m.compute()["miou_above_floor"]

    Three accumulators: `all` (SSCConfusion over every layer; its scores are `SSCConfusion`'s),
    `above_floor` (z >= floor_layers) and `unobserved` (a 2-class SSCConfusion of occupied vs empty on
    the scored, above-floor voxels of the unobserved mask). Grids are [..., X, Y, Z] with z last.
    """

    def __init__(self, num_classes: int = 20, floor_layers: int = 0):
        if isinstance(floor_layers, bool) or not isinstance(floor_layers, (int, np.integer)) or floor_layers < 0:
            raise BadArgumentError(f"SSCMetrics: floor_layers: expected an int >= 0, found {floor_layers!r}")
        self.all = SSCConfusion(num_classes)
        self.above_floor = SSCConfusion(num_classes)
        self.unobserved = SSCConfusion(2)
        self.num_classes = self.all.num_classes
        self.floor_layers = int(floor_layers)

    def update(self, pred, target, invalid=None, unobserved=None, frames: int | None = None) -> None:
        """Add frame(s) as `SSCConfusion.update` does; `unobserved` (nonzero = never observed) feeds the
        never-observed scores and may be None (a frame without a mask adds nothing to them)."""
        p, t = _to_numpy(pred), _to_numpy(target)
        inv = None if invalid is None else _to_numpy(invalid)
        u = None if unobserved is None else _to_numpy(unobserved)
        k = self.floor_layers
        if t.ndim < 1 or t.shape[-1] <= k:
            raise BadArgumentError(f"SSCMetrics.update: target: expected more than floor_layers = {k} z layers "
                                   f"(the last axis), found shape {t.shape}")
        if u is not None and u.shape != t.shape:
            raise BadArgumentError(f"SSCMetrics.update: unobserved: expected the target's shape {t.shape}, "
                                   f"found {u.shape}")
        self.all.update(p, t, inv, frames=frames)  # validates the other shapes and the classes
        if frames is None:
            frames = 1 if t.ndim <= 3 else int(np.prod(t.shape[:-3]))
        p, t = p[..., k:], t[..., k:]
        inv = None if inv is None else inv[..., k:]
        self.above_floor.update(p, t, inv, frames=frames)
        if u is not None:
            scored = (u[..., k:] != 0) & (t != IGNORE_INDEX)
            if inv is not None:
                scored &= inv != 1
            occ_t = np.where(scored, t != 0, IGNORE_INDEX).astype(np.uint8)
            self.unobserved.update((p != 0).astype(np.uint8), occ_t, frames=frames)

    def merge(self, other: SSCMetrics) -> SSCMetrics:
        """Add `other`'s counts (same num_classes and floor_layers) into this one (returns self)."""
        if not isinstance(other, SSCMetrics) or other.floor_layers != self.floor_layers:
            found = other.floor_layers if isinstance(other, SSCMetrics) else type(other).__name__
            raise BadArgumentError(f"SSCMetrics.merge: expected an SSCMetrics with floor_layers "
                                   f"{self.floor_layers}, found {found}")
        self.all.merge(other.all)
        self.above_floor.merge(other.above_floor)
        self.unobserved.merge(other.unobserved)
        return self

    def compute(self) -> dict:
        """`SSCConfusion.compute()`'s keys (all layers) plus floor_layers, iou/precision/recall/miou/
        per_class_iou _above_floor, voxels_above_floor, unobserved_precision/recall/iou (None without
        never-observed voxels) and unobserved_voxels; fractions in [0, 1]."""
        return ssc_metrics(self.all.matrix, self.above_floor.matrix, self.unobserved.matrix, self.all.frames,
                           self.floor_layers)
