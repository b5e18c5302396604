"""Scene-completion evaluation of prediction files against SemanticKITTI-format ground truth.

The SemanticKITTI semantic scene completion protocol (Behley et al., ICCV 2019, section 4.2;
docs/facts.md section 3): predictions are `.label` files of raw ids under
`predictions_root/sequences/NN/predictions/XXXXXX.label`; ground truth is
`data_root/sequences/NN/voxels/XXXXXX.{label,invalid}`; one confusion matrix is summed over every
labelled frame and the scores come from it (`agrnav.metrics`).

`agrnav ssc evaluate --data ROOT --predictions DIR [--split valid | --sequences ..] [--json OUT]` is a
thin wrapper over `evaluate_prediction_files` and `format_metrics_table`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from agrnav.datasets.labels import CLASS_NAMES, NUM_CLASSES
from agrnav.datasets.semantic_kitti import (
    DEFAULT_SHAPE,
    list_frames,
    read_prediction,
    read_target,
    resolve_sequences,
    sequences_dir,
)
from agrnav.metrics import SSCConfusion


def evaluate_prediction_files(data_root: str | Path, predictions_root: str | Path,
                              sequences: Sequence | None = None, split: str | None = "valid",
                              shape=DEFAULT_SHAPE, strict_labels: bool = False,
                              progress: Callable[..., Iterable] | None = None) -> dict:
    """Score every labelled frame of the chosen sequences against its prediction file.

    `sequences` (a list of names or ints) takes precedence over `split`. Every frame with a `.label`
    in `data_root/sequences/NN/voxels/` must have a prediction, else BadInputFileError names the
    missing file. Ground-truth raw ids outside the label map are ignored (255) unless
    `strict_labels`. `progress`, if given, wraps the frame iterable (e.g. `tqdm.tqdm`).

    Returns a JSON-safe dict: "metrics" (`SSCConfusion.compute()`: iou, precision, recall, miou,
    per_class_iou (20 fractions), frames, voxels), "frames", "class_names", "per_class" (name ->
    IoU), "sequences", "split", "confusion" (20 x 20 nested lists, rows prediction, columns
    truth), "extra_predictions" (prediction files with no labelled frame; not scored),
    "data_root", "predictions_root". `evaluate_checkpoint` returns the same "metrics"/"frames".
    """
    seqs = resolve_sequences(data_root, None if sequences is not None else split, sequences)
    seq_dir = sequences_dir(data_root)
    items = [(seq, fid) for seq in seqs for fid in list_frames(seq_dir / seq / "voxels", labelled_only=True)]
    conf = SSCConfusion(NUM_CLASSES)
    iterable = progress(items, total=len(items)) if progress is not None else items
    for seq, fid in iterable:
        target = read_target(seq_dir / seq / "voxels", fid, shape, strict_labels=strict_labels)
        pred = read_prediction(predictions_root, seq, fid, shape)
        conf.update(pred, target)
    scored = set(items)
    extra = 0
    for seq in seqs:
        pdir = Path(predictions_root) / "sequences" / seq / "predictions"
        if pdir.is_dir():
            extra += sum(1 for p in pdir.glob("*.label") if (seq, p.stem) not in scored)
    metrics = conf.compute()
    return {
        "metrics": metrics,
        "frames": metrics["frames"],
        "class_names": list(CLASS_NAMES),
        "per_class": dict(zip(CLASS_NAMES, metrics["per_class_iou"])),
        "sequences": list(seqs),
        "split": None if sequences is not None else split,
        "confusion": conf.matrix.tolist(),
        "extra_predictions": extra,
        "data_root": str(data_root),
        "predictions_root": str(predictions_root),
    }


def format_metrics_table(result: dict) -> str:
    """A plain-text table of a result: completion IoU, precision, recall, mIoU, then the IoU of each
    class 1..19 with its name, in %. `result` is a dict with a "metrics" entry (from
    `evaluate_prediction_files` or `evaluate_checkpoint`) or a bare `SSCConfusion.compute()` dict."""
    metrics = result.get("metrics", result)
    names = result.get("class_names", list(CLASS_NAMES))
    per_class = metrics["per_class_iou"]
    head = f"Semantic scene completion: {result.get('frames', metrics.get('frames', 0))} frames"
    if result.get("sequences"):
        head += f", sequences {' '.join(result['sequences'])}"
    width = max(len(n) for n in names[1:]) + 4
    lines = [head, "", f"{'metric':<{width}}{'value %':>9}"]
    for label, key in (("IoU", "iou"), ("Precision", "precision"), ("Recall", "recall"), ("mIoU", "miou")):
        lines.append(f"{label:<{width}}{100.0 * metrics[key]:>9.2f}")
    lines += ["", f"{'class':<{width}}{'IoU %':>9}"]
    for c in range(1, len(per_class)):
        lines.append(f"{f'{c:>2} {names[c]}':<{width}}{100.0 * per_class[c]:>9.2f}")
    return "\n".join(lines) + "\n"
