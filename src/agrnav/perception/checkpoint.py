"""Checkpoints: `model.safetensors` (weights, never pickle) + `config.yaml` (how to rebuild them).

docs/CONTRACTS.md ("Conventions") and docs/bad_inputs.md row 12: loading is strict. Missing or unexpected keys and
shape mismatches raise CheckpointMismatchError listing every one of them; a checkpoint for another
architecture or another grid than the one asked for, a corrupt weights file (a pickle renamed to
.safetensors included: it is never unpickled) or a bad config raise a typed error naming the file.

config.yaml layout (format_version 1):

    format: agrnav-checkpoint
    format_version: 1
    model_name: sconet           # a name of agrnav.perception.registry
    model_kwargs: {grid_z: 16}   # build_model(model_name, **model_kwargs) rebuilds the architecture;
                                 # in_channels: 2 here for an occupancy + observed-free model (absent: 1)
    num_classes: 20
    grid_shape: [64, 64, 16]     # voxels of the window the model was trained on
    voxel_m: 0.2
    extra: {...}                 # free-form: the resolved training config, data, metrics ...
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import yaml
from torch import nn

from agrnav.errors import BadArgumentError, BadInputFileError, CheckpointMismatchError
from agrnav.perception.registry import build_model

WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.yaml"
FORMAT = "agrnav-checkpoint"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class CheckpointConfig:
    """What config.yaml says about a checkpoint."""

    model_name: str
    model_kwargs: dict = field(default_factory=dict)
    num_classes: int = 20
    grid_shape: tuple[int, int, int] = (64, 64, 16)
    voxel_m: float = 0.2
    extra: dict = field(default_factory=dict)

    @property
    def in_channels(self) -> int:
        """Input channels of the model: model_kwargs['in_channels'], 1 when absent (every checkpoint
        written before the field existed, and the paper's occupancy-only form)."""
        return int(self.model_kwargs.get("in_channels", 1))

    def to_dict(self) -> dict:
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "model_name": self.model_name,
                "model_kwargs": dict(self.model_kwargs), "num_classes": int(self.num_classes),
                "grid_shape": [int(n) for n in self.grid_shape], "voxel_m": float(self.voxel_m),
                "extra": _plain(self.extra)}


