"""Building blocks of SCONet and its baselines, each a small self-contained nn.Module.

- `DepthwiseSeparableConv2d`: a depthwise 3x3 conv followed by a pointwise 1x1 conv (MobileNet,
  Howard et al. 2017, section 3.1), no bias; SCONet's encoder conv (AGRNav paper, section III-A).
- `CrissCrossAttention`: CCNet (Huang et al., ICCV 2019, section 3.2, eq. 1-2). Every position
  attends over its own row and column: H + W - 1 positions, the self position counted once, one
  softmax over all of them; output = gamma * aggregated + input with gamma a learned scalar that
  starts at 0 (so an untrained block is the identity).
- `SeparableSelfAttention`: MobileViT-v2 (Mehta & Rastegari, "Separable Self-attention for Mobile
  Vision Transformers", 2022, section 3.2, eq. 2-4): a 1-channel query map x W_I, a softmax over
  all N tokens gives the context scores c_s; the context vector c_v = sum_n c_s(n) * (x W_K)(n);
  y = (c_v * ReLU(x W_V)) W_O. O(N) in the number of tokens and valid for any grid size. The
  tokens are the spatial positions of the map; the public SCONet block that treats each whole
  channel map as one token (so its softmax is over a single element) is NOT reproduced.
- `SegmentationHead3d`: the LMSCNet 3D head (Roldao et al., 3DV 2020, section 3.2): Conv3d 1->8,
  the sum of three dilated branches (dilation 1, 2, 3, each conv-BN-ReLU-conv-BN) plus the
  residual, ReLU, Conv3d 8->C.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


class DepthwiseSeparableConv2d(nn.Module):
    """Depthwise k x k conv (one filter per input channel) then a pointwise 1x1 conv; no bias."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int = 3) -> None:
        super().__init__()
        self.depthwise = nn.Conv2d(in_channels, in_channels, kernel_size, padding=kernel_size // 2,
                                   groups=in_channels, bias=False)
        self.pointwise = nn.Conv2d(in_channels, out_channels, 1, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pointwise(self.depthwise(x))


class CrissCrossAttention(nn.Module):
    """Criss-cross attention over a [B, C, H, W] map; any H, W; identity at initialisation."""

    def __init__(self, channels: int, reduction: int = 8) -> None:
        super().__init__()
        qk = max(channels // reduction, 1)
        self.query = nn.Conv2d(channels, qk, 1)
        self.key = nn.Conv2d(channels, qk, 1)
        self.value = nn.Conv2d(channels, channels, 1)
        self.gamma = nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        q, k, v = self.query(x), self.key(x), self.value(x)  # [B,c',H,W], [B,c',H,W], [B,C,H,W]
        # column energies e_col[b, i, j, g] = q[:, :, i, j] . k[:, :, g, j]           -> [B,H,W,H]
        e_col = torch.einsum("bchw,bcgw->bhwg", q, k)
        # the self position lives in both the row and the column: drop it from the column only,
        # so that it is counted once in the joint softmax
        rows = torch.arange(h, device=x.device)
        self_mask = (rows.view(h, 1, 1) == rows.view(1, 1, h))  # [H,1,H], True where g == i
        e_col = e_col.masked_fill(self_mask, float("-inf"))
        # row energies e_row[b, i, j, u] = q[:, :, i, j] . k[:, :, i, u]              -> [B,H,W,W]
        e_row = torch.einsum("bchw,bchu->bhwu", q, k)
        att = torch.softmax(torch.cat([e_col, e_row], dim=-1), dim=-1)  # [B,H,W,H+W]
        a_col, a_row = att[..., :h], att[..., h:]  # [B,H,W,H], [B,H,W,W]
        agg = torch.einsum("bhwg,bcgw->bchw", a_col, v) + torch.einsum("bhwu,bchu->bchw", a_row, v)
        return self.gamma * agg + x


class SeparableSelfAttention(nn.Module):
    """MobileViT-v2 separable self-attention over the H*W spatial tokens of a [B, C, H, W] map.

    Returns y = (c_v * ReLU(x W_V)) W_O only (no residual); the caller decides how to add it.
    The linear maps W_I (C->1), W_K, W_V, W_O (C->C) are 1x1 convs with bias, i.e. per-token
    linear layers.
    """

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.to_query = nn.Conv2d(channels, 1, 1)  # W_I
        self.to_key = nn.Conv2d(channels, channels, 1)  # W_K
        self.to_value = nn.Conv2d(channels, channels, 1)  # W_V
        self.to_out = nn.Conv2d(channels, channels, 1)  # W_O

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # context scores: one softmax over all N = H*W tokens
        scores = torch.softmax(self.to_query(x).flatten(2), dim=-1)  # [B,1,N]
        keys = self.to_key(x).flatten(2)  # [B,C,N]
        context = (keys * scores).sum(dim=-1, keepdim=True)  # [B,C,1]
        context = context.unsqueeze(-1)  # [B,C,1,1], broadcast over every token
        return self.to_out(F.relu(self.to_value(x)) * context)


class _DilatedBranch(nn.Module):
    """conv-BN-ReLU-conv-BN at one dilation, size preserving."""

    def __init__(self, channels: int, dilation: int) -> None:
        super().__init__()
        # bias is redundant in front of batch norm
        self.conv1 = nn.Conv3d(channels, channels, 3, padding=dilation, dilation=dilation, bias=False)
        self.bn1 = nn.BatchNorm3d(channels)
        self.conv2 = nn.Conv3d(channels, channels, 3, padding=dilation, dilation=dilation, bias=False)
        self.bn2 = nn.BatchNorm3d(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training:
            return self.bn2(self.conv2(F.relu(self.bn1(self.conv1(x)))))
        # eval: batch norm is an affine map with frozen statistics; folded into the conv weights it gives the
        # same result without two passes over the 3D volume (the head is ~90 % of the cost). Folded once and
        # kept while the weights, statistics, device and dtype stay what they were (`_folded`).
        d = self.conv1.dilation
        (w1, b1), (w2, b2) = self._folded()
        h = F.relu(F.conv3d(x, w1, b1, padding=self.conv1.padding, dilation=d))
        return F.conv3d(h, w2, b2, padding=self.conv2.padding, dilation=d)

    def _tensors(self) -> tuple[torch.Tensor, ...]:
        return tuple(t for m in (self.conv1, self.bn1, self.conv2, self.bn2)
                     for t in (*m.parameters(recurse=False), *m.buffers(recurse=False)) if t.is_floating_point())

    def _folded(self):
        """((w1, b1), (w2, b2)) of the two conv + eval-BN pairs (`_fold_bn`), computed again only when one of the
        tensors changed (in place: optimiser steps, load_state_dict; or replaced: .to(device / dtype)), told by
        their storage and version counters; weights made inside inference mode have no version counter and are
        folded at every call."""
        tensors = self._tensors()
        if any(t.is_inference() for t in tensors):  # made inside inference mode: no version counter, no cache
            return tuple(_fold_bn(c, b) for c, b in ((self.conv1, self.bn1), (self.conv2, self.bn2)))
        key = tuple((t.data_ptr(), t._version, t.dtype, t.device) for t in tensors)
        cached = getattr(self, "_fold_cache", None)
        if cached is None or cached[0] != key:
            # normal (not inference-mode) tensors, so that a later eval forward outside inference mode may use them
            with torch.inference_mode(False), torch.no_grad():
                pairs = tuple(tuple(v.detach() for v in _fold_bn(c, b))
                              for c, b in ((self.conv1, self.bn1), (self.conv2, self.bn2)))
            self._fold_cache = (key, pairs)
        return self._fold_cache[1]


def _fold_bn(conv: nn.Conv3d, bn: nn.BatchNorm3d) -> tuple[torch.Tensor, torch.Tensor]:
    """Weights and bias of conv followed by eval-mode BN: BN(conv(x)) == conv3d(x, w, b).

    Written out rather than torch's `fuse_conv_bn_weights`, which takes rsqrt where this divides by sqrt: its
    outputs differ by ~1e-7, which changed 50 of 200 closed-loop trials of a 100-trial run (the fine-head run,
    `benchmarks/results/bench100_fine.*`); these two lines keep every row measured before bit for bit."""
    scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)  # [C_out]
    bias = bn.bias - bn.running_mean * scale
    if conv.bias is not None:
        bias = bias + conv.bias * scale
    return conv.weight * scale.view(-1, 1, 1, 1, 1), bias


class SegmentationHead3d(nn.Module):
    """[B, 1, X, Y, Z] volume -> [B, num_classes, X, Y, Z] logits (LMSCNet 3D head)."""

    def __init__(self, num_classes: int, channels: int = 8, dilations: tuple[int, ...] = (1, 2, 3)) -> None:
        super().__init__()
        self.conv_in = nn.Conv3d(1, channels, 3, padding=1)
        self.branches = nn.ModuleList(_DilatedBranch(channels, d) for d in dilations)
        self.conv_out = nn.Conv3d(channels, num_classes, 3, padding=1)
        self.channels_last = False

    def set_channels_last(self, on: bool = True) -> SegmentationHead3d:
        """Run the head on channels-last (N, D, H, W, C) tensors. oneDNN's bf16 3D convolutions with 8
        channels are ~3x faster in that layout on a CPU with AMX / AVX-512-BF16 (docs/decisions.md);
        in fp32 the layout gains nothing. Same results, other strides."""
        fmt = torch.channels_last_3d if on else torch.contiguous_format
        self.to(memory_format=fmt)
        self.channels_last = on
        return self

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last_3d)
        x = F.relu(self.conv_in(x))
        y = x
        for branch in self.branches:
            y = y + branch(x)
        return self.conv_out(F.relu(y))
