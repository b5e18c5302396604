"""Training of the scene-completion networks (single process, or DDP under torchrun).

The recipe is the one of AGRNav (section IV-A, "Implementation details") and LMSCNet (section 4):
Adam with learning rate 1e-3 decayed by 0.98 per epoch, random x-y flips, class-weighted
cross-entropy with w_c = 1 / ln(f_c + 0.001) and label 255 ignored (see `losses`), validation every
epoch with the SemanticKITTI completion metrics; the best checkpoint is kept by validation mIoU (or
IoU). The two-class OPNet baseline is trained the same way on occupancy targets.

Our extensions for the simulator's loop data (all off by default, so the paper's recipe is
unchanged): `in_channels: 2` feeds the observed-free `.free` grid as a second input channel;
`unobserved_weight` multiplies the loss of never-observed voxels (the `.occluded` mask);
`floor_layers` leaves the bottom z layers (the floor slab) out of the headline `*_above_floor`
validation metrics, which `select_best_by` may pick; `amp: bf16` runs the forward pass under
bfloat16 autocast (the loss is taken in fp32 on its logits; validation stays fp32).

    cfg = load_train_config("tiny", overrides=["data_root=/tmp/data", "epochs=2"])
    out_dir = train(cfg)

Output folder (`cfg.out_dir`):
    config.yaml             the resolved TrainConfig (what `--resume` is checked against)
    class_counts.json       the voxel counts behind the class weights
    train_log.jsonl, metrics.csv   one row per epoch (loss, lr, validation metrics, time)
    best/                   model.safetensors + config.yaml (+ train_state.json: epoch, metric)
    last/                   the same for the last epoch, + trainer_state.pt (optimizer, scheduler,
                            epoch, best so far, elapsed time) for `resume`
    tensorboard/            with `tensorboard: true`: the log rows as TensorBoard scalars (`tb_log`)
Multi-process: `torchrun --nproc_per_node N --no-python agrnav ssc train --config FILE` (or
`ddp.launch_local`). The batch size is per process; gradients are averaged by DDP, the
validation confusion matrix and the training loss are summed over ranks, rank 0 writes.
"""

from __future__ import annotations

import csv
import json
import math
import time
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
import yaml

from agrnav.config import from_dict, load_yaml, parse_field_text, preset_names, register_preset, save_yaml, to_dict
from agrnav.errors import BadArgumentError, BadConfigError, BadInputFileError
from agrnav.training import ddp, tb_log
from agrnav.training.losses import (
    SEMANTIC_KITTI_CLASS_COUNTS,
    class_weights,
    count_classes,
    occupancy_counts,
    ssc_cross_entropy,
    to_occupancy_target,
)

PRESETS_DIR = Path(__file__).resolve().parent.parent / "presets"

#: Validation metrics logged (as val_<key>) besides iou, precision, recall and miou; the unobserved ones
#: are None when the validation frames have no never-observed scored voxel.
VALIDATION_EXTRA_KEYS = ("iou_above_floor", "precision_above_floor", "recall_above_floor", "miou_above_floor",
                         "unobserved_precision", "unobserved_recall", "unobserved_iou")

#: Fields a resumed run may change; every other field must match the saved config.
RESUMABLE_CHANGES = frozenset({"epochs", "max_time_s", "progress", "num_workers", "device", "num_threads", "resume",
                               "tensorboard"})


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
    amp: Literal["off", "bf16"] = field(
        default="off",
        metadata={"help": "bf16: the forward pass under torch.autocast(bfloat16), the loss in fp32; off: fp32"})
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


# ----- model construction and checkpoints ----------------------------------------------------------
def build_train_model(cfg: TrainConfig) -> tuple[torch.nn.Module, dict]:
    """(build_model(cfg.model, **kwargs), kwargs), with grid_z = grid_shape[2] added when the model
    takes it and in_channels = cfg.in_channels when it is not 1 (so 1-channel checkpoints keep the
    model_kwargs they always had); the kwargs returned are the ones that rebuild the model from the
    checkpoint."""
    from agrnav.perception import build_model

    kwargs = dict(cfg.model_kwargs)
    if cfg.in_channels != 1:
        kwargs["in_channels"] = cfg.in_channels
    if "grid_z" not in kwargs:
        try:
            with_z = {**kwargs, "grid_z": cfg.grid_shape[2]}
            return build_model(cfg.model, **with_z), with_z
        except (TypeError, BadConfigError) as e:
            if "grid_z" not in str(e):
                raise
    return build_model(cfg.model, **kwargs), kwargs


