"""Predictor: the navigation stack's handle on a trained scene-completion network (DESIGN.md 3).

Built once from a checkpoint (model rebuilt, weights loaded strictly, eval mode); every call runs
one frame (batch 1) under torch.inference_mode, with no reload. Input and output are numpy grids
indexed [x, y, z] over the window the checkpoint was trained on (CONTRACTS.md: 64 x 64 x 16 at
0.2 m for the shipped checkpoints).

    pred = Predictor.from_checkpoint("ckpt/sconet")
    occupied, classes = pred.predict(window_occupancy)   # bool [X,Y,Z], uint8 [X,Y,Z]

Semantic models (C > 2): classes = argmax over the C SemanticKITTI classes; occupied = classes != 0
(class 0 is empty). Occupancy-only models (C = 2, OPNet): occupied = argmax == 1, and classes is
0 where free and OCCUPIED_NO_SEMANTICS (255) where occupied -- there is no semantic class to give.
Bad inputs (BAD_INPUTS rows 9, 11): a grid of the wrong shape or with values other than 0/1 raises
BadArgumentError naming the expected and the found value; NaN/Inf logits raise AgrnavError and
are never returned.
"""

from __future__ import annotations

import os

import numpy as np
import torch
from torch import nn

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.perception.checkpoint import CheckpointConfig, load_checkpoint

#: Class value given to occupied voxels by occupancy-only (2-logit) models.
OCCUPIED_NO_SEMANTICS = 255


_DTYPES = {"fp32": torch.float32, "bf16": torch.bfloat16, "fp16": torch.float16}


class Predictor:
    """`dtype` "bf16" (about 30 % faster on a CPU with AMX/AVX-512-BF16) or "fp16" (CUDA) run the network
    in reduced precision; logits are returned as float32 either way and checked for NaN/Inf."""

    def __init__(self, model: nn.Module, config: CheckpointConfig, device: str | torch.device = "cpu",
                 dtype: str = "fp32") -> None:
        if dtype not in _DTYPES:
            raise BadArgumentError(f"Predictor dtype: expected one of {sorted(_DTYPES)}, found {dtype!r}")
        self.device = torch.device(device)
        self.dtype = _DTYPES[dtype]
        self.model = model.to(self.device, self.dtype).eval()
        self.config = config
        self.grid_shape: tuple[int, int, int] = tuple(int(n) for n in config.grid_shape)
        self.voxel_m: float = float(config.voxel_m)
        self.num_classes: int = int(config.num_classes)
        self.model_name: str = config.model_name

    @classmethod
    def from_checkpoint(cls, directory: str | os.PathLike, device: str | torch.device = "cpu", *,
                        expect_model: str | None = None, dtype: str = "fp32") -> Predictor:
        model, cfg = load_checkpoint(directory, device, expect_model=expect_model)
        return cls(model, cfg, device, dtype)

    @property
    def semantic(self) -> bool:
        """True when the model predicts semantic classes, False for occupancy-only models."""
        return self.num_classes > 2

    def _as_input(self, occupancy: np.ndarray) -> torch.Tensor:
        a = np.asarray(occupancy)
        if a.shape != self.grid_shape:
            raise BadArgumentError(f"occupancy: expected shape {self.grid_shape} (the checkpoint's grid), "
                                   f"found {a.shape}")
        if a.dtype != np.bool_:
            if not (np.issubdtype(a.dtype, np.number) or a.dtype == np.bool_):
                raise BadArgumentError(f"occupancy: expected a bool or numeric 0/1 grid, found dtype {a.dtype}")
            binary = (a == 0) | (a == 1)
            if not binary.all():
                bad = a[~binary].ravel()[:5]
                raise BadArgumentError(f"occupancy: expected values 0/1 only, found {int((~binary).sum())} other "
                                       f"value(s), e.g. {bad.tolist()}")
        # new float32 array: the caller's grid is never touched
        x = torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))
        return x.view(1, 1, *self.grid_shape).to(self.device, self.dtype)  # [X,Y,Z] -> [1,1,X,Y,Z]

    def _logits(self, occupancy: np.ndarray) -> torch.Tensor:
        x = self._as_input(occupancy)
        with torch.inference_mode():
            logits = self.model(x)[0].float()  # [C,X,Y,Z]
            # NaN propagates through max/min and an Inf is the max or the min: two cheap reductions
            # instead of a full boolean grid (7 ms of a ~100 ms call on one core)
            if not (bool(torch.isfinite(logits.amax())) and bool(torch.isfinite(logits.amin()))):
                n_bad = int((~torch.isfinite(logits)).sum())
                raise AgrnavError(f"model {self.model_name!r} output: expected finite logits, found {n_bad} "
                                  f"NaN/Inf value(s); the prediction is discarded")
        return logits

    def predict_logits(self, occupancy: np.ndarray) -> np.ndarray:
        """float32 logits [C, X, Y, Z] for one window (finite, else AgrnavError)."""
        return self._logits(occupancy).cpu().numpy()

    def predict(self, occupancy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(occupied bool [X,Y,Z], classes uint8 [X,Y,Z]) for one window; see the module doc."""
        labels = _argmax_classes(self._logits(occupancy)).cpu().numpy()  # [X,Y,Z]
        if self.semantic:
            return labels != 0, labels.astype(np.uint8)
        occupied = labels == 1
        classes = np.where(occupied, OCCUPIED_NO_SEMANTICS, 0).astype(np.uint8)
        return occupied, classes


def _argmax_classes(logits: torch.Tensor) -> torch.Tensor:
    """argmax over the class axis of [C, X, Y, Z] logits as uint8 [X, Y, Z] (the first of equal maxima,
    as torch.argmax): one pass per class over contiguous slices, 2x faster than torch's reduction over
    the outer axis on this CPU (8 vs 18 ms for 20 x 64 x 64 x 16)."""
    best = logits[0].clone()
    idx = torch.zeros(logits.shape[1:], dtype=torch.uint8, device=logits.device)
    for c in range(1, logits.shape[0]):
        better = logits[c] > best
        best = torch.maximum(best, logits[c])
        idx.masked_fill_(better, c)
    return idx
