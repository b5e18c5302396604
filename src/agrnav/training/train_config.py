"""The settings of a scene-completion training run (`TrainConfig`, agrnav.training.train), its presets
(`src/agrnav/presets/*.yaml`) and `load_train_config` (a YAML file or a preset, with `key=value` overrides).
Kept free of torch, as the fine head's settings are (agrnav.training.fine_config)."""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from agrnav.config import from_dict, load_yaml, parse_field_text, preset_names, register_preset, to_dict
from agrnav.errors import BadConfigError

PRESETS_DIR = Path(__file__).resolve().parent.parent / "presets"

#: Fields a resumed run may change; every other field must match the saved config. `out_dir` is where the run is
#: now: a run folder copied or moved elsewhere resumes there (e.g. a copy trained on for more epochs, the original
#: kept). `epochs` may grow because the learning rate decays per epoch (`lr * lr_decay**epoch`), so a run resumed with
#: more epochs is the run that had asked for them from the start.
RESUMABLE_CHANGES = frozenset({"epochs", "max_time_s", "progress", "num_workers", "device", "num_threads", "resume",
                               "tensorboard", "out_dir"})


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on; saved resolved beside its checkpoints."""

    model: str = field(default="sconet", metadata={"help": "registered model name (agrnav.perception.model_names)"})
    model_kwargs: dict[str, Any] = field(
        default_factory=dict,
        metadata={"help": "keyword arguments of build_model; grid_z defaults to grid_shape[2] where the model "
                          "takes it"})
    data_root: str = field(default="data/semantic_kitti",
                           metadata={"help": "dataset root holding sequences/NN/voxels/"})
    train_split: str | None = field(default="train", metadata={"help": "training split name (train, valid, test)"})
    train_sequences: tuple[str, ...] | None = field(
        default=None, metadata={"help": "explicit training sequences; when set they replace train_split"})
    valid_root: str | None = field(
        default=None, metadata={"help": "validation dataset root; null = data_root"})
    valid_split: str | None = field(default="valid", metadata={"help": "validation split name"})
    valid_sequences: tuple[str, ...] | None = field(
        default=None, metadata={"help": "explicit validation sequences; when set they replace valid_split"})
    grid_shape: tuple[int, int, int] = field(default=(256, 256, 32),
                                             metadata={"help": "voxels along x, y, z of every frame"})
    voxel_m: float = field(default=0.2, metadata={"help": "voxel edge in metres (recorded in the checkpoint)"})
    epochs: int = field(default=80, metadata={"help": "number of epochs"})
    batch_size: int = field(default=12, metadata={"help": "frames per step (per process under DDP)"})
    lr: float = field(default=1e-3, metadata={"help": "Adam learning rate"})
    lr_decay: float = field(default=0.98, metadata={"help": "learning-rate factor applied after every epoch"})
    weight_decay: float = field(default=0.0, metadata={"help": "Adam weight decay"})
    class_weights: Literal["semantic_kitti", "train_split", "uniform"] = field(
        default="semantic_kitti",
        metadata={"help": "class-weight counts: SemanticKITTI constants, counted on the training split, or all 1"})
    flip_augment: bool = field(default=True, metadata={"help": "random x and y flips of training frames"})
    select_best_by: Literal["miou", "iou", "miou_above_floor", "iou_above_floor"] = field(
        default="miou", metadata={"help": "validation metric that picks the best checkpoint (the *_above_floor "
                                          "ones leave out the bottom floor_layers z layers)"})
    in_channels: int = field(
        default=1, metadata={"help": "model input channels: 1 = occupancy (the paper), 2 = occupancy and the "
                                     "observed-free .free grid (our extension); written into model_kwargs"})
    unobserved_weight: float = field(
        default=1.0, metadata={"help": "factor on the per-voxel loss of never-observed voxels (the .occluded "
                                       "mask); 1 = the plain class-weighted loss"})
    floor_layers: int = field(
        default=0, metadata={"help": "bottom z layers left out of the *_above_floor validation metrics"})
    amp: Literal["off", "bf16", "auto"] = field(
        default="off",
        metadata={"help": "bf16: the forward pass under torch.autocast(bfloat16), the loss in fp32; off: fp32; "
                          "auto: bf16 where the device computes bf16 natively (a CPU with AVX-512-BF16 or AMX, a "
                          "CUDA GPU with bf16), else off (emulated bf16 on a CPU was 25x slower than fp32 here); the "
                          "run's saved config records which"})
    num_workers: int = field(default=0, metadata={"help": "DataLoader worker processes"})
    seed: int = field(default=0, metadata={"help": "seed of initialisation, shuffling and flips"})
    device: str = field(default="auto", metadata={"help": "cpu, cuda or auto"})
    num_threads: int | None = field(default=None, metadata={"help": "torch CPU threads; null = torch default"})
    out_dir: str = field(default="runs/train", metadata={"help": "output folder (must be new unless resume)"})
    max_steps_per_epoch: int | None = field(
        default=None, metadata={"help": "cap on optimiser steps per epoch (for budgets); null = whole split"})
    max_valid_frames: int | None = field(
        default=None, metadata={"help": "validate on the first N frames only; null = all"})
    max_time_s: float | None = field(
        default=None,
        metadata={"help": "wall-time budget over all runs of out_dir; the epoch in progress stops, is validated "
                          "and saved"})
    progress: bool = field(default=True, metadata={"help": "tqdm progress bars (rank 0 only)"})
    tensorboard: bool = field(
        default=False, metadata={"help": "also write the loss, lr and validation metrics of every epoch as "
                                         "TensorBoard scalars to out_dir/tensorboard/ (rank 0; the tb extra)"})
    resume: bool = field(default=False, metadata={"help": "continue from out_dir/last (optimizer and scheduler "
                                                          "state included)"})
    init_from: str | None = field(default=None, metadata={
        "help": "start from the weights of this checkpoint folder (the same model and model_kwargs; fine-tuning, "
                "e.g. a DAgger round on new loop data); the optimizer starts fresh; null = random initialisation"})

    def __post_init__(self) -> None:
        def need(cond: bool, name: str, expected: str) -> None:
            if not cond:
                raise BadConfigError(f"TrainConfig.{name}: expected {expected}, found {getattr(self, name)!r}")

        need(len(self.grid_shape) == 3 and min(self.grid_shape) >= 1, "grid_shape", "3 positive integers")
        need(math.isfinite(self.voxel_m) and self.voxel_m > 0, "voxel_m", "a finite number > 0")
        need(self.epochs >= 1, "epochs", ">= 1")
        need(self.batch_size >= 1, "batch_size", ">= 1")
        need(math.isfinite(self.lr) and self.lr > 0, "lr", "a finite number > 0")
        need(0 < self.lr_decay <= 1, "lr_decay", "a number in (0, 1]")
        need(self.weight_decay >= 0, "weight_decay", ">= 0")
        need(self.num_workers >= 0, "num_workers", ">= 0")
        need(self.num_threads is None or self.num_threads >= 1, "num_threads", "null or >= 1")
        need(self.max_steps_per_epoch is None or self.max_steps_per_epoch >= 1, "max_steps_per_epoch",
             "null or >= 1")
        need(self.max_valid_frames is None or self.max_valid_frames >= 1, "max_valid_frames", "null or >= 1")
        need(self.max_time_s is None or self.max_time_s > 0, "max_time_s", "null or > 0")
        need(self.device in ("cpu", "cuda", "auto"), "device", "'cpu', 'cuda' or 'auto'")
        need(self.train_split is not None or self.train_sequences is not None, "train_split",
             "a split name or train_sequences")
        need(self.valid_split is not None or self.valid_sequences is not None, "valid_split",
             "a split name or valid_sequences")
        need(bool(self.out_dir), "out_dir", "a folder path")
        need(self.in_channels in (1, 2), "in_channels", "1 (occupancy) or 2 (occupancy, observed free)")
        need(math.isfinite(self.unobserved_weight) and self.unobserved_weight >= 0, "unobserved_weight",
             "a finite number >= 0")
        need(0 <= self.floor_layers < self.grid_shape[2], "floor_layers",
             f"an int in [0, grid_shape[2] = {self.grid_shape[2]})")
        if "in_channels" in self.model_kwargs and self.model_kwargs["in_channels"] != self.in_channels:
            raise BadConfigError(f"TrainConfig.model_kwargs['in_channels']: expected TrainConfig.in_channels "
                                 f"({self.in_channels}) or no entry, found {self.model_kwargs['in_channels']!r}; "
                                 f"set in_channels instead")


# ----- presets and overrides -----------------------------------------------------------------------
def _register_presets() -> None:
    for path in sorted(PRESETS_DIR.glob("*.yaml")):
        register_preset(TrainConfig, path.stem)(lambda p=path: load_yaml(TrainConfig, p))


_register_presets()


def _parse_override(key: str, text: str) -> Any:
    """The value of `--override key=text`, by the command line's one rule (`agrnav.config.parse_field_text`)."""
    hints = typing.get_type_hints(TrainConfig)
    if key not in hints:
        raise BadConfigError(f"--override {key}={text}: unknown key {key!r}; expected one of {sorted(hints)}")
    return parse_field_text(text, hints[key], f"--override {key}={text}")