def model_num_classes(model: torch.nn.Module, cfg: TrainConfig) -> int:
    """Logit channels of `model`: its `num_classes`, else one forward pass on an empty grid."""
    n = getattr(model, "num_classes", None)
    if isinstance(n, int):
        return n
    with torch.no_grad():
        was = model.training
        model.eval()
        out = model(torch.zeros(1, cfg.in_channels, *cfg.grid_shape))
        model.train(was)
    return int(out.shape[1])


def _save(model: torch.nn.Module, cfg: TrainConfig, model_kwargs: dict, folder: Path, info: dict) -> None:
    from agrnav.perception import save_checkpoint

    save_checkpoint(folder, model, cfg.model, model_kwargs, {"train": info, "train_config": to_dict(cfg)},
                    grid_shape=cfg.grid_shape, voxel_m=cfg.voxel_m)
    (folder / "train_state.json").write_text(json.dumps(info, indent=2) + "\n")


def is_better(value: float, best: float | None) -> bool:
    """Strictly greater than the best so far (the first validation always wins; NaN never does)."""
    if not math.isfinite(value):
        return False
    return best is None or value > best


# ----- CPU speed-up of the 3D head ------------------------------------------------------------------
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


# ----- the loop -------------------------------------------------------------------------------------
def _datasets(cfg: TrainConfig):
    from agrnav.datasets.semantic_kitti import SemanticKittiDataset

    def split_args(split, sequences):
        return {"sequences": list(sequences)} if sequences is not None else {"split": split}

    # the never-observed masks: for the loss only when they weigh differently; always for validation
    train_ds = SemanticKittiDataset(cfg.data_root, shape=cfg.grid_shape, augment=cfg.flip_augment, seed=cfg.seed,
                                    in_channels=cfg.in_channels, with_unobserved=cfg.unobserved_weight != 1.0,
                                    **split_args(cfg.train_split, cfg.train_sequences))
    valid_ds = SemanticKittiDataset(cfg.valid_root or cfg.data_root, shape=cfg.grid_shape, augment=False,
                                    in_channels=cfg.in_channels, with_unobserved=True,
                                    **split_args(cfg.valid_split, cfg.valid_sequences))
    if len(train_ds) == 0 or len(valid_ds) == 0:
        raise BadArgumentError(f"train: expected frames in both splits, found {len(train_ds)} training and "
                               f"{len(valid_ds)} validation frames under {cfg.data_root}")
    return train_ds, valid_ds


def _class_counts(cfg: TrainConfig, train_ds) -> np.ndarray:
    if cfg.class_weights == "semantic_kitti":
        return SEMANTIC_KITTI_CLASS_COUNTS.copy()
    if cfg.class_weights == "uniform":
        return np.full(20, math.e - 0.001)  # ln(e) = 1: every weight is exactly 1
    from agrnav.datasets.semantic_kitti import SemanticKittiDataset

    plain = SemanticKittiDataset(train_ds.root, sequences=train_ds.sequences, shape=cfg.grid_shape, augment=False)
    return count_classes(plain.load_numpy(i)[1] for i in range(len(plain))).astype(np.float64)


def _resume_state(last_dir: Path, state_path: Path, model, optimizer, scheduler, device):
    """Load `last/` into the model, optimizer and scheduler; (epoch, step, elapsed s, best value).
    A damaged or foreign `last/` is an error naming the file and what it lacks, never a raw traceback;
    nothing of the previous run is changed."""
    from safetensors.torch import load_file

    weights = last_dir / "model.safetensors"
    try:
        model.load_state_dict(load_file(str(weights), device=str(device)), strict=True)
    except Exception as e:  # noqa: BLE001 - any failure to read the weights is the file's fault
        raise BadInputFileError(f"{weights}: expected the weights of the run being resumed, found a file that "
                                f"cannot be loaded ({type(e).__name__}: {e})") from None
    try:
        state = torch.load(state_path, map_location=device, weights_only=True)
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        out = (int(state["epoch"]), int(state["global_step"]), float(state["elapsed_s"]),
               None if state["best_value"] is None else float(state["best_value"]))
    except Exception as e:  # noqa: BLE001 - a torn, truncated or foreign trainer state
        raise BadInputFileError(f"{state_path}: expected the trainer state written by this trainer (optimizer, "
                                f"scheduler, epoch, global_step, elapsed_s, best_value), found a file that cannot be "
                                f"used ({type(e).__name__}: {e})") from None
    return out


