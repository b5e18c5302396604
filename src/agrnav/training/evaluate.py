"""Scene-completion evaluation of prediction files against SemanticKITTI-format ground truth.

The SemanticKITTI semantic scene completion protocol (Behley et al., ICCV 2019, section 4.2;
docs/facts.md section 3): predictions are `.label` files of raw ids under
`predictions_root/sequences/NN/predictions/XXXXXX.label`; ground truth is
`data_root/sequences/NN/voxels/XXXXXX.{label,invalid}`; one confusion matrix is summed over every
labelled frame and the scores come from it (`agrnav.metrics`). Besides these all-layer scores come
the same scores above the bottom `floor_layers` z layers (the headline for the robot's window, whose
layer 0 is the floor slab) and, for frames with an `.occluded` file, occupied-vs-empty scores on the
never-observed voxels above the floor (`agrnav.metrics.SSCMetrics`).

`agrnav ssc evaluate --data ROOT --predictions DIR [--split valid | --sequences ..] [--json OUT]` is a
thin wrapper over `evaluate_prediction_files` and `format_metrics_table`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from agrnav.datasets.labels import CLASS_NAMES, NUM_CLASSES
from agrnav.datasets.semantic_kitti import (
    DEFAULT_SHAPE,
    frame_paths,
    list_frames,
    read_occluded,
    read_prediction,
    read_target,
    resolve_sequences,
    sequences_dir,
)
from agrnav.errors import BadArgumentError
from agrnav.metrics import ABOVE_FLOOR_KEYS, UNOBSERVED_KEYS, SSCMetrics


def evaluate_prediction_files(data_root: str | Path, predictions_root: str | Path,
                              sequences: Sequence | None = None, split: str | None = "valid",
                              shape=DEFAULT_SHAPE, strict_labels: bool = False,
                              progress: Callable[..., Iterable] | None = None, floor_layers: int = 0) -> dict:
    """Score every labelled frame of the chosen sequences against its prediction file.

    `sequences` (a list of names or ints) takes precedence over `split`. Every frame with a `.label`
    in `data_root/sequences/NN/voxels/` must have a prediction, else BadInputFileError names the
    missing file. Ground-truth raw ids outside the label map are ignored (255) unless
    `strict_labels`. `progress`, if given, wraps the frame iterable (e.g. `tqdm.tqdm`).
    `floor_layers`: the bottom z layers left out of the `*_above_floor` (headline) scores.

    Returns a JSON-safe dict: "metrics" (`SSCMetrics.compute()`: iou, precision, recall, miou,
    per_class_iou (20 fractions), frames, voxels over all layers; floor_layers, iou_above_floor,
    precision_above_floor, recall_above_floor, miou_above_floor, per_class_iou_above_floor,
    voxels_above_floor; unobserved_precision, unobserved_recall, unobserved_iou (None when no frame
    has a never-observed scored voxel) and unobserved_voxels), "frames", "class_names", "per_class" (name ->
    IoU), "sequences", "split", "confusion" (20 x 20 nested lists, rows prediction, columns
    truth), "extra_predictions" (prediction files with no labelled frame; not scored),
    "data_root", "predictions_root". `evaluate_checkpoint` returns the same "metrics"/"frames".
    """
    if isinstance(floor_layers, bool) or not isinstance(floor_layers, int) or not 0 <= floor_layers < shape[2]:
        raise BadArgumentError(f"evaluate_prediction_files: floor_layers expected an int in [0, {shape[2]}) (the "
                               f"grid height), found {floor_layers!r}")
    seqs = resolve_sequences(data_root, None if sequences is not None else split, sequences)
    seq_dir = sequences_dir(data_root)
    items = [(seq, fid) for seq in seqs for fid in list_frames(seq_dir / seq / "voxels", labelled_only=True)]
    scores = SSCMetrics(NUM_CLASSES, floor_layers=floor_layers)
    iterable = progress(items, total=len(items)) if progress is not None else items
    for seq, fid in iterable:
        vdir = seq_dir / seq / "voxels"
        target = read_target(vdir, fid, shape, strict_labels=strict_labels)
        pred = read_prediction(predictions_root, seq, fid, shape)
        occluded = frame_paths(vdir, fid)["occluded"]
        unobserved = read_occluded(occluded, shape) if occluded.is_file() else None
        scores.update(pred, target, unobserved=unobserved)
    scored = set(items)
    extra = 0
    for seq in seqs:
        pdir = Path(predictions_root) / "sequences" / seq / "predictions"
        if pdir.is_dir():
            extra += sum(1 for p in pdir.glob("*.label") if (seq, p.stem) not in scored)
    metrics = scores.compute()
    return {
        "metrics": metrics,
        "frames": metrics["frames"],
        "class_names": list(CLASS_NAMES),
        "per_class": dict(zip(CLASS_NAMES, metrics["per_class_iou"])),
        "sequences": list(seqs),
        "split": None if sequences is not None else split,
        "confusion": scores.all.matrix.tolist(),
        "extra_predictions": extra,
        "data_root": str(data_root),
        "predictions_root": str(predictions_root),
    }


def format_metrics_table(result: dict) -> str:
    """A plain-text table of a result, in %: completion IoU, precision, recall and mIoU, then the IoU of
    each class 1..19 with its name. With above-floor scores (floor_layers > 0) these come first, as
    the headline, then the all-layer scores, then the never-observed scores when present; the class
    table then has both columns. `result` is a dict with a "metrics" entry (from
    `evaluate_prediction_files` or `evaluate_checkpoint`) or a bare `SSCConfusion.compute()` /
    `SSCMetrics.compute()` dict."""
    metrics = result.get("metrics", result)
    names = result.get("class_names", list(CLASS_NAMES))
    per_class = metrics["per_class_iou"]
    head = f"Semantic scene completion: {result.get('frames', metrics.get('frames', 0))} frames"
    if result.get("sequences"):
        head += f", sequences {' '.join(result['sequences'])}"
    floor = int(metrics.get("floor_layers", 0))
    with_floor = floor > 0 and all(k in metrics for k in ABOVE_FLOOR_KEYS)
    with_unobserved = all(metrics.get(k) is not None for k in UNOBSERVED_KEYS)
    rows = [("IoU", "iou"), ("Precision", "precision"), ("Recall", "recall"), ("mIoU", "miou")]
    lines_m: list[tuple[str, float]] = []
    if with_floor:
        lines_m += [(f"{label} above floor (z >= {floor})", metrics[f"{key}_above_floor"]) for label, key in rows]
        lines_m += [(f"{label} all layers", metrics[key]) for label, key in rows]
    else:
        lines_m += [(label, metrics[key]) for label, key in rows]
    if with_unobserved:
        where = f"never observed, z >= {floor}" if floor else "never observed"
        lines_m += [(f"{label} {where}", metrics[f"unobserved_{key}"]) for label, key in rows[:3]]
    width = max(max(len(n) for n in names[1:]) + 4, max(len(label) for label, _ in lines_m) + 2)
    lines = [head, "", f"{'metric':<{width}}{'value %':>9}"]
    lines += [f"{label:<{width}}{100.0 * value:>9.2f}" for label, value in lines_m]
    if with_floor:
        above = metrics["per_class_iou_above_floor"]
        lines += ["", f"{'class':<{width}}{'IoU % above floor':>19}{'IoU % all':>11}"]
        for c in range(1, len(per_class)):
            lines.append(f"{f'{c:>2} {names[c]}':<{width}}{100.0 * above[c]:>19.2f}{100.0 * per_class[c]:>11.2f}")
    else:
        lines += ["", f"{'class':<{width}}{'IoU %':>9}"]
        for c in range(1, len(per_class)):
            lines.append(f"{f'{c:>2} {names[c]}':<{width}}{100.0 * per_class[c]:>9.2f}")
    return "\n".join(lines) + "\n"
