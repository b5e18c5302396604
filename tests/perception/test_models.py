"""Every registered model: shapes, gradients, parameter counts pinned to docs/facts.md, bad inputs."""

import numpy as np
import pytest
import torch

from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.perception import build_model, model_names
from agrnav.perception.sconet import SCONet, SCONetConfig


def n_params(m):
    return sum(p.numel() for p in m.parameters())


def test_registry_names():
    assert model_names() == sorted(["sconet", "sconet_no_dsc", "sconet_no_cca", "sconet_no_mvit", "lmscnet_ss",
                                    "opnet"])


@pytest.mark.parametrize("name", model_names())
@pytest.mark.parametrize("grid", [(8, 8, 16), (16, 8, 32), (8, 24, 16)])
def test_every_model_shapes_and_finite_gradients(name, grid):
    torch.manual_seed(0)
    kwargs = {} if name == "opnet" else {"grid_z": grid[2]}
    model = build_model(name, **kwargs)
    x = (torch.rand(1, 1, *grid) > 0.7).float()
    logits = model(x)
    expected_c = 2 if name == "opnet" else 20
    assert logits.shape == (1, expected_c, *grid)
    assert logits.dtype == torch.float32
    logits.logsumexp(1).mean().backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0


def test_opnet_any_shape():
    model = build_model("opnet")
    assert model(torch.zeros(1, 1, 9, 6, 7)).shape == (1, 2, 9, 6, 7)


def test_parameter_counts_at_256x256x32():
    counts = {name: n_params(build_model(name)) for name in model_names() if name != "opnet"}
    # docs/facts.md section 2: LMSCNet-SS 348,044 = encoder 221,632 + decoder 111,384 + head 15,028
    assert counts["lmscnet_ss"] == 348_044
    # SCONet = separable encoder 28,176 + decoder 111,384 + head 15,028 + CCA 8,101
    #          + MobileViT-v2 at 4 channels (5 + 3*20 = 65) and at 8 channels (9 + 3*72 = 225)
    assert counts["sconet"] == 28_176 + 111_384 + 15_028 + 8_101 + 65 + 225 == 162_979
    assert counts["sconet_no_dsc"] == 162_979 - 28_176 + 221_632
    assert counts["sconet_no_cca"] == 162_979 - 8_101
    assert counts["sconet_no_mvit"] == 162_979 - 290
    assert n_params(build_model("opnet")) == 85_186


def test_sconet_part_shares():
    m = SCONet(SCONetConfig())
    enc = sum(n_params(getattr(m, n)) for n in ("enc1", "enc2", "enc4", "enc8"))
    assert enc == 28_176
    assert n_params(m.cca) == 8_101
    assert n_params(m.head) == 15_028
    dec = n_params(m) - enc - n_params(m.cca) - n_params(m.head) - n_params(m.mvit8) - n_params(m.mvit4)
    assert dec == 111_384


def test_grid_height_changes_only_first_and_last_2d_convs():
    a, b = build_model("sconet", grid_z=32), build_model("sconet", grid_z=16)
    diff = {k for k, v in a.state_dict().items() if b.state_dict()[k].shape != v.shape}
    assert diff == {"enc1.conv1.depthwise.weight", "enc1.conv1.pointwise.weight", "conv1_1.weight",
                    "conv1_1.bias"}


@pytest.mark.parametrize("shape", [(1, 1, 12, 16, 8), (1, 1, 16, 16, 7), (1, 16, 16, 8), (1, 2, 16, 16, 8)])
def test_bad_input_shapes_raise(shape):
    model = build_model("sconet", grid_z=8)
    with pytest.raises(BadArgumentError, match="expected"):
        model(torch.zeros(*shape))


def test_bad_model_names_and_kwargs():
    with pytest.raises(BadArgumentError, match="sconet"):
        build_model("sconnet")
    with pytest.raises(BadConfigError, match="unknown key"):
        build_model("sconet", grid=32)
    with pytest.raises(BadArgumentError, match="fixed"):
        build_model("lmscnet_ss", dsc=True)
    with pytest.raises(BadArgumentError, match="fixed"):
        build_model("sconet_no_cca", cca=True)
    with pytest.raises(BadConfigError, match="expected int"):
        build_model("sconet", grid_z="16")


def _iou(pred: np.ndarray, target: np.ndarray) -> float:
    return float((pred & target).sum() / max((pred | target).sum(), 1))