def _init_weights(model: torch.nn.Module, cfg: TrainConfig, model_kwargs: dict) -> None:
    """Load `cfg.init_from`'s weights into `model` (strict; the checkpoint must be of the same model and kwargs)."""
    from agrnav.errors import CheckpointMismatchError
    from agrnav.perception.checkpoint import load_checkpoint

    init, icfg = load_checkpoint(cfg.init_from, "cpu", expect_model=cfg.model)
    same = yaml.safe_dump(dict(icfg.model_kwargs), sort_keys=True) == yaml.safe_dump(
        {k: list(v) if isinstance(v, tuple) else v for k, v in model_kwargs.items()}, sort_keys=True)
    if not same:
        raise CheckpointMismatchError(f"TrainConfig.init_from {cfg.init_from}: expected model_kwargs {model_kwargs}, "
                                      f"found {icfg.model_kwargs}")
    model.load_state_dict(init.state_dict(), strict=True)


def _check_resume_config(cfg: TrainConfig, saved_path: Path) -> None:
    saved = to_dict(load_yaml(TrainConfig, saved_path))
    now = to_dict(cfg)
    diff = sorted(k for k in now if k not in RESUMABLE_CHANGES and now[k] != saved.get(k))
    if diff:
        detail = ", ".join(f"{k}: saved {saved.get(k)!r}, now {now[k]!r}" for k in diff)
        raise BadConfigError(f"{saved_path}: resume expected the same config except {sorted(RESUMABLE_CHANGES)}, "
                             f"found changes in {detail}")


def _write_log(out: Path, row: dict) -> None:
    with (out / "train_log.jsonl").open("a") as f:
        f.write(json.dumps(row) + "\n")
    flat = {k: v for k, v in row.items() if not isinstance(v, (list, dict))}
    csv_path = out / "metrics.csv"
    new = not csv_path.exists()
    with csv_path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(flat))
        if new:
            w.writeheader()
        w.writerow(flat)


def train(cfg: TrainConfig) -> Path:
    """Train per `cfg`; returns the output folder. Joins a torchrun process group when launched by one."""
    from agrnav.provenance import finish_provenance

    ctx = ddp.init_distributed(cfg.device)
    try:
        out = _train(cfg, ctx)
    except BaseException as e:
        if ctx.is_main and (Path(cfg.out_dir) / "provenance.json").is_file():  # the run got as far as starting
            status = "interrupted" if isinstance(e, KeyboardInterrupt) else "failed"
            finish_provenance(cfg.out_dir, status, None if status == "interrupted" else
                              {"error": f"{type(e).__name__}: {e}"})
        raise
    finally:
        ddp.cleanup(ctx)
    if ctx.is_main:
        finish_provenance(out, "completed")
    return out


def _open_run(cfg: TrainConfig, ctx: ddp.DistContext) -> Path:
    """Check the output folder (new, or a run to resume with the same config) and, on rank 0, write the
    resolved config and the provenance; returns the folder."""
    out = Path(cfg.out_dir)
    state_path = out / "last" / "trainer_state.pt"
    if cfg.resume:
        if not state_path.is_file():
            raise BadArgumentError(f"{state_path}: resume expected the trainer state of a previous run, found none")
        _check_resume_config(cfg, out / "config.yaml")
    elif (out / "train_log.jsonl").exists() or (out / "last").exists():
        raise BadArgumentError(f"{out}: expected a new output folder (or resume=true), found a previous run there")
    ddp.barrier(ctx)  # nobody writes before every rank has checked the folder
    if ctx.is_main:
        from agrnav.provenance import write_provenance

        out.mkdir(parents=True, exist_ok=True)
        save_yaml(cfg, out / "config.yaml")
        write_provenance(out, extra={"kind": "train", "world_size": ctx.world_size})
    return out


def _run_counts(cfg: TrainConfig, ctx: ddp.DistContext, out: Path, train_ds) -> np.ndarray:
    """The class counts behind the weights: those of the run being resumed, else counted now (and saved)."""
    counts_path = out / "class_counts.json"
    if cfg.resume and counts_path.is_file():
        return np.asarray(json.loads(counts_path.read_text())["counts"], dtype=np.float64)
    counts = _class_counts(cfg, train_ds)
    if ctx.is_main:
        counts_path.write_text(json.dumps({"source": cfg.class_weights, "counts": counts.tolist()}) + "\n")
    return counts


