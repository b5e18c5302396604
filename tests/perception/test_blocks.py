"""Each block against a plain re-statement of its definition."""

import math

import pytest
import torch
from torch.nn import functional as F

from agrnav.perception.blocks import (
    CrissCrossAttention,
    DepthwiseSeparableConv2d,
    SegmentationHead3d,
    SeparableSelfAttention,
)


def n_params(m):
    return sum(p.numel() for p in m.parameters())


def test_dsc_is_depthwise_then_pointwise():
    torch.manual_seed(0)
    m = DepthwiseSeparableConv2d(3, 5)
    assert n_params(m) == 3 * 9 + 3 * 5  # no bias
    x = torch.randn(2, 3, 7, 6)
    # the separable conv equals a dense conv whose kernel is the outer product pointwise x depthwise
    dw = m.depthwise.weight[:, 0]  # [3,3,3]
    pw = m.pointwise.weight[:, :, 0, 0]  # [5,3]
    dense = pw[:, :, None, None] * dw[None]  # [5,3,3,3]
    torch.testing.assert_close(m(x), F.conv2d(x, dense, padding=1), rtol=1e-5, atol=1e-5)


def brute_force_cca(m: CrissCrossAttention, x: torch.Tensor) -> torch.Tensor:
    """Criss-cross attention written position by position: row + column, self once, one softmax."""
    q, k, v = m.query(x), m.key(x), m.value(x)
    b, c, h, w = x.shape
    out = torch.empty_like(x)
    for n in range(b):
        for i in range(h):
            for j in range(w):
                positions = [(i, u) for u in range(w)] + [(g, j) for g in range(h) if g != i]
                assert len(positions) == h + w - 1
                energies = torch.stack([q[n, :, i, j] @ k[n, :, a, bb] for a, bb in positions])
                weights = torch.softmax(energies, 0)
                agg = sum(wt * v[n, :, a, bb] for wt, (a, bb) in zip(weights, positions))
                out[n, :, i, j] = m.gamma * agg + x[n, :, i, j]
    return out


@pytest.mark.parametrize("shape", [(1, 16, 4, 5), (2, 16, 3, 3), (1, 16, 1, 4), (1, 16, 5, 1)])
def test_cca_equals_brute_force(shape):
    torch.manual_seed(1)
    m = CrissCrossAttention(16)
    with torch.no_grad():
        m.gamma.fill_(0.7)
    x = torch.randn(*shape)
    with torch.no_grad():
        torch.testing.assert_close(m(x), brute_force_cca(m, x), rtol=1e-5, atol=1e-5)


def test_cca_identity_at_init_and_param_count():
    m = CrissCrossAttention(80)
    assert float(m.gamma.detach()) == 0.0
    assert n_params(m) == 8101  # docs/facts.md section 2: CCA(80)
    x = torch.randn(1, 80, 6, 9)
    torch.testing.assert_close(m(x), x)


def test_cca_gradient_reaches_gamma():
    m = CrissCrossAttention(16)
    m(torch.randn(1, 16, 4, 4)).square().sum().backward()
    assert m.gamma.grad is not None and m.gamma.grad.abs() > 0


def separable_attention_formula(m: SeparableSelfAttention, x: torch.Tensor) -> torch.Tensor:
    """MobileViT-v2 eq. 2-4 with tokens = spatial positions, written as plain matrix algebra."""
    b, c, h, w = x.shape
    out = torch.empty_like(x)
    wi, bi = m.to_query.weight[:, :, 0, 0], m.to_query.bias  # [1,C], [1]
    wk, bk = m.to_key.weight[:, :, 0, 0], m.to_key.bias
    wv, bv = m.to_value.weight[:, :, 0, 0], m.to_value.bias
    wo, bo = m.to_out.weight[:, :, 0, 0], m.to_out.bias
    for n in range(b):
        tokens = x[n].reshape(c, h * w).T  # [N, C]: one row per spatial position
        logits = tokens @ wi.T + bi  # [N, 1]
        cs = torch.exp(logits - logits.max()) / torch.exp(logits - logits.max()).sum()  # softmax over N
        cv = (cs * (tokens @ wk.T + bk)).sum(0)  # [C]
        y = (cv * torch.relu(tokens @ wv.T + bv)) @ wo.T + bo  # [N, C]
        out[n] = y.T.reshape(c, h, w)
    return out


@pytest.mark.parametrize("shape", [(2, 4, 3, 5), (1, 8, 6, 6), (1, 3, 1, 7)])
def test_separable_attention_equals_formula(shape):
    torch.manual_seed(2)
    m = SeparableSelfAttention(shape[1])
    x = torch.randn(*shape)
    with torch.no_grad():
        torch.testing.assert_close(m(x), separable_attention_formula(m, x), rtol=1e-5, atol=1e-5)


def test_separable_attention_softmax_runs_over_many_tokens():
    """Would fail for the degenerate public block (a softmax over one element is always 1)."""
    torch.manual_seed(3)
    m = SeparableSelfAttention(4)
    x = torch.randn(1, 4, 5, 6)
    scores = torch.softmax(m.to_query(x).flatten(2), -1)
    assert scores.shape[-1] == 30
    torch.testing.assert_close(scores.sum(), torch.tensor(1.0))
    assert scores.max() < 1.0
    # global context: changing one token changes the output at a far-away token
    x2 = x.clone()
    x2[0, :, 0, 0] += 3.0
    with torch.no_grad():
        assert not torch.allclose(m(x)[0, :, 4, 5], m(x2)[0, :, 4, 5])
    # linear in the tokens: per-token output depends only on the context vector, so the same map
    # runs at any grid size
    assert m(torch.randn(1, 4, 17, 3)).shape == (1, 4, 17, 3)


