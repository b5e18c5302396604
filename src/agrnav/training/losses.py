"""Class-weighted cross-entropy for semantic scene completion.

Weights follow LMSCNet (Roldão et al., 3DV 2020, section 3.3), the loss SCONet (AGRNav, section
III-B) trains with: w_c = 1 / ln(f_c + 0.001), where f_c is the voxel COUNT of class c (not a
normalised frequency: with frequencies in (0, 1) the logarithm is negative and the weights would
flip sign). Voxels labelled 255 are ignored. A class that never occurs (count 0) gets weight 0:
it never appears as a target of that split, so its weight only matters for how the mean is
normalised, and ln(0.001) < 0 would otherwise give a negative weight.

The two-class occupancy network (OPNet baseline) is trained on occupancy targets: class 1 for the
occupied learning classes 1..19, 0 for empty, 255 kept as ignore.

Never-observed voxels (the `.occluded` mask of loop data) can weigh more: `ssc_cross_entropy(...,
unobserved, unobserved_weight)` multiplies their per-voxel loss by `unobserved_weight` in the
weighted mean (TrainConfig.unobserved_weight), which is where a scene-completion network has to
predict instead of copy its input.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import torch
import torch.nn.functional as F

from agrnav.errors import BadArgumentError

IGNORE_INDEX = 255
NUM_SSC_CLASSES = 20

#: SemanticKITTI voxel counts per learning class 0..19 (docs/facts.md section 2).
SEMANTIC_KITTI_CLASS_COUNTS = np.array([
    5.41773033e9, 1.57835390e7, 1.25136e5, 1.18809e5, 6.46799e5, 8.21951e5, 2.62978e5, 2.83696e5,
    2.0475e5, 6.16887030e7, 4.502961e6, 4.48836500e7, 2.269923e6, 5.68402180e7, 1.57196520e7,
    1.58442623e8, 2.061623e6, 3.69705220e7, 1.151988e6, 3.34146e5,
], dtype=np.float64)


def occupancy_counts(counts: np.ndarray) -> np.ndarray:
    """20-class voxel counts -> [empty, occupied] counts (classes 1..19 are occupied)."""
    c = np.asarray(counts, dtype=np.float64)
    if c.shape != (NUM_SSC_CLASSES,):
        raise BadArgumentError(f"occupancy_counts: counts expected shape ({NUM_SSC_CLASSES},), found {c.shape}")
    return np.array([c[0], c[1:].sum()])


def class_weights(counts: np.ndarray) -> np.ndarray:
    """w_c = 1 / ln(count_c + 0.001); weight 0 for classes with count 0.

    Raises BadArgumentError on negative or non-finite counts, or when every count is 0.
    """
    c = np.asarray(counts, dtype=np.float64)
    if c.ndim != 1 or c.size < 2:
        raise BadArgumentError(f"class_weights: counts expected a 1-D array of >= 2 classes, found shape {c.shape}")
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise BadArgumentError(f"class_weights: counts expected finite and >= 0, found {c.tolist()}")
    if not np.any(c > 0):
        raise BadArgumentError("class_weights: counts expected at least one class with voxels, found all zero")
    w = np.zeros_like(c)
    present = c > 0
    # A count of exactly 1 gives ln(1.001) ~ 0.001, i.e. weight ~1000: the formula's own pathology for
    # classes that barely occur. Keep it (that is the published loss) but never let it be infinite.
    w[present] = 1.0 / np.log(c[present] + 0.001)
    return w


def count_classes(targets: Iterable[np.ndarray], num_classes: int = NUM_SSC_CLASSES) -> np.ndarray:
    """Voxel count per class over target grids (uint8 labels; 255 ignored)."""
    counts = np.zeros(num_classes, dtype=np.int64)
    for t in targets:
        a = np.asarray(t).reshape(-1)
        hist = np.bincount(a.astype(np.int64), minlength=256)
        bad = hist[num_classes:IGNORE_INDEX].sum() + hist[IGNORE_INDEX + 1:].sum()
        if bad:
            found = np.unique(a[(a >= num_classes) & (a != IGNORE_INDEX)]).tolist()
            raise BadArgumentError(
                f"count_classes: labels expected in 0..{num_classes - 1} or {IGNORE_INDEX}, found {found}")
        counts += hist[:num_classes]
    return counts


def to_occupancy_target(target: torch.Tensor) -> torch.Tensor:
    """20-class target -> occupancy target: 1 for classes 1..19, 0 for empty, 255 kept."""
    occ = ((target >= 1) & (target < NUM_SSC_CLASSES)).to(target.dtype)
    return torch.where(target == IGNORE_INDEX, target, occ)


def ssc_cross_entropy(logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None,
                      unobserved: torch.Tensor | None = None, unobserved_weight: float = 1.0) -> torch.Tensor:
    """Weighted cross-entropy over voxels, ignoring label 255.

    logits [B, C, X, Y, Z] float, target [B, X, Y, Z] integer. The mean is weighted (sum of
    w_target * nll over sum of w_target), as torch's CrossEntropyLoss does. A batch whose every
    voxel is ignored gives a zero loss that still carries a graph, instead of NaN.

    `unobserved` (bool [B, X, Y, Z], the never-observed voxels) with `unobserved_weight` u >= 0: each
    voxel also gets a voxel weight v = u where unobserved, 1 elsewhere, and the loss is
    sum(w_target * v * nll) / sum(w_target * v). With u = 1 (or no mask) this is the plain loss
    above, computed the same way (bit for bit).
    """
    if logits.ndim != 5 or target.ndim != 4 or logits.shape[0] != target.shape[0] \
            or logits.shape[2:] != target.shape[1:]:
        raise BadArgumentError(f"ssc_cross_entropy: expected logits [B,C,X,Y,Z] and target [B,X,Y,Z] of the same "
                               f"B, X, Y, Z, found {tuple(logits.shape)} and {tuple(target.shape)}")
    if weight is not None and weight.shape != (logits.shape[1],):
        raise BadArgumentError(f"ssc_cross_entropy: weight expected shape ({logits.shape[1]},), "
                               f"found {tuple(weight.shape)}")
    if not (math.isfinite(unobserved_weight) and unobserved_weight >= 0):
        raise BadArgumentError(f"ssc_cross_entropy: unobserved_weight expected a finite number >= 0, "
                               f"found {unobserved_weight!r}")
    if unobserved is not None and unobserved.shape != target.shape:
        raise BadArgumentError(f"ssc_cross_entropy: unobserved expected the target's shape {tuple(target.shape)}, "
                               f"found {tuple(unobserved.shape)}")
    target = target.long()
    valid = target != IGNORE_INDEX
    if not bool(valid.any()):
        return logits.sum() * 0.0
    if unobserved is not None and unobserved_weight != 1.0:
        return _voxel_weighted_cross_entropy(logits, target, weight, valid,
                                             torch.where(unobserved.bool(), float(unobserved_weight), 1.0))
    if weight is not None:
        w_sum = weight.to(logits.dtype)[target[valid]].sum()
        if not bool(w_sum > 0):
            return logits.sum() * 0.0
    return F.cross_entropy(logits, target, weight=None if weight is None else weight.to(logits.dtype),
                           ignore_index=IGNORE_INDEX)


def _voxel_weighted_cross_entropy(logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None,
                                  valid: torch.Tensor, voxel_weight: torch.Tensor) -> torch.Tensor:
    """sum(w_class[target] * voxel_weight * nll) / sum(w_class[target] * voxel_weight) over valid voxels;
    a zero denominator gives a zero loss with a graph."""
    nll = F.cross_entropy(logits, target, reduction="none", ignore_index=IGNORE_INDEX)  # [B,X,Y,Z], 0 if ignored
    w = voxel_weight.to(logits.dtype) * valid
    if weight is not None:
        w = w * weight.to(logits.dtype)[torch.where(valid, target, 0)]
    den = w.sum()
    if not bool(den > 0):
        return logits.sum() * 0.0
    return (w * nll).sum() / den
