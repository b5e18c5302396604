"""A CPU speed-up of the networks' 3D convolutions for training (`accelerate_conv3d_for_cpu`): same
parameters, same outputs (docs/decisions.md, "Dilated 3D convolutions as sub-grid convolutions in training")."""

from __future__ import annotations

import torch


class SubgridDilatedConv3d(torch.nn.Conv3d):
    """A stride-1, zero-padded Conv3d of dilation d computed as a plain 3x3x3 conv on the d^3
    interleaved sub-grids (the "space-to-batch" identity of dilated convolution, Yu & Koltun, ICLR
    2016, section 2): output voxel p only reads inputs p + d k, all of p's residue class mod d.

    Same parameters and the same outputs (up to float rounding) as nn.Conv3d; it exists because
    oneDNN's dilated Conv3d backward on CPU is about 10x slower than a plain one (docs/decisions.md).
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        d = self.dilation[0]
        b, c, nx, ny, nz = x.shape
        px, py, pz = (-nx) % d, (-ny) % d, (-nz) % d
        if px or py or pz:  # zeros appended beyond the grid are what the conv's zero padding reads anyway
            x = torch.nn.functional.pad(x, (0, pz, 0, py, 0, px))
        sx, sy, sz = (n // d for n in x.shape[2:])
        # [B, C, sx*d, sy*d, sz*d] -> [B, C, sx, d, sy, d, sz, d] -> [B, d, d, d, C, sx, sy, sz]
        s = x.reshape(b, c, sx, d, sy, d, sz, d).permute(0, 3, 5, 7, 1, 2, 4, 6)
        s = s.reshape(b * d ** 3, c, sx, sy, sz).contiguous(memory_format=torch.channels_last_3d)
        y = torch.nn.functional.conv3d(s, self.weight, self.bias, padding=1)
        co = y.shape[1]
        # inverse: [B*d^3, Co, sx, sy, sz] -> [B, Co, sx, d, sy, d, sz, d] -> [B, Co, X, Y, Z]
        y = y.reshape(b, d, d, d, co, sx, sy, sz).permute(0, 4, 5, 1, 6, 2, 7, 3).reshape(b, co, sx * d, sy * d,
                                                                                              sz * d)
        return y[:, :, :nx, :ny, :nz]


def accelerate_conv3d_for_cpu(model: torch.nn.Module) -> int:
    """Make the Conv3d layers of `model` fast to train on CPU, in place, without changing its
    parameters, names or outputs: dilated ones become SubgridDilatedConv3d, and every 5-D weight
    goes to channels_last_3d (oneDNN's fast layout for small channel counts; the 8-channel
    [8, 8, 64, 64, 16] conv backward drops from 2-6 s to 0.2 s). Returns the layers swapped.
    """
    swapped = 0
    for parent in list(model.modules()):
        for name, child in list(parent.named_children()):
            if (type(child) is torch.nn.Conv3d and child.dilation[0] > 1 and len(set(child.dilation)) == 1
                    and child.stride == (1, 1, 1) and child.groups == 1 and child.padding_mode == "zeros"
                    and child.padding == child.dilation and child.kernel_size == (3, 3, 3)):
                new = SubgridDilatedConv3d(child.in_channels, child.out_channels, 3, padding=child.padding,
                                           dilation=child.dilation, bias=child.bias is not None,
                                           device=child.weight.device, dtype=child.weight.dtype)
                new.weight = child.weight
                if child.bias is not None:
                    new.bias = child.bias
                new.train(child.training)
                setattr(parent, name, new)
                swapped += 1
    for m in model.modules():
        if isinstance(m, torch.nn.Conv3d):
            m.weight.data = m.weight.data.contiguous(memory_format=torch.channels_last_3d)
    return swapped


__all__ = ["SubgridDilatedConv3d", "accelerate_conv3d_for_cpu"]