def _plain(value: Any) -> Any:
    """YAML-safe copy: tuples become lists, numpy/torch scalars become Python numbers."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", 0) == 0:
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def _grid_from(grid_shape: Any, voxel_m: Any, extra: dict) -> tuple[tuple[int, int, int], float]:
    """The grid from the explicit arguments, else extra['grid_shape'/'voxel_m'], else extra['grid']."""
    grid = extra.get("grid")
    if isinstance(grid, dict):
        grid_shape = grid_shape if grid_shape is not None else grid.get("shape")
        voxel_m = voxel_m if voxel_m is not None else grid.get("voxel_m")
    grid_shape = grid_shape if grid_shape is not None else extra.get("grid_shape")
    voxel_m = voxel_m if voxel_m is not None else extra.get("voxel_m")
    try:
        shape = tuple(int(n) for n in grid_shape)
    except TypeError:
        shape = ()
    if len(shape) != 3 or min(shape) < 1:
        raise BadArgumentError(f"save_checkpoint grid_shape: expected 3 positive ints (argument, "
                               f"extra_config['grid_shape'] or extra_config['grid']['shape']), found {grid_shape!r}")
    if not isinstance(voxel_m, (int, float)) or isinstance(voxel_m, bool) or not voxel_m > 0:
        raise BadArgumentError(f"save_checkpoint voxel_m: expected a number > 0, found {voxel_m!r}")
    return shape, float(voxel_m)


def _state_mismatch(expected: dict[str, torch.Tensor], found: dict[str, torch.Tensor]) -> list[str]:
    """Human-readable list of every key / shape difference between two state dicts."""
    problems = []
    missing = sorted(set(expected) - set(found))
    unexpected = sorted(set(found) - set(expected))
    if missing:
        problems.append(f"missing keys {missing}")
    if unexpected:
        problems.append(f"unexpected keys {unexpected}")
    shapes = [f"{k}: expected {tuple(expected[k].shape)}, found {tuple(found[k].shape)}"
              for k in sorted(set(expected) & set(found)) if expected[k].shape != found[k].shape]
    if shapes:
        problems.append("shape mismatches [" + "; ".join(shapes) + "]")
    return problems


def _check_grid_fits(model: nn.Module, grid_shape: tuple[int, int, int], where: str) -> None:
    grid_z = getattr(model, "grid_z", None)
    if grid_z is not None and grid_z != grid_shape[2]:
        raise CheckpointMismatchError(f"{where}: the model's grid_z is {grid_z} but grid_shape is "
                                      f"{list(grid_shape)}; expected grid_shape[2] == grid_z")


def save_checkpoint(directory: str | os.PathLike, model: nn.Module, model_name: str,
                    model_kwargs: dict | None = None, extra_config: dict | None = None, *,
                    grid_shape: tuple[int, int, int] | None = None, voxel_m: float | None = None,
                    builder: Callable[..., nn.Module] = build_model) -> Path:
    """Write `model`'s weights and the config that rebuilds it into `directory` (created if needed).

    The grid comes from `grid_shape`/`voxel_m`, or else from `extra_config` (keys `grid_shape` and
    `voxel_m`, or `grid` = a GridSpec.to_dict()). Before anything is written the model is checked
    against `builder(model_name, **model_kwargs)` (the model registry's `build_model`; the fine head
    passes its own), so a saved checkpoint always loads.
    Files are written to temporaries and renamed, so a crash never leaves a half-written pair.
    Returns the directory.
    """
    from safetensors.torch import save_file

    kwargs = dict(model_kwargs or {})
    extra = dict(extra_config or {})
    shape, voxel = _grid_from(grid_shape, voxel_m, extra)
    reference = builder(model_name, **kwargs)
    state = {k: v.detach().to("cpu").contiguous() for k, v in model.state_dict().items()}
    problems = _state_mismatch(reference.state_dict(), state)
    if problems:
        raise CheckpointMismatchError(f"save_checkpoint: the model does not match build_model({model_name!r}, "
                                      f"**{kwargs}): " + "; ".join(problems))
    _check_grid_fits(reference, shape, "save_checkpoint")
    cfg = CheckpointConfig(model_name=model_name, model_kwargs=kwargs, num_classes=int(reference.num_classes),
                           grid_shape=shape, voxel_m=voxel, extra=extra)
    try:
        config_text = yaml.safe_dump(cfg.to_dict(), sort_keys=False)
    except yaml.YAMLError as e:
        raise BadArgumentError(f"save_checkpoint extra_config: expected plain YAML-safe values (dicts, lists, "
                               f"numbers, strings), found something else: {e}") from None
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    tmp_w, tmp_c = out / (WEIGHTS_FILE + ".tmp"), out / (CONFIG_FILE + ".tmp")
    save_file(state, str(tmp_w), metadata={"format": FORMAT, "model_name": model_name})
    tmp_c.write_text(config_text)
    os.replace(tmp_w, out / WEIGHTS_FILE)
    os.replace(tmp_c, out / CONFIG_FILE)
    return out


def read_checkpoint_config(directory: str | os.PathLike) -> CheckpointConfig:
    """Parse and validate `directory/config.yaml`; every defect names the file."""
    path = Path(directory) / CONFIG_FILE
    if not Path(directory).is_dir():
        raise BadInputFileError(f"{directory}: checkpoint directory not found")
    if not path.is_file():
        raise BadInputFileError(f"{path}: checkpoint config not found (expected {CONFIG_FILE} beside {WEIGHTS_FILE})")
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise BadInputFileError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(data, dict):
        raise BadInputFileError(f"{path}: expected a mapping, found {type(data).__name__}")
    if data.get("format") != FORMAT or data.get("format_version") != FORMAT_VERSION:
        raise BadInputFileError(f"{path}: expected format {FORMAT!r} version {FORMAT_VERSION}, found "
                                f"{data.get('format')!r} version {data.get('format_version')!r}")
    known = {"format", "format_version", "model_name", "model_kwargs", "num_classes", "grid_shape", "voxel_m",
             "extra"}
    unknown = sorted(set(data) - known)
    missing = sorted({"model_name", "num_classes", "grid_shape", "voxel_m"} - set(data))
    if unknown or missing:
        raise BadInputFileError(f"{path}: expected keys {sorted(known)}, found unknown {unknown}, missing {missing}")
    name, kwargs, extra = data["model_name"], data.get("model_kwargs") or {}, data.get("extra") or {}
    shape = data["grid_shape"]
    if not isinstance(name, str) or not isinstance(kwargs, dict) or not isinstance(extra, dict):
        raise BadInputFileError(f"{path}: expected model_name a string and model_kwargs, extra mappings, found "
                                f"{name!r}, {kwargs!r}, {type(extra).__name__}")
    if not (isinstance(shape, list) and len(shape) == 3 and all(isinstance(n, int) and n > 0 for n in shape)):
        raise BadInputFileError(f"{path}: grid_shape: expected 3 positive ints, found {shape!r}")
    voxel = data["voxel_m"]
    if not isinstance(voxel, (int, float)) or isinstance(voxel, bool) or not voxel > 0:
        raise BadInputFileError(f"{path}: voxel_m: expected a number > 0, found {voxel!r}")
    ncls = data["num_classes"]
    if not isinstance(ncls, int) or isinstance(ncls, bool) or ncls < 2:
        raise BadInputFileError(f"{path}: num_classes: expected an int >= 2, found {ncls!r}")
    return CheckpointConfig(model_name=name, model_kwargs=kwargs, num_classes=ncls, grid_shape=tuple(shape),
                            voxel_m=float(voxel), extra=extra)


def load_checkpoint(directory: str | os.PathLike, device: str | torch.device = "cpu", *,
                    expect_model: str | None = None,
                    expect_grid_shape: tuple[int, int, int] | None = None,
                    builder: Callable[..., nn.Module] = build_model) -> tuple[nn.Module, CheckpointConfig]:
    """Rebuild the model of `directory`, load its weights strictly, move it to `device`, eval mode.

    `expect_model` / `expect_grid_shape`: refuse (CheckpointMismatchError) a checkpoint of another
    architecture or grid than the caller needs. Returns (model, config).
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    cfg = read_checkpoint_config(directory)
    cpath = Path(directory) / CONFIG_FILE
    if expect_model is not None and cfg.model_name != expect_model:
        raise CheckpointMismatchError(f"{cpath}: model_name: expected {expect_model!r}, found {cfg.model_name!r}")
    if expect_grid_shape is not None and tuple(cfg.grid_shape) != tuple(int(n) for n in expect_grid_shape):
        raise CheckpointMismatchError(f"{cpath}: grid_shape: expected {list(expect_grid_shape)}, "
                                      f"found {list(cfg.grid_shape)}")
    try:
        model = builder(cfg.model_name, **cfg.model_kwargs)
    except (BadArgumentError, ValueError) as e:
        raise CheckpointMismatchError(f"{cpath}: cannot rebuild model {cfg.model_name!r} with "
                                      f"model_kwargs {cfg.model_kwargs}: {e}") from None
    if int(model.num_classes) != cfg.num_classes:
        raise CheckpointMismatchError(f"{cpath}: num_classes: config says {cfg.num_classes}, the model built from "
                                      f"model_kwargs has {model.num_classes}")
    _check_grid_fits(model, cfg.grid_shape, str(cpath))

    wpath = Path(directory) / WEIGHTS_FILE
    if not wpath.is_file():
        raise BadInputFileError(f"{wpath}: checkpoint weights not found")
    try:
        state = load_file(str(wpath), device="cpu")
    except (SafetensorError, OSError, ValueError, RuntimeError) as e:
        raise BadInputFileError(
            f"{wpath}: not a valid safetensors file (corrupt, truncated or a pickle?): {e}") from None
    problems = _state_mismatch(model.state_dict(), state)
    if problems:
        raise CheckpointMismatchError(f"{wpath}: weights do not fit model {cfg.model_name!r} "
                                      f"(model_kwargs {cfg.model_kwargs}): " + "; ".join(problems))
    model.load_state_dict(state, strict=True)
    return model.to(device).eval(), cfg
