"""Predictor: the navigation stack's handle on a trained scene-completion network (docs/CONTRACTS.md, "Perception").

Built once from a checkpoint (model rebuilt, weights loaded strictly, eval mode); every call runs
one frame (batch 1) under torch.inference_mode, with no reload. Input and output are numpy grids
indexed [x, y, z] over the window the checkpoint was trained on (CONTRACTS.md: 64 x 64 x 16 at
0.2 m for the shipped checkpoints).

    pred = Predictor.from_checkpoint("ckpt/sconet")
    occupied, classes = pred.predict(window_occupancy)   # bool [X,Y,Z], uint8 [X,Y,Z]

Two-channel checkpoints (`in_channels` 2, our extension) also take the voxels the robot's map has
observed free: `predict(occupancy, free)`, channel 0 occupied, channel 1 observed free, both
bool / 0-1 grids of the window's shape. A 2-channel checkpoint called without `free`, or a 1-channel
one called with it, raises BadArgumentError (a free grid is never silently ignored).

Semantic models (C > 2): classes = argmax over the C SemanticKITTI classes; occupied = classes != 0
(class 0 is empty). Occupancy-only models (C = 2, OPNet): occupied = argmax == 1, and classes is
0 where free and OCCUPIED_NO_SEMANTICS (255) where occupied -- there is no semantic class to give.
Bad inputs (docs/bad_inputs.md rows 9, 11): a grid of the wrong shape or with values other than 0/1 raises
BadArgumentError naming the expected and the found value; NaN/Inf logits raise AgrnavError and
are never returned.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numba
import numpy as np
import torch
from torch import nn

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.perception.blocks import SegmentationHead3d
from agrnav.perception.checkpoint import CheckpointConfig, load_checkpoint

#: Class value given to occupied voxels by occupancy-only (2-logit) models.
OCCUPIED_NO_SEMANTICS = 255


#: Precision names -> torch dtypes (fixed precisions; "auto" resolves to one of them).
TORCH_DTYPES = {"fp32": torch.float32, "bf16": torch.bfloat16, "fp16": torch.float16}
DTYPE_CHOICES = ("auto", *TORCH_DTYPES)


def native_bf16_cpu() -> bool:
    """True when this CPU computes bf16 in hardware (AVX-512-BF16 or AMX), where oneDNN's bf16
    convolutions beat fp32; elsewhere bf16 is emulated and slower. False if torch cannot tell."""
    cpu = getattr(torch, "cpu", None)
    try:
        return bool(cpu._is_avx512_bf16_supported() or cpu._is_amx_tile_supported())
    except AttributeError:  # private probes: absent in some torch builds
        return False


def resolve_dtype(dtype: str, device: str | torch.device = "cpu") -> str:
    """The precision `dtype` names; "auto" is bf16 on a CPU with native bf16, else fp32."""
    if dtype not in DTYPE_CHOICES:
        raise BadArgumentError(f"Predictor dtype: expected one of {list(DTYPE_CHOICES)}, found {dtype!r}")
    if dtype != "auto":
        return dtype
    return "bf16" if torch.device(device).type == "cpu" and native_bf16_cpu() else "fp32"


def inference_layout(model: nn.Module, device: str | torch.device, dtype: torch.dtype) -> nn.Module:
    """`model` with the memory layout that is fastest for (device, dtype): in bf16 on a CPU the 3D heads
    run channels-last (their 8-channel bf16 convolutions are ~3x faster so with AMX / AVX-512-BF16);
    otherwise unchanged. Same results either way."""
    if dtype == torch.bfloat16 and torch.device(device).type == "cpu":
        from agrnav.perception.fine_head import FineOccupancyHead

        for mod in model.modules():
            if isinstance(mod, (SegmentationHead3d, FineOccupancyHead)):
                mod.set_channels_last(True)
    return model


class Predictor:
    """`dtype` "bf16" (CPU with AMX / AVX-512-BF16: 2-3x faster, the same held-out IoU, docs/decisions.md) or "fp16"
    (CUDA) run the network in reduced precision, "auto" picks bf16 where the CPU has it in hardware;
    logits are returned as float32 either way and checked for NaN/Inf. `dtype_name` says what ran."""

    def __init__(self, model: nn.Module, config: CheckpointConfig, device: str | torch.device = "cpu",
                 dtype: str = "fp32") -> None:
        self.device = torch.device(device)
        self.dtype_name: str = resolve_dtype(dtype, self.device)
        self.dtype = TORCH_DTYPES[self.dtype_name]
        self.model = inference_layout(model.to(self.device, self.dtype).eval(), self.device, self.dtype)
        self.config = config
        self.grid_shape: tuple[int, int, int] = tuple(int(n) for n in config.grid_shape)
        self.voxel_m: float = float(config.voxel_m)
        self.num_classes: int = int(config.num_classes)
        self.model_name: str = config.model_name
        #: Input channels: 1 = occupancy only, 2 = occupancy and observed free.
        self.in_channels: int = int(getattr(model, "in_channels", 1))
        if self.in_channels not in (1, 2):
            raise BadArgumentError(f"Predictor: model {self.model_name!r} in_channels: expected 1 (occupancy) or 2 "
                                   f"(occupancy, observed free), found {self.in_channels}")

        #: The fine occupancy head (agrnav.perception.fine_head), when the checkpoint has one (`attach_fine_head`).
        self.fine_head: nn.Module | None = None
        #: Fine voxels per window voxel along each axis (None without a fine head).
        self.fine_factor: int | None = None

    @classmethod
    def from_checkpoint(cls, directory: str | os.PathLike, device: str | torch.device = "cpu", *,
                        expect_model: str | None = None, dtype: str = "fp32", fine: bool = True) -> Predictor:
        """The network of `directory`; with `fine` (default) also its fine head `directory/fine/` when there is one."""
        from agrnav.perception.fine_head import FINE_HEAD_DIR

        model, cfg = load_checkpoint(directory, device, expect_model=expect_model)
        pred = cls(model, cfg, device, dtype)
        if fine and (Path(directory) / FINE_HEAD_DIR).is_dir():
            pred.attach_fine_head(Path(directory) / FINE_HEAD_DIR)
        return pred

    def attach_fine_head(self, directory: str | os.PathLike | nn.Module) -> None:
        """Load a fine head checkpoint (or take a FineOccupancyHead) that refines this network's output to the
        finer lattice; it must fit this network's window (CheckpointMismatchError otherwise)."""
        from agrnav.errors import CheckpointMismatchError
        from agrnav.perception.fine_head import FINE_HEAD_NAME, build_fine_head

        if isinstance(directory, nn.Module):
            head, where = directory, "fine head"
        else:
            head, _ = load_checkpoint(directory, self.device, expect_model=FINE_HEAD_NAME, builder=build_fine_head)
            where = str(Path(directory) / "config.yaml")
        hc = head.config
        if hc.coarse_z != self.grid_shape[2] or (hc.in_channels != 2):
            raise CheckpointMismatchError(f"{where}: expected a fine head for a {self.grid_shape} window with 2 fine "
                                          f"input channels, found coarse_z {hc.coarse_z}, in_channels {hc.in_channels}")
        self.fine_head = inference_layout(head.to(self.device, self.dtype).eval(), self.device, self.dtype)
        self.fine_factor = int(hc.factor)

    @property
    def fine_shape(self) -> tuple[int, int, int] | None:
        """The fine window's shape (None without a fine head)."""
        k = self.fine_factor
        return None if k is None else tuple(n * k for n in self.grid_shape)

    @property
    def semantic(self) -> bool:
        """True when the model predicts semantic classes, False for occupancy-only models."""
        return self.num_classes > 2

    def _checked(self, grid: np.ndarray, name: str, shape: tuple[int, int, int] | None = None) -> np.ndarray:
        """`grid` as an array of `shape` (default the checkpoint's) holding only 0/1 (else BadArgumentError
        naming `name`)."""
        a = np.asarray(grid)
        want = self.grid_shape if shape is None else shape
        if a.shape != want:
            raise BadArgumentError(f"{name}: expected shape {want} (the checkpoint's grid"
                                   f"{'' if shape is None else ' on the fine lattice'}), found {a.shape}")
        if a.dtype != np.bool_:
            if not np.issubdtype(a.dtype, np.number):
                raise BadArgumentError(f"{name}: expected a bool or numeric 0/1 grid, found dtype {a.dtype}")
            binary = (a == 0) | (a == 1)
            if not binary.all():
                bad = a[~binary].ravel()[:5]
                raise BadArgumentError(f"{name}: expected values 0/1 only, found {int((~binary).sum())} other "
                                       f"value(s), e.g. {bad.tolist()}")
        return a

    def _as_input(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> torch.Tensor:
        """The model input [1, in_channels, X, Y, Z] (a new tensor: the caller's grids are never touched)."""
        if self.in_channels == 2 and free is None:
            raise BadArgumentError(f"free: model {self.model_name!r} takes 2 input channels (occupied, observed "
                                   f"free); expected a free grid of shape {self.grid_shape}, found none")
        if self.in_channels == 1 and free is not None:
            raise BadArgumentError(f"free: model {self.model_name!r} takes 1 input channel (occupancy only); "
                                   f"expected no free grid, found one of shape {np.shape(free)}")
        a = self._checked(occupancy, "occupancy")
        if free is None:
            x = torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))
            return x.view(1, 1, *self.grid_shape).to(self.device, self.dtype)  # [X,Y,Z] -> [1,1,X,Y,Z]
        f = self._checked(free, "free")
        both = np.empty((2, *self.grid_shape), dtype=np.float32)
        both[0] = a  # channel 0: occupied
        both[1] = f  # channel 1: observed free
        return torch.from_numpy(both).unsqueeze(0).to(self.device, self.dtype)  # [1,2,X,Y,Z]

    def _raw_logits(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> torch.Tensor:
        """The network's logits [C, X, Y, Z] in its dtype and layout (channels-last with a bf16 head)."""
        x = self._as_input(occupancy, free)
        with torch.inference_mode():
            return self.model(x)[0]

    def _not_finite(self, n_bad: int) -> AgrnavError:
        return AgrnavError(f"model {self.model_name!r} output: expected finite logits, found {n_bad} "
                           f"NaN/Inf value(s); the prediction is discarded")

    def _logits(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> torch.Tensor:
        logits = self._raw_logits(occupancy, free).float().contiguous()  # [C,X,Y,Z]
        # NaN propagates through max/min and an Inf is the max or the min: two cheap reductions
        # instead of a full boolean grid
        if not (bool(torch.isfinite(logits.amax())) and bool(torch.isfinite(logits.amin()))):
            raise self._not_finite(int((~torch.isfinite(logits)).sum()))
        return logits

    def predict_logits(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> np.ndarray:
        """float32 logits [C, X, Y, Z] for one window (finite, else AgrnavError); `free` (observed-free
        voxels) is required by a 2-channel checkpoint and refused by a 1-channel one."""
        return self._logits(occupancy, free).cpu().numpy()

    def predict(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(occupied bool [X,Y,Z], classes uint8 [X,Y,Z]) for one window; see the module doc. `free` as in
        `predict_logits`."""
        return self._argmax_answers(self._raw_logits(occupancy, free))

    def _argmax_answers(self, raw: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """`predict`'s (occupied, classes) of raw logits [C,X,Y,Z]."""
        labels, n_bad = _argmax_classes(raw)
        if n_bad:
            raise self._not_finite(n_bad)
        if self.semantic:
            return labels != 0, labels
        occupied = labels == 1
        return occupied, np.where(occupied, OCCUPIED_NO_SEMANTICS, 0).astype(np.uint8)

    def predict_and_proba(self, occupancy: np.ndarray, free: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(occupied, classes, p_occupied): `predict`'s two answers and `predict_proba`'s probability from one pass
        of the network (for scoring both rules on the same windows)."""
        raw = self._raw_logits(occupancy, free)
        occupied, classes = self._argmax_answers(raw)
        return occupied, classes, self._proba(raw)[0]

    def predict_proba(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(p_occupied float32 [X,Y,Z], classes uint8 [X,Y,Z]) for one window: the probability that a voxel
        is not empty (1 - softmax of class 0), and the most likely non-empty class (semantic models; 255 for
        occupancy-only ones). Thresholding p_occupied at t gives a confidence rule (the simulator's
        `prediction_min_confidence`); `p >= 0.5` differs from `predict`'s argmax only where no single
        non-empty class beats empty although all of them together do."""
        p_occ, classes, _ = self._proba(self._raw_logits(occupancy, free))
        return p_occ, classes

    def predict_occupancy_logit(self, occupancy: np.ndarray, free: np.ndarray | None = None) -> np.ndarray:
        """float32 [X,Y,Z]: log p(not empty) - log p(empty) of one window, from the same pass as `predict_proba`
        (what the fine head reads of the network; its training caches exactly this)."""
        return self._proba(self._raw_logits(occupancy, free))[2]

    def _proba(self, raw: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_occupied, classes, occupancy logit), each [X,Y,Z], of raw logits [C,X,Y,Z] (one numba pass)."""
        # rows of C logits: no copy from a channels-last head (already [X,Y,Z,C] in memory), one otherwise
        rows = raw.permute(1, 2, 3, 0).float().contiguous().numpy().reshape(-1, raw.shape[0])
        p_occ, classes, bad, occ_logit = _proba_rows(rows)
        if bad:
            raise self._not_finite(int(bad))
        if self.semantic:
            classes = classes.reshape(self.grid_shape)
        else:
            classes = np.full(self.grid_shape, OCCUPIED_NO_SEMANTICS, dtype=np.uint8)
        return p_occ.reshape(self.grid_shape), classes, occ_logit.reshape(self.grid_shape)

    def predict_fine(self, occupancy: np.ndarray, free: np.ndarray | None, fine_occupancy: np.ndarray,
                     fine_free: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The window at the fine head's resolution: (p_occupied coarse [X,Y,Z], classes coarse, p_occupied fine
        float32 [kX,kY,kZ], classes fine uint8) -- the coarse answers are `predict_proba`'s, the fine classes
        are the coarse voxel's most likely non-empty class (the fine head predicts occupancy only).
        `fine_occupancy` / `fine_free`: the map's own occupied / observed-free voxels of the window on the
        fine lattice (0/1 grids of `fine_shape`)."""
        if self.fine_head is None:
            raise BadArgumentError(f"predict_fine: model {self.model_name!r} has no fine head (expected a checkpoint "
                                   f"with a fine/ folder, or attach_fine_head)")
        fshape = self.fine_shape
        fo, ff = (self._checked(g, n, fshape) for g, n in ((fine_occupancy, "fine_occupancy"),
                                                           (fine_free, "fine_free")))
        fx = torch.from_numpy(np.stack([fo, ff]).astype(np.float32)).unsqueeze(0).to(self.device, self.dtype)
        p_occ, classes, occ_logit = self._proba(self._raw_logits(occupancy, free))
        with torch.inference_mode():  # the head from the occupancy logit of the same pass (no second reduction)
            fine = self.fine_head.forward_occupancy(torch.from_numpy(occ_logit[None]), fx)[0].float()
        if not bool(torch.isfinite(fine).all()):
            raise self._not_finite(int((~torch.isfinite(fine)).sum()))
        k = self.fine_factor
        p_fine = torch.sigmoid(fine).numpy().astype(np.float32, copy=False)
        return p_occ, classes, p_fine, classes.repeat(k, 0).repeat(k, 1).repeat(k, 2)


def _argmax_classes(logits: torch.Tensor) -> tuple[np.ndarray, int]:
    """(argmax over the class axis of [C, X, Y, Z] logits as uint8 [X, Y, Z], number of NaN/Inf logits).

    The first of equal maxima wins, as in torch.argmax. One compiled pass in the tensor's own layout
    (class-first, or channels-last from a bf16 head) instead of torch's reduction over an outer or a
    20-long inner axis (18 / 6 ms for 20 x 64 x 64 x 16 on one core; this: ~1 ms); the finiteness
    check rides along.
    """
    if logits.dim() != 4 or logits.shape[0] > 255:
        raise BadArgumentError(f"logits: expected [C <= 255, X, Y, Z], found {tuple(logits.shape)}")
    spatial = tuple(logits.shape[1:])
    last = logits.permute(1, 2, 3, 0)  # [X,Y,Z,C]
    if last.is_contiguous() and not logits.is_contiguous():
        a = last.float().numpy().reshape(-1, logits.shape[0])
        idx, bad = _argmax_rows(a)
    else:
        a = logits.float().contiguous().numpy().reshape(logits.shape[0], -1)
        idx, bad = _argmax_columns(a)
    return idx.reshape(spatial), int(bad)


@numba.njit(cache=True, nogil=True)
def _proba_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """For float32 rows [N, C] of logits: 1 - softmax(row)[0] (the probability of not empty, float32 [N]),
    the argmax over columns 1..C-1 (uint8 [N], first maximum), the count of non-finite entries, and the
    occupancy log-odds logsumexp(row[1:]) - row[0] (float32 [N]; what the fine head reads). One
    pass instead of torch's softmax and a second argmax (37 -> 28 ms per call of the 2-channel SCONet at 64 x 64 x 16,
    bf16, 1 thread, `benchmarks/bench_predictor.py`)."""
    n, c_n = a.shape
    p = np.empty(n, dtype=np.float32)
    lo = np.empty(n, dtype=np.float32)
    idx = np.ones(n, dtype=np.uint8)
    bad = 0
    for i in range(n):
        m = a[i, 0]
        for c in range(c_n):
            v = a[i, c]
            bad += (v - v) != 0.0
            if v > m:
                m = v
        e0 = math.exp(a[i, 0] - m)
        rest = 0.0  # the occupied classes' sum, relative to the row's maximum (summed apart: exact when e0 dominates)
        best = a[i, 1] if c_n > 1 else a[i, 0]
        k = 1
        for c in range(1, c_n):
            v = a[i, c]
            rest += math.exp(v - m)
            if v > best:
                best = v
                k = c
        p[i] = 1.0 - e0 / (e0 + rest)
        lo[i] = (math.log(rest) if rest > 0.0 else -math.inf) - (a[i, 0] - m)
        idx[i] = k
    return p, idx, bad, lo


@numba.njit(cache=True, nogil=True)
def _argmax_columns(a: np.ndarray) -> tuple[np.ndarray, int]:
    """argmax over axis 0 of float32 [C, N] (first maximum), and the count of non-finite entries."""
    c_n, n = a.shape
    best = a[0].copy()
    idx = np.zeros(n, dtype=np.uint8)
    bad = 0
    for i in range(n):
        bad += (best[i] - best[i]) != 0.0  # NaN or +-Inf: x - x is NaN
    for c in range(1, c_n):
        row = a[c]
        for i in range(n):
            v = row[i]
            bad += (v - v) != 0.0
            if v > best[i]:
                best[i] = v
                idx[i] = c
    return idx, bad


@numba.njit(cache=True, nogil=True)
def _argmax_rows(a: np.ndarray) -> tuple[np.ndarray, int]:
    """argmax over axis 1 of float32 [N, C] (first maximum), and the count of non-finite entries."""
    n, c_n = a.shape
    idx = np.zeros(n, dtype=np.uint8)
    bad = 0
    for i in range(n):
        best = a[i, 0]
        k = 0
        for c in range(c_n):
            v = a[i, c]
            bad += (v - v) != 0.0
            if v > best:
                best = v
                k = c
        idx[i] = k
    return idx, bad
