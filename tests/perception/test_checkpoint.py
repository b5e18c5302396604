"""Checkpoint round trip and every refusal of docs/bad_inputs.md row 12."""

import pickle

import pytest
import torch
import yaml

from agrnav.errors import BadArgumentError, BadInputFileError, CheckpointMismatchError
from agrnav.grid import GridSpec
from agrnav.perception import build_model, load_checkpoint, save_checkpoint
from agrnav.perception.checkpoint import CONFIG_FILE, WEIGHTS_FILE


def _model(name="sconet", **kw):
    torch.manual_seed(0)
    m = build_model(name, **kw)
    # non-trivial buffers and gamma, so that the round trip is not just "init == init"
    with torch.no_grad():
        for p in m.parameters():
            p.add_(torch.randn_like(p) * 0.01)
    m.train()
    m(torch.rand(2, 1, 16, 16, kw.get("grid_z", 16)))  # updates BN running stats
    return m.eval()


@pytest.fixture
def saved(tmp_path):
    m = _model(grid_z=8)
    save_checkpoint(tmp_path / "ck", m, "sconet", {"grid_z": 8}, {"train": {"epochs": 3, "lr": 1e-3}},
                    grid_shape=(16, 16, 8), voxel_m=0.2)
    return tmp_path / "ck", m


def test_round_trip_identical_outputs(saved):
    d, m = saved
    m2, cfg = load_checkpoint(d)
    assert not m2.training
    assert cfg.model_name == "sconet" and cfg.model_kwargs == {"grid_z": 8}
    assert cfg.grid_shape == (16, 16, 8) and cfg.voxel_m == 0.2 and cfg.num_classes == 20
    assert cfg.extra == {"train": {"epochs": 3, "lr": 1e-3}}
    for k, v in m.state_dict().items():
        assert torch.equal(v, m2.state_dict()[k]), k
    x = (torch.rand(1, 1, 16, 16, 8) > 0.5).float()
    with torch.no_grad():
        assert torch.equal(m(x), m2(x))


def test_grid_from_extra_config(tmp_path):
    m = _model("opnet")
    grid = GridSpec.centered((0, 0, -0.2), 0.2, (64, 64, 16))
    save_checkpoint(tmp_path, m, "opnet", {}, {"grid": grid.to_dict()})
    _, cfg = load_checkpoint(tmp_path)
    assert cfg.grid_shape == (64, 64, 16) and cfg.voxel_m == 0.2 and cfg.num_classes == 2
    save_checkpoint(tmp_path / "b", m, "opnet", None, {"grid_shape": [8, 8, 4], "voxel_m": 0.1})
    assert load_checkpoint(tmp_path / "b")[1].grid_shape == (8, 8, 4)


def test_save_refuses_inconsistent_inputs(tmp_path):
    m = _model(grid_z=8)
    with pytest.raises(BadArgumentError, match="grid_shape"):
        save_checkpoint(tmp_path, m, "sconet", {"grid_z": 8}, {})
    with pytest.raises(CheckpointMismatchError, match="grid_z"):
        save_checkpoint(tmp_path, m, "sconet", {"grid_z": 8}, grid_shape=(16, 16, 16), voxel_m=0.2)
    with pytest.raises(CheckpointMismatchError, match="shape mismatches"):
        save_checkpoint(tmp_path, m, "sconet", {"grid_z": 16}, grid_shape=(16, 16, 16), voxel_m=0.2)
    with pytest.raises(CheckpointMismatchError, match="unexpected keys"):
        save_checkpoint(tmp_path, m, "sconet_no_cca", {"grid_z": 8}, grid_shape=(16, 16, 8), voxel_m=0.2)
    with pytest.raises(BadArgumentError, match="extra_config"):
        save_checkpoint(tmp_path, m, "sconet", {"grid_z": 8}, {"obj": object()}, grid_shape=(16, 16, 8), voxel_m=0.2)
    assert not (tmp_path / WEIGHTS_FILE).exists()


def test_missing_and_unexpected_keys_are_listed(saved):
    from safetensors.torch import load_file, save_file

    d, _ = saved
    state = load_file(str(d / WEIGHTS_FILE))
    del state["cca.gamma"]
    state["extra.weight"] = torch.zeros(3)
    state["head.conv_out.bias"] = torch.zeros(7)
    save_file(state, str(d / WEIGHTS_FILE))
    with pytest.raises(CheckpointMismatchError) as e:
        load_checkpoint(d)
    msg = str(e.value)
    assert "missing keys ['cca.gamma']" in msg
    assert "unexpected keys ['extra.weight']" in msg
    assert "head.conv_out.bias: expected (20,), found (7,)" in msg


def test_another_architecture_or_grid_is_refused(saved):
    d, _ = saved
    with pytest.raises(CheckpointMismatchError, match="expected 'opnet', found 'sconet'"):
        load_checkpoint(d, expect_model="opnet")
    with pytest.raises(CheckpointMismatchError, match=r"grid_shape: expected \[64, 64, 16\]"):
        load_checkpoint(d, expect_grid_shape=(64, 64, 16))
    # config edited to claim another architecture: the weights do not fit it
    cfg = yaml.safe_load((d / CONFIG_FILE).read_text())
    cfg["model_name"] = "lmscnet_ss"
    (d / CONFIG_FILE).write_text(yaml.safe_dump(cfg))
    with pytest.raises(CheckpointMismatchError, match="weights do not fit model 'lmscnet_ss'"):
        load_checkpoint(d)


