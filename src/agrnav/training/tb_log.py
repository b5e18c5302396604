"""TensorBoard scalars of a training run (`TrainConfig.tensorboard`; the optional `tb` extra).

Rank 0 writes event files to `out_dir/tensorboard/` after every epoch, step = the epoch (1-based, the
`epoch` of the train_log.jsonl row), with the row's own values (stored as float32 by TensorBoard):

    train/loss, train/lr                    train_loss, lr
    val/<metric>                            every val_<metric> of the row: iou, precision, recall, miou,
                                            the *_above_floor and unobserved_* ones (skipped while None)
    val/per_class_iou/<NN>_<class name>     val_per_class_iou[NN]

A resumed run writes the whole log again behind a purge mark (`open_writer`), so what TensorBoard shows is
the log's rows, whatever moment an earlier run was stopped at. View them with `tensorboard --logdir runs/...`.
`torch.utils.tensorboard` needs the `tensorboard` package; without it a run with `tensorboard: true` stops
before it starts, with a BadConfigError naming the extra to install.
"""

from __future__ import annotations

from pathlib import Path

from agrnav.datasets.labels import CLASS_NAMES
from agrnav.errors import BadConfigError, install_hint

#: The optional dependency group that installs the tensorboard package.
EXTRA = "tb"

#: Folder of the event files inside a run folder.
FOLDER = "tensorboard"


def require_tensorboard() -> None:
    """Raise BadConfigError unless `torch.utils.tensorboard` can be imported."""
    try:
        from torch.utils.tensorboard import SummaryWriter  # noqa: F401
    except ImportError as e:
        raise BadConfigError(f"TrainConfig.tensorboard: expected the tensorboard package (install the {EXTRA!r} "
                             f"extra: {install_hint(EXTRA)}), found it missing ({e})") from None


def open_writer(out_dir: str | Path, rows: list[dict] | None = None):
    """A `SummaryWriter` on `out_dir/tensorboard/`. A resumed run passes the rows of its log (after
    `train_state.reconcile_run`): the new event file starts with a purge mark at step 1, which hides every
    earlier event file's scalars from TensorBoard, and holds those rows again, so the scalars are the log's
    rows exactly: none missing (a run killed after an epoch's trainer state but before its scalars, or
    TensorBoard turned on at resume) and none twice (the earlier files' copies are behind the mark)."""
    require_tensorboard()
    from torch.utils.tensorboard import SummaryWriter

    if rows is None:
        return SummaryWriter(log_dir=str(Path(out_dir) / FOLDER))
    writer = SummaryWriter(log_dir=str(Path(out_dir) / FOLDER), purge_step=1)
    for row in rows:
        write_row(writer, row)
    return writer


def _class_names(n: int) -> list[str]:
    if n == len(CLASS_NAMES):
        return list(CLASS_NAMES)
    if n == 2:
        return ["empty", "occupied"]
    return [f"class{i}" for i in range(n)]


def row_scalars(row: dict) -> dict[str, float]:
    """The TensorBoard tags and values of one train_log row (see the module doc)."""
    out = {"train/loss": float(row["train_loss"]), "train/lr": float(row["lr"])}
    for key, value in row.items():
        if key.startswith("val_") and key != "val_frames" and isinstance(value, (int, float)) \
                and not isinstance(value, bool):
            out[f"val/{key[4:]}"] = float(value)
    per_class = list(row.get("val_per_class_iou", []))
    for i, (name, value) in enumerate(zip(_class_names(len(per_class)), per_class)):
        out[f"val/per_class_iou/{i:02d}_{name}"] = float(value)
    return out


def write_row(writer, row: dict) -> None:
    """Add one epoch's scalars at step row["epoch"] and flush them to disk."""
    for tag, value in row_scalars(row).items():
        writer.add_scalar(tag, value, global_step=int(row["epoch"]))
    writer.flush()


__all__ = ["EXTRA", "FOLDER", "open_writer", "require_tensorboard", "row_scalars", "write_row"]
