"""OPNet-style occupancy prediction: a dense 3D-conv encoder-decoder (Wang et al., "Learning to
Predict Occluded Occupancy", 2021 -- the OPNet baseline of AGRNav's table 1; docs/facts.md section 4).

It predicts occupancy only (2 logits per voxel: 0 free, 1 occupied) of the local window, with no
semantics. The layout is a small 3D U-Net sized for a CPU at the simulator's 64 x 64 x 16 window:
two 3x3x3 conv-BN-ReLU layers per level, two stride-2 down-samplings, transposed-conv
up-sampling with skip concatenation. Any X, Y, Z: the volume is zero-padded (zero = free) to a
multiple of 4 and the logits are cropped back.

Input [B, in_channels, X, Y, Z]: `in_channels` 1 = occupancy (the baseline's form), 2 = occupancy and
observed free (our extension); the first 3D conv takes in_channels channels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn
from torch.nn import functional as F

from agrnav.errors import BadArgumentError, BadConfigError


@dataclass(frozen=True)
class OPNetConfig:
    num_classes: int = field(default=2, metadata={"help": "logit channels (2: free / occupied)"})
    grid_z: int | None = field(default=None, metadata={"help": "expected height in voxels (None: any)"})
    in_channels: int = field(
        default=1, metadata={"help": "input channels: 1 = occupancy, 2 = occupancy and observed free (our extension)"})
    channels: tuple[int, int, int] = field(default=(8, 16, 32), metadata={"help": "channels at 1:1, 1:2, 1:4"})

    def __post_init__(self) -> None:
        if self.num_classes < 2:
            raise BadConfigError(f"OPNetConfig.num_classes: expected >= 2, found {self.num_classes}")
        if self.in_channels < 1:
            raise BadConfigError(f"OPNetConfig.in_channels: expected >= 1, found {self.in_channels}")
        if len(self.channels) != 3 or min(self.channels) < 1:
            raise BadConfigError(f"OPNetConfig.channels: expected 3 positive ints, found {self.channels}")


class ConvBlock3d(nn.Module):
    """Two 3x3x3 conv-BN-ReLU layers (the first with `stride`)."""

    def __init__(self, cin: int, cout: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv3d(cin, cout, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm3d(cout)
        self.conv2 = nn.Conv3d(cout, cout, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm3d(cout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn2(self.conv2(F.relu(self.bn1(self.conv1(x))))))


class OPNet(nn.Module):
    def __init__(self, config: OPNetConfig | None = None) -> None:
        super().__init__()
        cfg = config or OPNetConfig()
        self.config = cfg
        self.num_classes = cfg.num_classes
        self.grid_z = cfg.grid_z
        self.in_channels = cfg.in_channels
        c1, c2, c4 = cfg.channels
        self.enc1 = ConvBlock3d(cfg.in_channels, c1)
        self.enc2 = ConvBlock3d(c1, c2, stride=2)
        self.enc4 = ConvBlock3d(c2, c4, stride=2)
        self.up4 = nn.ConvTranspose3d(c4, c2, 2, stride=2)
        self.dec2 = ConvBlock3d(2 * c2, c2)
        self.up2 = nn.ConvTranspose3d(c2, c1, 2, stride=2)
        self.dec1 = ConvBlock3d(2 * c1, c1)
        self.classifier = nn.Conv3d(c1, cfg.num_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() != 5 or x.shape[1] != self.in_channels:
            raise BadArgumentError(f"model input: expected a tensor [B, {self.in_channels}, X, Y, Z] (in_channels = "
                                   f"{self.in_channels}), found shape {tuple(x.shape)}")
        if self.grid_z is not None and x.shape[4] != self.grid_z:
            raise BadArgumentError(f"model input: expected Z = grid_z = {self.grid_z}, found Z={x.shape[4]}")
        nx, ny, nz = x.shape[2:]
        pad = [(-n) % 4 for n in (nz, ny, nx)]
        x = F.pad(x, (0, pad[0], 0, pad[1], 0, pad[2]))  # [B,Cin,X',Y',Z'], multiples of 4
        s1 = self.enc1(x)  # [B,c1,X',Y',Z']
        s2 = self.enc2(s1)  # [B,c2,X'/2,Y'/2,Z'/2]
        h = self.enc4(s2)  # [B,c4,X'/4,Y'/4,Z'/4]
        h = self.dec2(torch.cat([self.up4(h), s2], 1))  # [B,c2,X'/2,Y'/2,Z'/2]
        h = self.dec1(torch.cat([self.up2(h), s1], 1))  # [B,c1,X',Y',Z']
        return self.classifier(h)[:, :, :nx, :ny, :nz]  # [B,C,X,Y,Z]
