"""ONNX export: onnxruntime and PyTorch agree to 1e-4 on random inputs."""

import pytest
import torch

from agrnav.errors import BadArgumentError
from agrnav.perception import build_model, save_checkpoint

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from agrnav.training.export import export_onnx, onnx_max_abs_diff  # noqa: E402


def _trained_looking(name, **kw):
    torch.manual_seed(0)
    m = build_model(name, **kw)
    with torch.no_grad():
        for p in m.parameters():
            p.add_(torch.randn_like(p) * 0.05)  # gamma != 0: the attention paths count
    return m.eval()


@pytest.mark.parametrize("name", ["sconet", "opnet"])
def test_onnx_matches_torch(tmp_path, name):
    import onnx

    m = _trained_looking(name, grid_z=8)
    path = export_onnx(m, (16, 24, 8), tmp_path / f"{name}.onnx")
    onnx.checker.check_model(str(path))
    assert onnx_max_abs_diff(path, m) <= 1e-4
    # the batch axis is dynamic
    x = (torch.rand(2, 1, 16, 24, 8) > 0.5).float()
    assert onnx_max_abs_diff(path, m, x) <= 1e-4


def test_export_from_checkpoint_uses_its_grid(tmp_path):
    import onnxruntime as ort

    m = _trained_looking("sconet_no_mvit", grid_z=8)
    save_checkpoint(tmp_path / "ck", m, "sconet_no_mvit", {"grid_z": 8}, grid_shape=(16, 16, 8), voxel_m=0.2)
    path = export_onnx(tmp_path / "ck", None, tmp_path / "out" / "m.onnx")
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert sess.get_inputs()[0].shape[1:] == [1, 16, 16, 8]
    assert onnx_max_abs_diff(path, m) <= 1e-4


def test_export_bad_grid(tmp_path):
    m = build_model("sconet", grid_z=8)
    with pytest.raises(BadArgumentError, match="grid"):
        export_onnx(m, None, tmp_path / "a.onnx")
    with pytest.raises(BadArgumentError, match="Z = grid_z = 8"):
        export_onnx(m, (16, 16, 16), tmp_path / "a.onnx")
    assert not (tmp_path / "a.onnx").exists()