def test_overfit_one_frame():
    """One 32x32x8 frame: occupancy completion IoU > 0.9 after 60 Adam steps, with the trainer's CPU
    convolutions (training.train.accelerate_conv3d_for_cpu: same parameters and outputs, a fast
    backward for the dilated head): ~16 s on one core of this machine while it trained a model."""
    from agrnav.training.train import accelerate_conv3d_for_cpu

    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    target = np.zeros((32, 32, 8), dtype=np.int64)
    target[:, :, 0] = 9  # road floor
    for _ in range(6):  # pillars (pole) and boxes (car)
        i, j = rng.integers(2, 28, size=2)
        target[i:i + 3, j:j + 3, 1:int(rng.integers(3, 8))] = int(rng.choice([13, 18]))
    visible = (target > 0) & (rng.random(target.shape) < 0.6)  # a partial observation
    model = build_model("sconet", grid_z=8)
    assert accelerate_conv3d_for_cpu(model) == 4  # the head's dilated convs (d = 2, 3), two per branch
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    x = torch.from_numpy(visible.astype(np.float32))[None, None]
    y = torch.from_numpy(target)[None]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # on this 2-core machine one thread trains 2-3x faster than two under load
    try:
        for _ in range(60):
            opt.zero_grad()
            loss = torch.nn.functional.cross_entropy(model(x), y)
            loss.backward()
            opt.step()
    finally:
        torch.set_num_threads(threads)
    model.eval()
    with torch.no_grad():
        pred = model(x).argmax(1)[0].numpy()
    assert _iou(pred > 0, target > 0) > 0.9


# ----- in_channels (2 = occupancy + observed free, our extension) --------------------------------------
FIRST_CONV = {"sconet": ("enc1.conv1.depthwise.weight", "enc1.conv1.pointwise.weight"),
              "sconet_no_cca": ("enc1.conv1.depthwise.weight", "enc1.conv1.pointwise.weight"),
              "sconet_no_mvit": ("enc1.conv1.depthwise.weight", "enc1.conv1.pointwise.weight"),
              "sconet_no_dsc": ("enc1.conv1.weight",), "lmscnet_ss": ("enc1.conv1.weight",),
              "opnet": ("enc1.conv1.weight",)}


def _kw(name, z, **extra):
    return {**({} if name == "opnet" else {"grid_z": z}), **extra}


@pytest.mark.parametrize("name", model_names())
def test_two_channel_models_run_and_the_free_channel_gets_gradients(name):
    torch.manual_seed(0)
    model = build_model(name, **_kw(name, 8, in_channels=2))
    assert model.in_channels == 2
    x = (torch.rand(2, 2, 16, 8, 8) > 0.6).float()
    logits = model(x)
    assert logits.shape == (2, 2 if name == "opnet" else 20, 16, 8, 8)
    logits.logsumexp(1).mean().backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    # the weights that read the second channel learn: the free channel reaches the loss
    first = dict(model.named_parameters())[FIRST_CONV[name][-1]].grad
    second_half = first[:, 1] if name == "opnet" else first[:, 8:]
    assert float(second_half.abs().sum()) > 0


@pytest.mark.parametrize("name", model_names())
def test_in_channels_1_is_the_default_network(name):
    """Explicit in_channels=1 builds the default network: same names, shapes, initial values, outputs."""
    torch.manual_seed(3)
    default = build_model(name, **_kw(name, 8))
    torch.manual_seed(3)
    explicit = build_model(name, **_kw(name, 8, in_channels=1))
    a, b = default.state_dict(), explicit.state_dict()
    assert list(a) == list(b)
    assert all(torch.equal(a[k], b[k]) for k in a)
    x = (torch.rand(1, 1, 16, 8, 8) > 0.6).float()
    with torch.no_grad():
        assert torch.equal(default.eval()(x), explicit.eval()(x))


