"""SCONet: lightweight semantic scene completion (AGRNav paper, section III-A, fig. 3).

A 2D U-Net over the bird's-eye X-Y plane with the height Z as the channel axis (the LMSCNet
layout, Roldao et al. 2020), followed by a small 3D segmentation head. SCONet's changes over the
single-scale LMSCNet: every encoder conv is depthwise-separable, criss-cross attention (CCNet)
refines the 1:8 features, and MobileViT-v2 separable self-attention follows the up-sampling at
the 1:8 and 1:4 decoder levels. The layer table (docs/facts.md section 2, f = Z height channels):

    enc1  conv Z->32, conv 32->32                    skip1 [32, X,   Y  ]
    enc2  pool, conv 32->48, conv 48->48             skip2 [48, X/2, Y/2]
    enc3  pool, conv 48->64, conv 64->64             skip4 [64, X/4, Y/4]
    enc4  pool, conv 64->80, conv 80->80, CCA        skip8 [80, X/8, Y/8]
    out8 80->4; deconv1_8 (k6 s2 p2); MViT; conv1_4 cat(4+64)->64; out4 64->8
    deconv1_4; MViT; conv1_2 cat(8 + 48 + up4(out8))->48; out2 48->16
    deconv1_2; conv1_1 cat(16 + 32 + up4(out4) + up8(out8))->Z; 3D head -> C classes

Input channels (`in_channels`, our extension; the paper's form is 1): with C input channels the
first encoder conv takes C * Z channels, channel-major: the [B, C, X, Y, Z] input becomes
[B, C * Z, X, Y] with 2D channel c * Z + z holding input channel c at height z (so channels
0..Z-1 are the occupancy column, Z..2Z-1 the observed-free column). With C = 1 this is the
paper's layout, and the parameters, their names and the outputs are those of the 1-channel network.

The MobileViT-v2 blocks are added as residuals (x + attn(x)): the attention is inserted into a
U-Net path whose features the next conv expects, and the residual keeps the untrained block
close to the identity (as CCA's gamma = 0 does).

Shapes: input [B, in_channels, X, Y, Z] (float; channel 0 occupied, channel 1 observed free),
output logits [B, num_classes, X, Y, Z]; X and Y must be divisible by 8 and Z must equal `grid_z`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn
from torch.nn import functional as F

from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.perception.blocks import (
    CrissCrossAttention,
    DepthwiseSeparableConv2d,
    SegmentationHead3d,
    SeparableSelfAttention,
)

#: Channels of the multi-scale side outputs (out8, out4, out2) that feed the up-sampling paths;
#: fixed by the layer table, independent of the grid height.
SIDE_CHANNELS = (4, 8, 16)


@dataclass(frozen=True)
class SCONetConfig:
    num_classes: int = field(default=20, metadata={"help": "number of semantic classes (logit channels)"})
    grid_z: int = field(default=32, metadata={"help": "grid height in voxels; the 2D U-Net's input channels"})
    in_channels: int = field(
        default=1, metadata={"help": "input channels: 1 = occupancy (the paper), 2 = occupancy and observed free "
                                     "(our extension); the first conv takes in_channels * grid_z channels"})
    dsc: bool = field(default=True, metadata={"help": "depthwise-separable encoder convs (False: plain 3x3 with bias)"})
    cca: bool = field(default=True, metadata={"help": "criss-cross attention on the 1:8 features"})
    mvit: bool = field(default=True, metadata={"help": "MobileViT-v2 attention after deconv at 1:8 and 1:4"})
    channels: tuple[int, int, int, int] = field(
        default=(32, 48, 64, 80), metadata={"help": "encoder channels at the 1:1, 1:2, 1:4, 1:8 levels"})

    def __post_init__(self) -> None:
        if self.num_classes < 2:
            raise BadConfigError(f"SCONetConfig.num_classes: expected >= 2, found {self.num_classes}")
        if self.grid_z < 1:
            raise BadConfigError(f"SCONetConfig.grid_z: expected >= 1, found {self.grid_z}")
        if self.in_channels < 1:
            raise BadConfigError(f"SCONetConfig.in_channels: expected >= 1, found {self.in_channels}")
        if len(self.channels) != 4 or min(self.channels) < 1:
            raise BadConfigError(f"SCONetConfig.channels: expected 4 positive ints, found {self.channels}")


def _conv3x3(cin: int, cout: int, separable: bool) -> nn.Module:
    return DepthwiseSeparableConv2d(cin, cout) if separable else nn.Conv2d(cin, cout, 3, padding=1)


class EncoderLevel(nn.Module):
    """(optional 2x2 max-pool) then two 3x3 convs, each followed by ReLU."""

    def __init__(self, cin: int, cout: int, separable: bool, pool: bool) -> None:
        super().__init__()
        self.pool = pool
        self.conv1 = _conv3x3(cin, cout, separable)
        self.conv2 = _conv3x3(cout, cout, separable)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.pool:
            x = F.max_pool2d(x, 2)
        return F.relu(self.conv2(F.relu(self.conv1(x))))


class ResidualAttention(nn.Module):
    """x + SeparableSelfAttention(x)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.attn = SeparableSelfAttention(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.attn(x)


def check_input(x: torch.Tensor, grid_z: int, multiple: int = 8, in_channels: int = 1) -> None:
    """Raise BadArgumentError unless x is [B, in_channels, X, Y, grid_z] with X, Y divisible by `multiple`."""
    if x.dim() != 5 or x.shape[1] != in_channels:
        raise BadArgumentError(f"model input: expected a tensor [B, {in_channels}, X, Y, Z] (in_channels = "
                               f"{in_channels}), found shape {tuple(x.shape)}")
    if x.shape[2] % multiple or x.shape[3] % multiple:
        raise BadArgumentError(
            f"model input: expected X and Y divisible by {multiple}, found X={x.shape[2]}, Y={x.shape[3]}")
    if x.shape[4] != grid_z:
        raise BadArgumentError(f"model input: expected Z = grid_z = {grid_z}, found Z={x.shape[4]}")


class SCONet(nn.Module):
    def __init__(self, config: SCONetConfig | None = None) -> None:
        super().__init__()
        cfg = config or SCONetConfig()
        self.config = cfg
        self.num_classes = cfg.num_classes
        self.grid_z = cfg.grid_z
        self.in_channels = cfg.in_channels
        c1, c2, c4, c8 = cfg.channels
        s8, s4, s2 = SIDE_CHANNELS
        z = cfg.grid_z

        # encoder over the X-Y plane, height as channels
        self.enc1 = EncoderLevel(cfg.in_channels * z, c1, cfg.dsc, pool=False)
        self.enc2 = EncoderLevel(c1, c2, cfg.dsc, pool=True)
        self.enc4 = EncoderLevel(c2, c4, cfg.dsc, pool=True)
        self.enc8 = EncoderLevel(c4, c8, cfg.dsc, pool=True)
        self.cca = CrissCrossAttention(c8) if cfg.cca else nn.Identity()

        # decoder (LMSCNet single-scale): side outputs up-sampled and concatenated with the skips
        self.out8 = nn.Conv2d(c8, s8, 3, padding=1)
        self.deconv1_8 = nn.ConvTranspose2d(s8, s8, 6, stride=2, padding=2)
        self.mvit8 = ResidualAttention(s8) if cfg.mvit else nn.Identity()
        self.conv1_4 = nn.Conv2d(s8 + c4, c4, 3, padding=1)
        self.out4 = nn.Conv2d(c4, s4, 3, padding=1)
        self.deconv1_4 = nn.ConvTranspose2d(s4, s4, 6, stride=2, padding=2)
        self.mvit4 = ResidualAttention(s4) if cfg.mvit else nn.Identity()
        self.up8_to_2 = nn.ConvTranspose2d(s8, s8, 4, stride=4)
        self.conv1_2 = nn.Conv2d(s4 + c2 + s8, c2, 3, padding=1)
        self.out2 = nn.Conv2d(c2, s2, 3, padding=1)
        self.deconv1_2 = nn.ConvTranspose2d(s2, s2, 6, stride=2, padding=2)
        self.up4_to_1 = nn.ConvTranspose2d(s4, s4, 4, stride=4)
        self.up8_to_1 = nn.ConvTranspose2d(s8, s8, 8, stride=8)
        self.conv1_1 = nn.Conv2d(s2 + c1 + s4 + s8, z, 3, padding=1)

        self.head = SegmentationHead3d(cfg.num_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        check_input(x, self.grid_z, in_channels=self.in_channels)
        if self.in_channels == 1:
            x = x[:, 0].permute(0, 3, 1, 2)  # [B,1,X,Y,Z] -> [B,Z,X,Y]: height becomes channels
        else:  # [B,C,X,Y,Z] -> [B,C,Z,X,Y] -> [B,C*Z,X,Y]: 2D channel c*Z + z (channel-major)
            b, c, nx, ny, nz = x.shape
            x = x.permute(0, 1, 4, 2, 3).reshape(b, c * nz, nx, ny)

        skip1 = self.enc1(x)  # [B,c1,X,Y]
        skip2 = self.enc2(skip1)  # [B,c2,X/2,Y/2]
        skip4 = self.enc4(skip2)  # [B,c4,X/4,Y/4]
        skip8 = self.cca(self.enc8(skip4))  # [B,c8,X/8,Y/8]

        out8 = self.out8(skip8)  # [B,4,X/8,Y/8]
        h = self.mvit8(self.deconv1_8(out8))  # [B,4,X/4,Y/4]
        h = F.relu(self.conv1_4(torch.cat([h, skip4], 1)))  # [B,c4,X/4,Y/4]
        out4 = self.out4(h)  # [B,8,X/4,Y/4]
        h = self.mvit4(self.deconv1_4(out4))  # [B,8,X/2,Y/2]
        h = F.relu(self.conv1_2(torch.cat([h, skip2, self.up8_to_2(out8)], 1)))  # [B,c2,X/2,Y/2]
        out2 = self.out2(h)  # [B,16,X/2,Y/2]
        h = self.deconv1_2(out2)  # [B,16,X,Y]
        h = torch.cat([h, skip1, self.up4_to_1(out4), self.up8_to_1(out8)], 1)  # [B,16+c1+8+4,X,Y]
        h = F.relu(self.conv1_1(h))  # [B,Z,X,Y]

        # the Z channels become the z-slices of a 1-channel volume, back in [x, y, z] order
        v = h.unsqueeze(1).permute(0, 1, 3, 4, 2)  # [B,Z,X,Y] -> [B,1,Z,X,Y] -> [B,1,X,Y,Z]
        return self.head(v.contiguous())  # [B,C,X,Y,Z]