def test_separable_attention_is_permutation_equivariant():
    """A token's output depends on the others only through the (order-free) context vector."""
    torch.manual_seed(4)
    m = SeparableSelfAttention(3)
    x = torch.randn(1, 3, 1, 12)
    perm = torch.randperm(12)
    with torch.no_grad():
        torch.testing.assert_close(m(x[..., perm]), m(x)[..., perm], rtol=1e-5, atol=1e-6)


def test_segmentation_head_params_and_shape():
    head = SegmentationHead3d(20)
    assert n_params(head) == 15028  # docs/facts.md section 2: 3D head
    y = head(torch.randn(2, 1, 8, 6, 5))
    assert y.shape == (2, 20, 8, 6, 5)


def test_segmentation_head_receptive_field_reaches_dilation_3():
    """conv_in (r=1) + dilated branch 3 (two convs, r=3 each) + conv_out (r=1): radius 8 along an axis."""
    torch.manual_seed(5)
    head = SegmentationHead3d(2).eval()
    x = torch.zeros(1, 1, 21, 1, 1)
    x2 = x.clone()
    x2[0, 0, 18] = 1.0
    with torch.no_grad():
        d = (head(x2) - head(x)).abs()[0].sum(0)[:, 0, 0]
    # distance 8 reached (index 10), distance 9 not (index 9) -- shows the dilation is really 3
    assert d[10] > 0
    assert math.isclose(float(d[9]), 0.0, abs_tol=1e-7)


def test_segmentation_head_eval_folds_batch_norm_exactly():
    """The eval path folds BN into the convs; it must equal the unfolded conv-BN computation."""
    torch.manual_seed(6)
    head = SegmentationHead3d(5)
    head.train()
    for _ in range(3):
        head(torch.randn(2, 1, 6, 5, 4))  # non-trivial running statistics
    with torch.no_grad():
        for br in head.branches:
            br.bn1.weight.uniform_(0.5, 2.0)
            br.bn2.bias.uniform_(-1.0, 1.0)
    head.eval()
    x = torch.randn(1, 1, 7, 6, 5)
    with torch.no_grad():
        h = F.relu(head.conv_in(x))
        y = h + sum(br.bn2(br.conv2(F.relu(br.bn1(br.conv1(h))))) for br in head.branches)
        reference = head.conv_out(F.relu(y))
        torch.testing.assert_close(head(x), reference, rtol=1e-5, atol=1e-5)


def test_the_head_folds_batch_norm_once_and_again_after_a_change():
    """Eval-mode folding equals conv + BN; the folded weights are reused while nothing changes, recomputed after an
    optimiser step, a load_state_dict or a dtype change (never stale)."""
    import torch

    from agrnav.perception.blocks import SegmentationHead3d

    torch.manual_seed(0)
    head = SegmentationHead3d(5)
    x = torch.randn(1, 1, 8, 8, 4)
    head.train()
    for _ in range(3):  # give the running statistics values other than 0 / 1
        head(torch.randn(2, 1, 8, 8, 4))
    head.eval()

    def reference(h, v):
        y = torch.relu(h.conv_in(v))
        z = y
        for br in h.branches:
            z = z + br.bn2(br.conv2(torch.relu(br.bn1(br.conv1(y)))))
        return h.conv_out(torch.relu(z))

    with torch.no_grad():
        torch.testing.assert_close(head(x), reference(head, x), rtol=1e-5, atol=1e-5)
        first = head.branches[0]._folded()
        head(x)
        assert head.branches[0]._folded() is first  # cached
        with torch.inference_mode():
            head(x)
        assert head.branches[0]._folded() is first
        head.branches[0].conv1.weight.add_(0.1)  # in place, as an optimiser step
        torch.testing.assert_close(head(x), reference(head, x), rtol=1e-5, atol=1e-5)
        assert head.branches[0]._folded() is not first
        other = SegmentationHead3d(5)
        head.load_state_dict(other.state_dict())
        torch.testing.assert_close(head(x), reference(head, x), rtol=1e-5, atol=1e-5)
        head.double()
        torch.testing.assert_close(head(x.double()), reference(head, x.double()), rtol=1e-9, atol=1e-9)
    # weights moved inside inference mode have no version counter: folded at every call, still right
    with torch.inference_mode():
        head.float()
        torch.testing.assert_close(head(x), reference(head, x), rtol=1e-5, atol=1e-5)
    # the cached fold is exactly the per-call fold (bit for bit: the rows measured before it stay reproducible)
    head = SegmentationHead3d(5).eval()
    with torch.no_grad():
        br = head.branches[1]
        (w1, b1), (w2, b2) = br._folded()
        from agrnav.perception.blocks import _fold_bn

        assert torch.equal(w1, _fold_bn(br.conv1, br.bn1)[0]) and torch.equal(b2, _fold_bn(br.conv2, br.bn2)[1])
    # folded inside inference mode, used outside it with gradients on the input
    with torch.inference_mode():
        head(x)
    xg = x.clone().requires_grad_(True)
    head(xg).sum().backward()
    assert xg.grad is not None and torch.isfinite(xg.grad).all()
