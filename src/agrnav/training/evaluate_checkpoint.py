"""Evaluation of a trained checkpoint on a SemanticKITTI-format dataset.

Runs the network over every frame (argmax of the logits) and scores it with the SemanticKITTI
scene-completion metrics (Behley et al. 2019, section 4.2; docs/facts.md section 3): one confusion
matrix over all frames, IoU / precision / recall of the occupied classes 1..19, and mIoU. A
two-class occupancy checkpoint (OPNet) is scored on occupancy: its targets are mapped to
empty / occupied, so its IoU, precision and recall compare with the semantic models' and its
"mIoU" is the IoU of the occupied class (it predicts no semantics).

Besides the all-layer scores, the metrics hold the above-floor scores (z layers >= `floor_layers`,
keys `*_above_floor`) and, where the frames have `.occluded` masks, the occupied-vs-empty scores on
the never-observed voxels (`unobserved_*`; `agrnav.metrics.SSCMetrics`). A 2-channel checkpoint
(`in_channels` 2) is fed the frames' `.free` grids as its second channel.

    result = evaluate_checkpoint("src/agrnav/checkpoints/sconet", "/data/synth_test", split="test")
    result["metrics"]["iou"]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from agrnav.errors import BadArgumentError
from agrnav.training.losses import IGNORE_INDEX, to_occupancy_target


@torch.no_grad()
def confusion_over(model: torch.nn.Module, dataset, indices: Sequence[int], device: torch.device | str,
                   batch_size: int, num_classes: int,
                   on_prediction: Callable[[int, np.ndarray], None] | None = None,
                   progress: bool = False, desc: str = "evaluate",
                   floor_layers: int = 0) -> tuple[dict[str, torch.Tensor], int]:
    """Confusion matrices (int64, rows prediction, columns truth) of `model` over dataset items
    `indices`, and the number of frames: {"all": [C, C], "above_floor": [C, C] (z >= floor_layers),
    "unobserved": [2, 2] (occupied vs empty on the never-observed voxels above the floor; zero when
    the items carry no mask)}. Items are (x, y) or (x, y, unobserved) as `SemanticKittiDataset` gives
    them. Voxels whose target is 255 are not counted. With a 2-class model the targets are mapped to
    occupancy. `on_prediction(index, classes uint8 [X,Y,Z])` sees every predicted grid (for writing
    prediction files).
    """
    from tqdm import tqdm

    device = torch.device(device)
    was_training = model.training
    model.eval()
    n = num_classes
    conf = torch.zeros(n * n, dtype=torch.int64, device=device)
    conf_floor = torch.zeros(n * n, dtype=torch.int64, device=device)
    conf_unobs = torch.zeros(4, dtype=torch.int64, device=device)
    idx = list(indices)
    bar = tqdm(total=len(idx), desc=desc, unit="frame", leave=False, disable=not progress)
    try:
        for start in range(0, len(idx), batch_size):
            chunk = idx[start:start + batch_size]
            items = [dataset[i] for i in chunk]
            x = torch.stack([it[0] for it in items]).to(device)
            y = torch.stack([it[1] for it in items]).to(device)
            unobs = torch.stack([it[2] for it in items]).to(device) if len(items[0]) > 2 else None
            if n == 2:
                y = to_occupancy_target(y)
            logits = model(x)
            if logits.shape[1] != n or logits.shape[2:] != x.shape[2:]:
                raise BadArgumentError(f"model output: expected logits [B, {n}, {tuple(x.shape[2:])}], "
                                       f"found {tuple(logits.shape)}")
            if not bool(torch.isfinite(logits).all()):
                raise BadArgumentError("model output: expected finite logits, found NaN or Inf")
            pred = logits.argmax(dim=1)
            mask = y != IGNORE_INDEX
            if bool(((y >= n) & mask).any()):
                raise BadArgumentError(f"targets: expected classes 0..{n - 1} or 255, "
                                       f"found {torch.unique(y[mask & (y >= n)]).tolist()}")
            conf += torch.bincount(pred[mask] * n + y[mask], minlength=n * n)
            above = mask.clone()
            above[..., :floor_layers] = False
            conf_floor += torch.bincount(pred[above] * n + y[above], minlength=n * n)
            if unobs is not None:
                u = above & unobs.bool()
                conf_unobs += torch.bincount((pred[u] != 0).long() * 2 + (y[u] != 0).long(), minlength=4)
            if on_prediction is not None:
                for i, p in zip(chunk, pred.to(torch.uint8).cpu().numpy()):
                    on_prediction(i, p)
            bar.update(len(chunk))
    finally:
        bar.close()
        model.train(was_training)
    return {"all": conf.reshape(n, n).cpu(), "above_floor": conf_floor.reshape(n, n).cpu(),
            "unobserved": conf_unobs.reshape(2, 2).cpu()}, len(idx)


def metrics_from_confusions(confusions: dict, frames: int, floor_layers: int = 0) -> dict:
    """The `agrnav.metrics.SSCMetrics` scores (iou, precision, recall, miou, per_class_iou, frames, the
    `*_above_floor` and `unobserved_*` keys) of the matrices `confusion_over` returns."""
    from agrnav.metrics import ssc_metrics

    c = {k: np.asarray(v, dtype=np.int64) for k, v in confusions.items()}
    return ssc_metrics(c["all"], c["above_floor"], c["unobserved"], frames=frames, floor_layers=floor_layers)


def evaluate_checkpoint(ckpt_dir: str | Path, data_root: str | Path, split: str | None = None,
                        sequences: Sequence[str] | None = None, write_predictions_to: str | Path | None = None,
                        device: str = "cpu", batch_size: int = 1, max_frames: int | None = None,
                        progress: bool = False, floor_layers: int = 0) -> dict:
    """Metrics of checkpoint `ckpt_dir` on the frames of `data_root` (a split or explicit sequences;
    the 'valid' split when neither is given), at the checkpoint's own grid.

    Returns the keys of `evaluate_prediction_files` ("metrics": iou, precision, recall, miou,
    per_class_iou, frames, voxels, the `*_above_floor` scores over z >= `floor_layers` and the
    `unobserved_*` ones; "frames", "class_names", "per_class", "sequences", "split", "confusion",
    "data_root") plus "checkpoint", "model", "num_classes" and "in_channels". A 2-channel checkpoint
    reads every frame's `.free` file (missing: BadInputFileError naming it). With
    `write_predictions_to`, every predicted grid is also written as
    `sequences/NN/predictions/XXXXXX.label` under that root (raw ids; for an occupancy model
    occupied voxels are written as class 1, i.e. raw id 10).
    """
    from agrnav.datasets.semantic_kitti import SemanticKittiDataset, write_prediction
    from agrnav.perception import load_checkpoint

    if batch_size < 1:
        raise BadArgumentError(f"evaluate_checkpoint: batch_size expected >= 1, found {batch_size}")
    if max_frames is not None and max_frames < 1:
        raise BadArgumentError(f"evaluate_checkpoint: max_frames expected >= 1 or None, found {max_frames}")
    model, cfg = load_checkpoint(ckpt_dir, device=device)
    if isinstance(floor_layers, bool) or not isinstance(floor_layers, int) \
            or not 0 <= floor_layers < cfg.grid_shape[2]:
        raise BadArgumentError(f"evaluate_checkpoint: floor_layers expected an int in [0, {cfg.grid_shape[2]}) "
                               f"(the checkpoint's grid height), found {floor_layers!r}")
    in_channels = int(getattr(model, "in_channels", 1))
    if split is None and sequences is None:
        split = "valid"
    ds = SemanticKittiDataset(data_root, split=None if sequences is not None else split,
                              sequences=list(sequences) if sequences is not None else None,
                              shape=tuple(cfg.grid_shape), augment=False, in_channels=in_channels,
                              with_unobserved=True)
    n = len(ds) if max_frames is None else min(len(ds), max_frames)

    on_prediction = None
    if write_predictions_to is not None:
        out_root = Path(write_predictions_to)

        def on_prediction(i: int, classes: np.ndarray) -> None:
            seq, fid = ds.frames[i]
            write_prediction(out_root, seq, fid, classes)

    confs, frames = confusion_over(model, ds, range(n), device, batch_size, cfg.num_classes,
                                   on_prediction=on_prediction, progress=progress, floor_layers=floor_layers)
    metrics = metrics_from_confusions(confs, frames, floor_layers)
    if cfg.num_classes == 2:
        names = ["empty", "occupied"]
    else:
        from agrnav.datasets.labels import CLASS_NAMES

        names = list(CLASS_NAMES)[:cfg.num_classes]
    return {"metrics": metrics, "frames": frames, "class_names": names,
            "per_class": dict(zip(names, metrics["per_class_iou"])), "sequences": list(ds.sequences),
            "split": None if sequences is not None else split, "confusion": confs["all"].tolist(),
            "data_root": str(data_root), "checkpoint": str(ckpt_dir), "model": cfg.model_name,
            "num_classes": cfg.num_classes, "in_channels": in_channels}
