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

This module is the loop; the settings and presets live in `train_config`, the run folder (the model built
from the settings, checkpoints, trainer state, resume checks, the log) in `train_state`, the CPU speed-up
of the 3D convolutions in `conv3d_cpu`. Their public names are importable from here too.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.training import ddp, tb_log
from agrnav.training.conv3d_cpu import SubgridDilatedConv3d, accelerate_conv3d_for_cpu
from agrnav.training.losses import (
    SEMANTIC_KITTI_CLASS_COUNTS,
    class_weights,
    count_classes,
    occupancy_counts,
    ssc_cross_entropy,
    to_occupancy_target,
)
from agrnav.training.train_config import PRESETS_DIR, RESUMABLE_CHANGES, TrainConfig, load_train_config, resolve_amp
from agrnav.training.train_state import (
    VALIDATION_EXTRA_KEYS,
    _init_weights,
    _open_run,
    _resume_state,
    _save,
    _write_log,
    build_train_model,
    is_better,
    model_num_classes,
    read_train_log,
    reconcile_run,
    save_trainer_state,
)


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


def train(cfg: TrainConfig) -> Path:
    """Train per `cfg`; returns the output folder. Joins a torchrun process group when launched by one."""
    from agrnav.provenance import finish_provenance

    ctx = ddp.init_distributed(cfg.device)
    try:
        # 'auto' precision resolved once, so the saved config and a resumed run name the one that ran
        cfg = dataclasses.replace(cfg, amp=resolve_amp(cfg.amp, ctx.device))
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
    if cfg.num_threads is not None:
        torch.set_num_threads(cfg.num_threads)
    if cfg.tensorboard:  # a missing package stops the run before anything is written
        tb_log.require_tensorboard()
    out = _open_run(cfg, ctx)
    last_dir = out / "last"
    state_path = last_dir / "trainer_state.pt"

    train_ds, valid_ds = _datasets(cfg)
    model, model_kwargs, num_classes, weight = _train_model(cfg, ctx, _run_counts(cfg, ctx, out, train_ds))
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    scheduler = torch.optim.lr_scheduler.ExponentialLR(optimizer, gamma=cfg.lr_decay)
    start_epoch, global_step, elapsed_before = 0, 0, 0.0
    best_value: float | None = None
    if cfg.resume:
        start_epoch, global_step, elapsed_before, best_value, state = _resume_state(
            last_dir, state_path, model, optimizer, scheduler, ctx.device)
        if ctx.is_main:
            reconcile_run(out, state, model, cfg, model_kwargs)
    writer = None
    if cfg.tensorboard and ctx.is_main:  # a resumed run writes its log again (tb_log.open_writer)
        log_rows = read_train_log(out) if cfg.resume and (out / "train_log.jsonl").is_file() else []
        writer = tb_log.open_writer(out, log_rows if cfg.resume else None)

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

        metrics, frames, train_loss = _validate(net, model, valid_ds, valid_indices, num_classes, loss_sum, steps,
                                                cfg, ctx, epoch)
        value = float(metrics[cfg.select_best_by])
        improved = is_better(value, best_value)
        if improved:
            best_value = value
        row = _epoch_row(epoch, steps, global_step, train_loss, lr_used, time.monotonic() - t_epoch, elapsed(),
                         metrics, frames, improved, out_of_time)
        if ctx.is_main:
            _save_epoch(out, row, value, best_value, improved, model, model_kwargs, optimizer, scheduler, elapsed,
                        cfg, writer)
        ddp.barrier(ctx)
    if writer is not None:
        writer.close()
    return out


def _validate(net, model, valid_ds, valid_indices, num_classes: int, loss_sum: torch.Tensor, steps: int,
              cfg: TrainConfig, ctx: ddp.DistContext, epoch: int) -> tuple[dict, int, float]:
    """The epoch's validation metrics, validation frames and mean training loss, summed over all ranks."""
    from agrnav.training.evaluate_checkpoint import confusion_over, metrics_from_confusions

    net.eval()
    confs, frames = confusion_over(model, valid_ds, valid_indices, ctx.device, cfg.batch_size, num_classes,
                                   progress=cfg.progress and ctx.is_main, desc=f"valid {epoch + 1}",
                                   floor_layers=cfg.floor_layers)
    confs = {k: ddp.all_reduce_sum(v, ctx) for k, v in confs.items()}
    frames = int(ddp.all_reduce_sum(torch.tensor([frames], dtype=torch.int64), ctx).item())
    totals = ddp.all_reduce_sum(torch.stack([loss_sum.cpu(), torch.tensor(float(steps), dtype=torch.float64)]),
                                ctx)
    metrics = metrics_from_confusions(confs, frames, cfg.floor_layers)
    train_loss = float(totals[0] / totals[1]) if totals[1] > 0 else float("nan")
    return metrics, frames, train_loss


def _epoch_row(epoch: int, steps: int, global_step: int, train_loss: float, lr_used: float, epoch_time_s: float,
               elapsed_s: float, metrics: dict, frames: int, improved: bool, out_of_time: bool) -> dict:
    """The epoch's row of train_log.jsonl and metrics.csv."""
    return {"epoch": epoch + 1, "steps": steps, "global_step": global_step, "train_loss": train_loss,
            "lr": lr_used, "epoch_time_s": epoch_time_s, "elapsed_s": elapsed_s,
            "val_iou": metrics["iou"], "val_precision": metrics["precision"], "val_recall": metrics["recall"],
            "val_miou": metrics["miou"], **{f"val_{k}": metrics[k] for k in VALIDATION_EXTRA_KEYS},
            "val_frames": frames, "best": improved,
            "stopped_by_time": out_of_time, "val_per_class_iou": list(metrics["per_class_iou"])}


def _save_epoch(out: Path, row: dict, value: float, best_value: float | None, improved: bool, model, model_kwargs,
                optimizer, scheduler, elapsed, cfg: TrainConfig, writer) -> None:
    """Rank 0 after an epoch: `best/` when it improved, `last/` with the trainer state, the log row."""
    info = {"epoch": row["epoch"], "global_step": row["global_step"], "select_best_by": cfg.select_best_by,
            "value": value, "metrics": {k: row[k] for k in ("val_iou", "val_precision", "val_recall",
                                                            "val_miou", *(f"val_{m}" for m in
                                                                          VALIDATION_EXTRA_KEYS))}}
    if improved:
        _save(model, cfg, model_kwargs, out / "best", info)
    # The resume point first, in one file written whole (weights, optimizer, scheduler, the epoch's log row): a run
    # killed at any moment resumes from the last complete epoch; `last/` and the log are copies of it
    # (train_state.save_trainer_state; on resume train_state.reconcile_run writes them again from it).
    save_trainer_state(out / "last" / "trainer_state.pt", {
        "epoch": row["epoch"], "global_step": row["global_step"], "elapsed_s": elapsed(), "best_value": best_value,
        "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
        "model": {k: v.detach().to("cpu") for k, v in model.state_dict().items()}, "row": row, "info": info})
    _save(model, cfg, model_kwargs, out / "last", info)
    _write_log(out, row)
    if writer is not None:
        tb_log.write_row(writer, row)


__all__ = ["PRESETS_DIR", "RESUMABLE_CHANGES", "VALIDATION_EXTRA_KEYS", "SubgridDilatedConv3d", "TrainConfig",
           "accelerate_conv3d_for_cpu", "build_train_model", "is_better", "load_train_config", "model_num_classes",
           "read_train_log", "train"]