@pytest.mark.parametrize("name", model_names())
def test_two_channels_widen_only_the_first_conv(name):
    z = 8
    one, two = build_model(name, **_kw(name, z)), build_model(name, **_kw(name, z, in_channels=2))
    s1, s2 = one.state_dict(), two.state_dict()
    assert list(s1) == list(s2)
    diff = {k for k in s1 if s1[k].shape != s2[k].shape}
    assert diff == set(FIRST_CONV[name])
    for k in diff:  # the input-channel axis (dim 1, or dim 0 of a depthwise conv) doubles
        axis = 0 if "depthwise" in k else 1
        assert s2[k].shape[axis] == 2 * s1[k].shape[axis]
        assert s2[k].shape[:axis] + s2[k].shape[axis + 1:] == s1[k].shape[:axis] + s1[k].shape[axis + 1:]
    c1 = 8 if name == "opnet" else 32
    # extra parameters: one more input channel (opnet, 3x3x3) or Z more 2D channels
    extra = {"opnet": c1 * 27, "lmscnet_ss": c1 * z * 9, "sconet_no_dsc": c1 * z * 9}.get(name, z * (9 + c1))
    assert n_params(two) - n_params(one) == extra


@pytest.mark.parametrize("name", ["sconet", "lmscnet_ss"])
def test_height_as_channels_order_is_channel_major(name):
    """The 2D U-Net's input channel c * Z + z holds input channel c at height z."""
    z = 8
    model = build_model(name, grid_z=z, in_channels=2).eval()
    seen = []
    model.enc1.register_forward_pre_hook(lambda mod, args: seen.append(args[0].detach().clone()))
    x = torch.rand(2, 2, 16, 8, z)
    with torch.no_grad():
        model(x)
    (h,) = seen
    assert h.shape == (2, 2 * z, 16, 8)
    for c in range(2):
        for k in range(z):
            assert torch.equal(h[:, c * z + k], x[:, c, :, :, k])


def _embed_first_conv(one, two, name):
    """Copy `one`'s weights into `two`, the first conv reading channel 0 exactly as `one` does and
    ignoring channel 1 (its weights zero, or for a depthwise conv its pointwise columns zero)."""
    s1, s2 = one.state_dict(), two.state_dict()
    out = {}
    for k, v in s2.items():
        if s1[k].shape == v.shape:
            out[k] = s1[k]
            continue
        w = torch.zeros_like(v)
        if "depthwise" in k:
            w[: s1[k].shape[0]] = s1[k]
            w[s1[k].shape[0]:] = torch.randn_like(w[s1[k].shape[0]:])  # any value: its output is not read
        else:
            w[:, : s1[k].shape[1]] = s1[k]
        out[k] = w
    two.load_state_dict(out, strict=True)


@pytest.mark.parametrize("name", ["sconet", "sconet_no_dsc", "lmscnet_ss", "opnet"])
def test_two_channel_net_that_ignores_free_equals_the_one_channel_net(name):
    torch.manual_seed(1)
    one = build_model(name, **_kw(name, 8)).eval()
    two = build_model(name, **_kw(name, 8, in_channels=2)).eval()
    _embed_first_conv(one, two, name)
    occ = (torch.rand(1, 1, 16, 8, 8) > 0.6).float()
    free = (torch.rand(1, 1, 16, 8, 8) > 0.5).float()
    with torch.no_grad():
        ref = one(occ)
        np.testing.assert_allclose(two(torch.cat([occ, free], 1)).numpy(), ref.numpy(), rtol=1e-5, atol=1e-5)
        # and the channel that is read is channel 0: swapping the two changes the output
        assert not torch.allclose(two(torch.cat([free, occ], 1)), ref, atol=1e-3)


@pytest.mark.parametrize("name", ["sconet", "lmscnet_ss", "opnet"])
def test_wrong_channel_count_names_expected_and_found(name):
    two = build_model(name, **_kw(name, 8, in_channels=2))
    with pytest.raises(BadArgumentError, match=r"expected a tensor \[B, 2, X, Y, Z\].*found shape \(1, 1, 16, 8, 8\)"):
        two(torch.zeros(1, 1, 16, 8, 8))
    one = build_model(name, **_kw(name, 8))
    with pytest.raises(BadArgumentError, match=r"expected a tensor \[B, 1, X, Y, Z\].*found shape \(1, 2, 16, 8, 8\)"):
        one(torch.zeros(1, 2, 16, 8, 8))


@pytest.mark.parametrize("name", ["sconet", "lmscnet_ss", "opnet"])
def test_bad_in_channels_is_a_config_error(name):
    with pytest.raises(BadConfigError, match=r"in_channels: expected >= 1, found 0"):
        build_model(name, **_kw(name, 8, in_channels=0))
