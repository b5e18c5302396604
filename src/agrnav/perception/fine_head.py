"""A fine occupancy head: the network's prediction at the map's resolution (our extension).

Why (docs/decisions.md, "Predictions at the map's resolution"): the scene-completion window is
0.2 m, the navigation map 0.1 m. A 0.2 m prediction fills whole 2 x 2 x 2 blocks of map voxels, so
a predicted obstacle reaches up to 0.1 m further into unseen space than the obstacle does, and
passages of the corridor close. A perfect 0.2 m window loses energy there, the same perfect window
answered at 0.1 m saves it. The coarse network cannot know where inside its block a boundary lies,
but the map does for every surface it has seen at 0.1 m (the face of a wall ends where the wall
ends). This head reads both: the coarse network's output and the map's own 0.1 m window.

Architecture (the BEV layout of SCONet, height as channels, section III-A):

    coarse  = logsumexp(l[1:]) - l[0]             coarse occupancy logit per window voxel [B, X, Y, Z]
    base    = coarse repeated k x k x k            the block rule, at the fine lattice [B, kX, kY, kZ]
    feats   = cat(tanh(base / 4), fine occupied, fine observed free)   as 2D channels over (kX, kY)
    delta   = conv1x1(relu(conv3x3 dil 2(relu(conv3x3(feats)))))       kZ channels = the fine column
    logit   = base + delta                                              [B, kX, kY, kZ]

The last conv starts at zero, so an untrained head is exactly the block rule (tested), and training
moves only what the data supports. Receptive field: +-4 fine voxels (0.4 m) around each column.
The coarse network is not changed: the head is trained on its frozen output
(agrnav.training.train_fine), so the coarse head's semantics and metrics stay those of its checkpoint.

Shapes: coarse logits [B, C, X, Y, Z] (C >= 2, class 0 = empty), fine input [B, 2, kX, kY, kZ]
(channel 0 occupied, 1 observed free, on the window's finer lattice, `fine_window`), output the
fine occupancy logits [B, kX, kY, kZ].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn
from torch.nn import functional as F

from agrnav.config import from_dict
from agrnav.errors import BadArgumentError, BadConfigError

#: The name a fine head is saved under (its checkpoint's model_name).
FINE_HEAD_NAME = "fine_head"
#: Where a checkpoint folder keeps its fine head: `<checkpoint>/fine/`.
FINE_HEAD_DIR = "fine"


@dataclass(frozen=True)
class FineHeadConfig:
    coarse_z: int = field(default=16, metadata={"help": "height of the coarse window in voxels"})
    factor: int = field(default=2, metadata={"help": "fine voxels per coarse voxel along each axis (0.2 / 0.1 m)"})
    in_channels: int = field(default=2, metadata={"help": "fine input channels: occupied, observed free"})
    hidden: int = field(default=48, metadata={"help": "channels of the two 3x3 convolutions"})

    def __post_init__(self) -> None:
        for name, lo in (("coarse_z", 1), ("factor", 2), ("in_channels", 1), ("hidden", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise BadConfigError(f"FineHeadConfig.{name}: expected an integer >= {lo}, found {v!r}")

    @property
    def fine_z(self) -> int:
        return self.coarse_z * self.factor


def coarse_occupancy_logit(logits: torch.Tensor) -> torch.Tensor:
    """log p(not empty) - log p(empty) of class logits [B, C, ...] (class 0 = empty): [B, ...]."""
    return torch.logsumexp(logits[:, 1:], dim=1) - logits[:, 0]


def upsample_blocks(x: torch.Tensor, k: int) -> torch.Tensor:
    """[B, X, Y, Z] -> [B, kX, kY, kZ], each voxel repeated over its k x k x k block."""
    return x.repeat_interleave(k, 1).repeat_interleave(k, 2).repeat_interleave(k, 3)


class FineOccupancyHead(nn.Module):
    def __init__(self, config: FineHeadConfig | None = None) -> None:
        super().__init__()
        cfg = config or FineHeadConfig()
        self.config = cfg
        self.factor = cfg.factor
        self.num_classes = 2  # occupied or not (checkpoint bookkeeping)
        zf = cfg.fine_z
        self.conv1 = nn.Conv2d(zf * (1 + cfg.in_channels), cfg.hidden, 3, padding=1)
        self.conv2 = nn.Conv2d(cfg.hidden, cfg.hidden, 3, padding=2, dilation=2)
        self.out = nn.Conv2d(cfg.hidden, zf, 1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)
        self.channels_last = False

    def set_channels_last(self, on: bool = True) -> FineOccupancyHead:
        """Run the 2D convolutions on channels-last tensors (bf16 on a CPU with AMX / AVX-512-BF16: the first
        convolution 2.6 -> 1.2 ms at 128 x 128, benchmarks/bench_predictor.py); same results, other strides."""
        self.to(memory_format=torch.channels_last if on else torch.contiguous_format)
        self.channels_last = on
        return self

    def forward(self, coarse_logits: torch.Tensor, fine_x: torch.Tensor) -> torch.Tensor:
        """Fine occupancy logits [B, kX, kY, kZ] from the coarse class logits [B, C, X, Y, Z] and the fine input."""
        if coarse_logits.dim() != 5 or coarse_logits.shape[1] < 2:
            raise BadArgumentError(f"fine head coarse logits: expected [B, C >= 2, X, Y, Z], found "
                                   f"{tuple(coarse_logits.shape)}")
        return self.forward_occupancy(coarse_occupancy_logit(coarse_logits.float()), fine_x)

    def forward_occupancy(self, coarse_occ: torch.Tensor, fine_x: torch.Tensor) -> torch.Tensor:
        """The same from the coarse occupancy logit [B, X, Y, Z] (what training caches of the frozen network);
        it is clamped to +-60 (the cache's float16 range with margin)."""
        cfg, k = self.config, self.factor
        if coarse_occ.dim() != 4 or coarse_occ.shape[3] != cfg.coarse_z:
            raise BadArgumentError(f"fine head coarse occupancy: expected [B, X, Y, {cfg.coarse_z}], found "
                                   f"{tuple(coarse_occ.shape)}")
        b, nx, ny, nz = coarse_occ.shape
        want = (b, cfg.in_channels, k * nx, k * ny, k * nz)
        if tuple(fine_x.shape) != want:
            raise BadArgumentError(f"fine head input: expected shape {want} (the coarse window x {k}), found "
                                   f"{tuple(fine_x.shape)}")
        # everything in the 2D layout [B, Z, X, Y] (height as channels): the small coarse grid is permuted, not
        # the fine one, and the fine input's permute is the one copy that builds the features
        coarse_zxy = coarse_occ.float().clamp(-60, 60).permute(0, 3, 1, 2)  # [B, Z, X, Y]
        base = coarse_zxy.repeat_interleave(k, 1).repeat_interleave(k, 2).repeat_interleave(k, 3)  # [B, kZ, kX, kY]
        b, c, nx, ny, nz = fine_x.shape
        fmt = torch.channels_last if self.channels_last else torch.contiguous_format
        feats = torch.empty((b, (1 + c) * nz, nx, ny), dtype=fine_x.dtype, device=fine_x.device, memory_format=fmt)
        feats[:, :nz] = torch.tanh(base / 4)
        feats[:, nz:] = fine_x.permute(0, 1, 4, 2, 3).reshape(b, c * nz, nx, ny)  # channel-major columns
        h = F.relu(self.conv2(F.relu(self.conv1(feats))))
        delta = self.out(h)
        # the residual in the input's dtype (bf16 at bf16 inference; float32 under training's autocast, where the
        # convolutions alone run in bf16) and the delta's layout (no mixed-format add)
        base = base.to(fine_x.dtype).contiguous(memory_format=fmt)
        return (base + delta).permute(0, 2, 3, 1)  # [B, kZ, kX, kY] -> [B, kX, kY, kZ]


def build_fine_head(name: str, **kwargs) -> FineOccupancyHead:
    """The builder of fine-head checkpoints (agrnav.perception.checkpoint `builder`)."""
    if name != FINE_HEAD_NAME:
        raise BadArgumentError(f"fine head model_name: expected {FINE_HEAD_NAME!r}, found {name!r}")
    return FineOccupancyHead(from_dict(FineHeadConfig, kwargs, source=f"model {name!r} kwargs"))