def _train_model(cfg: TrainConfig, ctx: ddp.DistContext, counts: np.ndarray):
    """(model, model_kwargs, num_classes, class weight tensor): built (or initialised from `init_from`), checked
    and moved to the device."""
    torch.manual_seed(cfg.seed)
    model, model_kwargs = build_train_model(cfg)
    if cfg.init_from is not None and not cfg.resume:  # a resumed run has its own weights in last/
        _init_weights(model, cfg, model_kwargs)
    num_classes = model_num_classes(model, cfg)
    if num_classes not in (2, 20):
        raise BadConfigError(f"TrainConfig.model: expected a model with 20 (semantic) or 2 (occupancy) classes, "
                             f"found {num_classes} for {cfg.model!r}")
    weights_np = class_weights(occupancy_counts(counts) if num_classes == 2 else counts)
    weight = torch.as_tensor(weights_np, dtype=torch.float32, device=ctx.device)
    model.to(ctx.device)
    if ctx.device.type == "cpu":
        accelerate_conv3d_for_cpu(model)
    return model, model_kwargs, num_classes, weight


def _train_epoch(net, loader, n_steps: int, optimizer, weight, occupancy: bool, cfg: TrainConfig,
                 ctx: ddp.DistContext, out_of_budget, desc: str) -> tuple[torch.Tensor, int, bool]:
    """Up to `n_steps` optimiser steps over `loader`: (summed loss, steps taken, whether the time budget ended
    the epoch; `out_of_budget()` is asked after every step and agreed on by all ranks)."""
    from tqdm import tqdm

    net.train()
    loss_sum = torch.zeros((), dtype=torch.float64, device=ctx.device)
    steps, stopped = 0, False
    bar = tqdm(total=n_steps, desc=desc, unit="step", leave=False, disable=not (cfg.progress and ctx.is_main))
    for batch in loader:
        if steps >= n_steps:
            break
        x = batch[0].to(ctx.device, non_blocking=True)
        y = batch[1].to(ctx.device, non_blocking=True)
        unobserved = batch[2].to(ctx.device, non_blocking=True) if len(batch) > 2 else None
        if occupancy:
            y = to_occupancy_target(y)
        with torch.autocast(ctx.device.type, dtype=torch.bfloat16, enabled=cfg.amp == "bf16"):
            logits = net(x)
        # the loss in fp32 whatever the forward ran in (.float() is a no-op on fp32 logits)
        loss = ssc_cross_entropy(logits.float(), y, weight, unobserved, cfg.unobserved_weight)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        loss_sum += loss.detach().double()
        steps += 1
        bar.update(1)
        bar.set_postfix(loss=f"{loss.item():.4f}")
        if ddp.broadcast_flag(out_of_budget(), ctx):
            stopped = True
            break
    bar.close()
    return loss_sum, steps, stopped


