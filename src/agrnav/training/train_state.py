"""What a training run (agrnav.training.train) keeps in its output folder and reads back: the model built
from its TrainConfig (or initialised from `init_from`), the `best/` and `last/` checkpoints with the trainer
state that `resume` restores, the check that a resumed run has the saved config, and the per-epoch log
(`train_log.jsonl`, `metrics.csv`)."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import torch
import yaml

from agrnav.config import load_yaml, save_yaml, to_dict
from agrnav.errors import BadArgumentError, BadConfigError, BadInputFileError
from agrnav.training import ddp
from agrnav.training.train_config import RESUMABLE_CHANGES, TrainConfig

#: Validation metrics logged (as val_<key>) besides iou, precision, recall and miou; the unobserved ones
#: are None when the validation frames have no never-observed scored voxel.
VALIDATION_EXTRA_KEYS = ("iou_above_floor", "precision_above_floor", "recall_above_floor", "miou_above_floor",
                         "unobserved_precision", "unobserved_recall", "unobserved_iou")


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


# ----- the run folder -------------------------------------------------------------------------------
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


def _check_resume_config(cfg: TrainConfig, saved_path: Path) -> None:
    saved = to_dict(load_yaml(TrainConfig, saved_path))
    now = to_dict(cfg)
    diff = sorted(k for k in now if k not in RESUMABLE_CHANGES and now[k] != saved.get(k))
    if diff:
        detail = ", ".join(f"{k}: saved {saved.get(k)!r}, now {now[k]!r}" for k in diff)
        raise BadConfigError(f"{saved_path}: resume expected the same config except {sorted(RESUMABLE_CHANGES)}, "
                             f"found changes in {detail}")


def _resume_state(last_dir: Path, state_path: Path, model, optimizer, scheduler, device):
    """Load `last/` into the model, optimizer and scheduler; (epoch, step, elapsed s, best value, the state dict).
    A damaged or foreign `last/` is an error naming the file and what it lacks, never a raw traceback;
    nothing of the previous run is changed."""
    from safetensors.torch import load_file

    try:
        state = torch.load(state_path, map_location=device, weights_only=True)
    except Exception as e:  # noqa: BLE001 - a torn, truncated or foreign trainer state
        raise BadInputFileError(f"{state_path}: expected the trainer state written by this trainer, found a file "
                                f"that cannot be read ({type(e).__name__}: {e})") from None
    # The weights of the state's own epoch; a state of an earlier version holds none: those of last/ then
    weights = state_path if isinstance(state, dict) and "model" in state else last_dir / "model.safetensors"
    try:
        model.load_state_dict(state["model"] if weights == state_path
                              else load_file(str(weights), device=str(device)), strict=True)
    except Exception as e:  # noqa: BLE001 - any failure to read the weights is the file's fault
        raise BadInputFileError(f"{weights}: expected the weights of the run being resumed, found a file that "
                                f"cannot be loaded ({type(e).__name__}: {e})") from None
    try:
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        out = (int(state["epoch"]), int(state["global_step"]), float(state["elapsed_s"]),
               None if state["best_value"] is None else float(state["best_value"]), state)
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


def save_trainer_state(path: Path, state: dict) -> None:
    """Write the resume point `state` to `path` whole or not at all (a temporary, then a rename): a run killed
    while it writes keeps the previous epoch's state."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


def reconcile_run(out: Path, state: dict, model, cfg: TrainConfig, model_kwargs: dict) -> None:
    """After loading the resume point: make `last/` and the log agree with it. `last/` is written again from the
    loaded `model` (a run killed after the state but before this copy, or a damaged copy); the state's log row is
    added when the log lacks it, and rows of epochs past the state (none with this trainer's order) are dropped.
    A state of an earlier version (without its row) leaves both as they are. `state`: the loaded trainer state."""
    if "row" not in state:
        return
    epoch = int(state["epoch"])
    _save(model, cfg, model_kwargs, out / "last", state["info"])  # a copy; also mends a damaged one
    log = out / "train_log.jsonl"
    rows = read_train_log(out) if log.is_file() else []
    kept = [r for r in rows if r["epoch"] < epoch] + [state["row"]]
    if kept != rows:
        log.unlink(missing_ok=True)
        (out / "metrics.csv").unlink(missing_ok=True)
        for r in kept:
            _write_log(out, r)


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


def read_train_log(out_dir: str | Path) -> list[dict]:
    """The rows of `out_dir/train_log.jsonl`."""
    p = Path(out_dir) / "train_log.jsonl"
    if not p.is_file():
        raise BadArgumentError(f"{p}: expected a training log, found none")
    return [json.loads(line) for line in p.read_text().splitlines() if line.strip()]


__all__ = ["VALIDATION_EXTRA_KEYS", "build_train_model", "is_better", "model_num_classes", "read_train_log",
           "reconcile_run", "save_trainer_state"]
