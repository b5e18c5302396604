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