def test_wrong_num_classes_is_refused(saved):
    d, _ = saved
    cfg = yaml.safe_load((d / CONFIG_FILE).read_text())
    cfg["num_classes"] = 2
    (d / CONFIG_FILE).write_text(yaml.safe_dump(cfg))
    with pytest.raises(CheckpointMismatchError, match="num_classes"):
        load_checkpoint(d)
    cfg["num_classes"] = 2
    cfg["model_kwargs"] = {"grid_z": 8, "num_classes": 2}
    (d / CONFIG_FILE).write_text(yaml.safe_dump(cfg))
    with pytest.raises(CheckpointMismatchError, match=r"head.conv_out.weight: expected \(2, 8, 3, 3, 3\)"):
        load_checkpoint(d)


def test_corrupt_and_pickled_weights_are_refused(saved):
    d, m = saved
    raw = (d / WEIGHTS_FILE).read_bytes()
    (d / WEIGHTS_FILE).write_bytes(raw[: len(raw) // 2])
    with pytest.raises(BadInputFileError, match="not a valid safetensors file"):
        load_checkpoint(d)
    # a pickle under the safetensors name is never unpickled
    (d / WEIGHTS_FILE).write_bytes(pickle.dumps(m.state_dict()))
    with pytest.raises(BadInputFileError, match=WEIGHTS_FILE):
        load_checkpoint(d)
    (d / WEIGHTS_FILE).unlink()
    with pytest.raises(BadInputFileError, match="weights not found"):
        load_checkpoint(d)


@pytest.mark.parametrize("edit, match", [
    (lambda c: c.pop("grid_shape"), "missing"),
    (lambda c: c.update(colour="red"), "unknown"),
    (lambda c: c.update(format_version=99), "version"),
    (lambda c: c.update(grid_shape=[16, 16]), "grid_shape"),
    (lambda c: c.update(voxel_m=-1), "voxel_m"),
])
def test_bad_config_names_the_file(saved, edit, match):
    d, _ = saved
    cfg = yaml.safe_load((d / CONFIG_FILE).read_text())
    edit(cfg)
    (d / CONFIG_FILE).write_text(yaml.safe_dump(cfg))
    with pytest.raises(BadInputFileError, match=match) as e:
        load_checkpoint(d)
    assert CONFIG_FILE in str(e.value)


def test_missing_directory_and_unknown_model(tmp_path, saved):
    with pytest.raises(BadInputFileError, match="not found"):
        load_checkpoint(tmp_path / "nope")
    d, _ = saved
    (d / CONFIG_FILE).write_text(":\n  - [unclosed")
    with pytest.raises(BadInputFileError, match="YAML"):
        load_checkpoint(d)
    cfg = {"format": "agrnav-checkpoint", "format_version": 1, "model_name": "resnet", "model_kwargs": {},
           "num_classes": 20, "grid_shape": [16, 16, 8], "voxel_m": 0.2}
    (d / CONFIG_FILE).write_text(yaml.safe_dump(cfg))
    with pytest.raises(CheckpointMismatchError, match="resnet"):
        load_checkpoint(d)


@pytest.mark.parametrize("name,kwargs", [("sconet", {"grid_z": 8}), ("lmscnet_ss", {"grid_z": 8}), ("opnet", {})])
def test_two_channel_round_trip_and_one_channel_default(tmp_path, name, kwargs):
    torch.manual_seed(0)
    m = build_model(name, **kwargs, in_channels=2).eval()
    save_checkpoint(tmp_path / "two", m, name, {**kwargs, "in_channels": 2}, grid_shape=(16, 16, 8), voxel_m=0.2)
    assert yaml.safe_load((tmp_path / "two" / CONFIG_FILE).read_text())["model_kwargs"]["in_channels"] == 2
    m2, cfg = load_checkpoint(tmp_path / "two")
    assert cfg.in_channels == 2 and m2.in_channels == 2
    x = (torch.rand(1, 2, 16, 16, 8) > 0.5).float()
    with torch.no_grad():
        assert torch.equal(m(x), m2(x))
    # a 2-channel model saved as 1-channel does not fit: the first conv's shape is listed
    with pytest.raises(CheckpointMismatchError, match="enc1.conv1"):
        save_checkpoint(tmp_path / "bad", m, name, kwargs, grid_shape=(16, 16, 8), voxel_m=0.2)
    # a config without the field (every checkpoint written before it existed) is 1-channel
    save_checkpoint(tmp_path / "one", build_model(name, **kwargs), name, kwargs, grid_shape=(16, 16, 8), voxel_m=0.2)
    m1, cfg1 = load_checkpoint(tmp_path / "one")
    assert "in_channels" not in cfg1.model_kwargs and cfg1.in_channels == 1 and m1.in_channels == 1