def _train(cfg: TrainConfig, ctx: ddp.DistContext) -> Path:
    from agrnav.training.evaluate_checkpoint import confusion_over, metrics_from_confusions

    if cfg.num_threads is not None:
        torch.set_num_threads(cfg.num_threads)
    if cfg.tensorboard:  # a missing package stops the run before anything is written
        tb_log.require_tensorboard()
    out = _open_run(cfg, ctx)
    last_dir, best_dir = out / "last", out / "best"
    state_path = last_dir / "trainer_state.pt"
    writer = tb_log.open_writer(out) if cfg.tensorboard and ctx.is_main else None

    train_ds, valid_ds = _datasets(cfg)
    model, model_kwargs, num_classes, weight = _train_model(cfg, ctx, _run_counts(cfg, ctx, out, train_ds))
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    scheduler = torch.optim.lr_scheduler.ExponentialLR(optimizer, gamma=cfg.lr_decay)
    start_epoch, global_step, elapsed_before = 0, 0, 0.0
    best_value: float | None = None
    if cfg.resume:
        start_epoch, global_step, elapsed_before, best_value = _resume_state(last_dir, state_path, model, optimizer,
                                                                             scheduler, ctx.device)

    net = model
    if ctx.distributed:
        net = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[ctx.device.index] if ctx.device.type == "cuda" else None)

    sampler = torch.utils.data.DistributedSampler(train_ds, num_replicas=ctx.world_size, rank=ctx.rank,
                                                  shuffle=True, seed=cfg.seed, drop_last=False)
    n_valid = len(valid_ds) if cfg.max_valid_frames is None else min(len(valid_ds), cfg.max_valid_frames)
    valid_indices = ddp.ShardSampler(n_valid, ctx.rank, ctx.world_size).indices
    t0 = time.monotonic()

    def elapsed() -> float:
        return elapsed_before + time.monotonic() - t0

    def out_of_budget() -> bool:
        return cfg.max_time_s is not None and elapsed() >= cfg.max_time_s

    out_of_time = cfg.max_time_s is not None and elapsed_before >= cfg.max_time_s
    for epoch in range(start_epoch, cfg.epochs):
        if out_of_time:
            break
        t_epoch = time.monotonic()
        # Per-epoch seeding makes a resumed run replay exactly what an uninterrupted run would do.
        torch.manual_seed(cfg.seed * 1_000_003 + epoch)
        sampler.set_epoch(epoch)
        train_ds.set_epoch(epoch)
        loader = torch.utils.data.DataLoader(train_ds, batch_size=cfg.batch_size, sampler=sampler,
                                             num_workers=cfg.num_workers, drop_last=False,
                                             pin_memory=ctx.device.type == "cuda")
        n_steps = len(loader) if cfg.max_steps_per_epoch is None else min(len(loader), cfg.max_steps_per_epoch)
        loss_sum, steps, out_of_time = _train_epoch(net, loader, n_steps, optimizer, weight, num_classes == 2, cfg,
                                                    ctx, out_of_budget, f"epoch {epoch + 1}/{cfg.epochs}")
        global_step += steps
        lr_used = optimizer.param_groups[0]["lr"]
        scheduler.step()

        net.eval()
        confs, frames = confusion_over(model, valid_ds, valid_indices, ctx.device, cfg.batch_size, num_classes,
                                       progress=cfg.progress and ctx.is_main, desc=f"valid {epoch + 1}",
                                       floor_layers=cfg.floor_layers)
        confs = {k: ddp.all_reduce_sum(v, ctx) for k, v in confs.items()}
        frames = int(ddp.all_reduce_sum(torch.tensor([frames], dtype=torch.int64), ctx).item())
        totals = ddp.all_reduce_sum(torch.stack([loss_sum.cpu(), torch.tensor(float(steps), dtype=torch.float64)]),
                                    ctx)
        metrics = metrics_from_confusions(confs, frames, cfg.floor_layers)
        value = float(metrics[cfg.select_best_by])
        improved = is_better(value, best_value)
        if improved:
            best_value = value
        row = {"epoch": epoch + 1, "steps": steps, "global_step": global_step,
               "train_loss": float(totals[0] / totals[1]) if totals[1] > 0 else float("nan"),
               "lr": lr_used, "epoch_time_s": time.monotonic() - t_epoch, "elapsed_s": elapsed(),
               "val_iou": metrics["iou"], "val_precision": metrics["precision"], "val_recall": metrics["recall"],
               "val_miou": metrics["miou"], **{f"val_{k}": metrics[k] for k in VALIDATION_EXTRA_KEYS},
               "val_frames": frames, "best": improved,
               "stopped_by_time": out_of_time, "val_per_class_iou": list(metrics["per_class_iou"])}
        if ctx.is_main:
            info = {"epoch": epoch + 1, "global_step": global_step, "select_best_by": cfg.select_best_by,
                    "value": value, "metrics": {k: row[k] for k in ("val_iou", "val_precision", "val_recall",
                                                                    "val_miou", *(f"val_{m}" for m in
                                                                                  VALIDATION_EXTRA_KEYS))}}
            if improved:
                _save(model, cfg, model_kwargs, best_dir, info)
            _save(model, cfg, model_kwargs, last_dir, info)
            torch.save({"epoch": epoch + 1, "global_step": global_step, "elapsed_s": elapsed(),
                        "best_value": best_value, "optimizer": optimizer.state_dict(),
                        "scheduler": scheduler.state_dict()}, state_path)
            _write_log(out, row)
            if writer is not None:
                tb_log.write_row(writer, row)
        ddp.barrier(ctx)
    if writer is not None:
        writer.close()
    return out


def read_train_log(out_dir: str | Path) -> list[dict]:
    """The rows of `out_dir/train_log.jsonl`."""
    p = Path(out_dir) / "train_log.jsonl"
    if not p.is_file():
        raise BadArgumentError(f"{p}: expected a training log, found none")
    return [json.loads(line) for line in p.read_text().splitlines() if line.strip()]


__all__ = ["RESUMABLE_CHANGES", "TrainConfig", "build_train_model", "is_better", "load_train_config",
           "read_train_log", "train"]
