"""ONNX export of a trained network, e.g. for TensorRT on a Jetson.

`export_onnx(source, grid, out_path, opset)` traces the model with the TorchScript-based
torch.onnx exporter (dynamo=False: it needs no onnxscript and handles the einsum-based criss-cross
attention) for one fixed grid; the batch axis stays dynamic. `onnx_max_abs_diff` runs the file in
onnxruntime and returns the largest logit difference to PyTorch on a random occupancy grid (the
test requires <= 1e-4). onnx/onnxruntime are the optional `export` extra and are imported lazily.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn

from agrnav.errors import BadArgumentError
from agrnav.perception.checkpoint import load_checkpoint


def _resolve(source: str | os.PathLike | nn.Module, grid: Sequence[int] | None) -> tuple[nn.Module, tuple]:
    if isinstance(source, nn.Module):
        model = source
        if grid is None:
            raise BadArgumentError("grid: expected X Y Z when exporting a module (no checkpoint to read it from), "
                                   "found None")
    else:
        model, cfg = load_checkpoint(source, "cpu")
        grid = tuple(cfg.grid_shape) if grid is None else grid
    shape = tuple(int(n) for n in grid)
    if len(shape) != 3 or min(shape) < 1:
        raise BadArgumentError(f"grid: expected 3 positive ints X Y Z, found {list(grid)}")
    return model, shape


def export_onnx(source: str | os.PathLike | nn.Module, grid: Sequence[int] | None, out_path: str | os.PathLike,
                opset: int = 17) -> Path:
    """Write `source` (a checkpoint directory or a module) as ONNX for input [B, in_channels, X, Y, Z] = `grid`.

    Input name "occupancy" (float32 [B,in_channels,X,Y,Z]: channel 0 occupied, channel 1 observed free
    for a 2-channel model), output name "logits" ([B,C,X,Y,Z]); B is dynamic.
    `grid` None takes the checkpoint's grid. The module is exported in eval mode on the CPU; the
    caller's module is deep-copied, never changed. Returns the written path.
    """
    import copy

    model, shape = _resolve(source, grid)
    model = copy.deepcopy(model).to("cpu").eval()
    x = torch.zeros(1, int(getattr(model, "in_channels", 1)), *shape)
    with torch.no_grad():
        model(x)  # a wrong grid fails here with the model's own message, before the exporter hides it
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # the input-shape checks in forward() are Python ints and become constants: expected, as
        # the graph is exported for this grid only
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(model, (x,), str(out), input_names=["occupancy"], output_names=["logits"],
                          dynamic_axes={"occupancy": {0: "batch"}, "logits": {0: "batch"}},
                          opset_version=opset, dynamo=False)
    return out


def onnx_max_abs_diff(onnx_path: str | os.PathLike, model: nn.Module, x: torch.Tensor | None = None,
                      seed: int = 0) -> float:
    """max |logits_onnxruntime - logits_torch| on `x` (default: a random ~30 % occupied grid of the
    ONNX input's shape, batch 1)."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    if x is None:
        dims = sess.get_inputs()[0].shape  # ['batch', in_channels, X, Y, Z]
        rng = np.random.default_rng(seed)
        x = torch.from_numpy((rng.random((1, *dims[1:])) < 0.3).astype(np.float32))
    (ort_out,) = sess.run(["logits"], {"occupancy": x.numpy().astype(np.float32)})
    model = model.eval()
    with torch.no_grad():
        ref = model(x).numpy()
    return float(np.abs(ort_out - ref).max())
