"""LMSCNet-SS: the single-scale LMSCNet (Roldao et al., "LMSCNet: Lightweight Multiscale 3D
Semantic Completion", 3DV 2020, section 3, fig. 2), the baseline of AGRNav's table 3.

It is the SCONet layer table (docs/facts.md section 2) with plain 3x3 Conv2d (with bias) in the
encoder, no criss-cross attention and no MobileViT-v2 attention; only the full-resolution 3D head
is kept (the "single-scale" variant). At 256 x 256 x 32 with 20 classes it has 348,044
parameters: encoder 221,632, decoder 111,384, 3D head 15,028.
"""

from __future__ import annotations

from agrnav.perception.sconet import SCONet, SCONetConfig


class LMSCNetSS(SCONet):
    """LMSCNet-SS: forward(float32 [B, in_channels, X, Y, Z]) -> logits [B, num_classes, X, Y, Z].

    `in_channels` 1 is the published network; 2 (occupancy, observed free) is our extension, laid out
    as in SCONet (the first conv takes in_channels * grid_z channels, channel-major)."""

    def __init__(self, num_classes: int = 20, grid_z: int = 32,
                 channels: tuple[int, int, int, int] = (32, 48, 64, 80), in_channels: int = 1) -> None:
        super().__init__(SCONetConfig(num_classes=num_classes, grid_z=grid_z, dsc=False, cca=False, mvit=False,
                                      channels=tuple(channels), in_channels=in_channels))