def load_train_config(config: str | Path, overrides: list[str] | tuple[str, ...] = (),
                      resume: bool = False) -> TrainConfig:
    """A TrainConfig from a YAML file or a preset name, with `key=value` overrides applied.

    A path that exists wins over a preset of the same name. Unknown keys, bad values and unknown
    presets raise BadConfigError naming them.
    """
    p = Path(config)
    if p.is_file():
        base = to_dict(load_yaml(TrainConfig, p))
        source = str(p)
    elif str(config) in preset_names(TrainConfig):
        base = to_dict(load_yaml(TrainConfig, PRESETS_DIR / f"{config}.yaml"))
        source = f"preset {config}"
    else:
        raise BadConfigError(f"--config: expected a YAML file or a preset name {preset_names(TrainConfig)}, "
                             f"found {str(config)!r} (no such file)")
    for item in overrides:
        if "=" not in item:
            raise BadConfigError(f"--override: expected KEY=VALUE, found {item!r}")
        key, text = item.split("=", 1)
        base[key.strip()] = _parse_override(key.strip(), text)
    if resume:
        base["resume"] = True
    return from_dict(TrainConfig, base, source=f"{source} with overrides {list(overrides)}")


def resolve_amp(amp: str, device) -> str:
    """The precision TrainConfig.amp names on `device` (a torch.device): 'auto' is 'bf16' where the device
    computes bf16 natively (agrnav.perception.predictor.native_bf16_cpu for a CPU), else 'off'."""
    if amp != "auto":
        return amp
    import torch

    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "off"
    from agrnav.perception.predictor import native_bf16_cpu

    return "bf16" if device.type == "cpu" and native_bf16_cpu() else "off"


__all__ = ["PRESETS_DIR", "RESUMABLE_CHANGES", "TrainConfig", "load_train_config", "resolve_amp"]
