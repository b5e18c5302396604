"""Evaluation of prediction files: scores equal the in-memory oracle; missing files are named."""

import json

import numpy as np
import pytest

from agrnav.datasets import semantic_kitti as sk
from agrnav.datasets.labels import CLASS_NAMES, learning_to_raw
from agrnav.errors import BadInputFileError
from agrnav.metrics import SSCConfusion
from agrnav.training.evaluate import evaluate_prediction_files, format_metrics_table

SHAPE = (8, 8, 4)


def _dataset(tmp_path, seqs=("00", "08"), frames=(0, 5, 10), seed=0):
    """Ground truth under data/, predictions (truth with ~30% of voxels changed) under pred/."""
    rng = np.random.default_rng(seed)
    data, pred = tmp_path / "data", tmp_path / "pred"
    arrays = {}
    for seq in seqs:
        for f in frames:
            classes = rng.choice(20, size=SHAPE, p=np.r_[0.6, np.full(19, 0.4 / 19)]).astype(np.uint8)
            invalid = rng.random(SHAPE) < 0.1
            raw = learning_to_raw(classes)
            raw[rng.random(SHAPE) < 0.05] = 52  # other-structure: known id, not scored
            sk.write_frame(data / "sequences" / seq / "voxels", f, classes > 0, raw, invalid)
            guess = classes.copy()
            flip = rng.random(SHAPE) < 0.3
            guess[flip] = rng.integers(0, 20, size=int(flip.sum()))
            sk.write_prediction(pred, seq, f, guess)
            target = sk.completion_target(raw, invalid)
            arrays[(seq, f)] = (guess, target)
    return data, pred, arrays


def test_scores_equal_in_memory_oracle(tmp_path):
    data, pred, arrays = _dataset(tmp_path)
    r = evaluate_prediction_files(data, pred, split="valid", shape=SHAPE)
    conf = SSCConfusion()
    for (seq, _), (guess, target) in arrays.items():
        if seq == "08":
            conf.update(guess, target)
    want = conf.compute()
    assert r["frames"] == 3 and r["sequences"] == ["08"] and r["split"] == "valid"
    assert {k: r["metrics"][k] for k in want} == want  # the all-layer keys and values of SSCConfusion
    # floor_layers 0: the above-floor scores are the all-layer ones; no .occluded files: no unobserved scores
    assert r["metrics"]["iou_above_floor"] == want["iou"] and r["metrics"]["miou_above_floor"] == want["miou"]
    assert r["metrics"]["unobserved_iou"] is None and r["metrics"]["unobserved_voxels"] == 0
    assert r["confusion"] == conf.matrix.tolist()
    assert r["class_names"] == list(CLASS_NAMES) and r["per_class"]["car"] == want["per_class_iou"][1]
    assert 0.2 < r["metrics"]["iou"] < 0.95  # a real, imperfect score (not trivially 0 or 1)
    json.dumps(r)  # JSON-safe
    # the unscored raw id 52 and invalid voxels are left out of the matrix
    assert r["metrics"]["voxels"] == sum(int((t != 255).sum()) for (s, _), (_, t) in arrays.items() if s == "08")


def test_sequences_override_split(tmp_path):
    data, pred, arrays = _dataset(tmp_path)
    r = evaluate_prediction_files(data, pred, sequences=[0, "08"], shape=SHAPE)
    assert r["frames"] == 6 and r["sequences"] == ["00", "08"] and r["split"] is None
    conf = SSCConfusion()
    for guess, target in arrays.values():
        conf.update(guess, target)
    assert r["confusion"] == conf.matrix.tolist()


def test_perfect_predictions(tmp_path):
    data, pred, arrays = _dataset(tmp_path, seqs=("08",), frames=(0,))
    guess, target = arrays[("08", 0)]
    perfect = np.where(target == 255, 0, target).astype(np.uint8)
    sk.write_prediction(pred, 8, 0, perfect)
    r = evaluate_prediction_files(data, pred, shape=SHAPE)
    m = r["metrics"]
    assert m["iou"] == 1.0 and m["precision"] == 1.0 and m["recall"] == 1.0


def test_missing_prediction_is_named(tmp_path):
    data, pred, _ = _dataset(tmp_path)
    sk.prediction_path(pred, 8, 5).unlink()
    with pytest.raises(BadInputFileError, match=r"08[/\\]predictions[/\\]000005\.label: expected a prediction"):
        evaluate_prediction_files(data, pred, shape=SHAPE)


def test_bad_ground_truth_named(tmp_path):
    data, pred, _ = _dataset(tmp_path)
    (data / "sequences" / "08" / "voxels" / "000010.invalid").unlink()
    with pytest.raises(BadInputFileError, match=r"000010\.invalid: expected the ground-truth \.invalid"):
        evaluate_prediction_files(data, pred, shape=SHAPE)
    with pytest.raises(BadInputFileError, match=r"000000\.label: expected 1024 bytes.*found 512"):  # wrong grid shape
        evaluate_prediction_files(data, pred, sequences=["00"], shape=(16, 8, 4))
    with pytest.raises(BadInputFileError, match="split 'test'"):
        evaluate_prediction_files(data, pred, split="test", shape=SHAPE)


def test_extra_predictions_counted(tmp_path):
    data, pred, _ = _dataset(tmp_path, seqs=("08",), frames=(0,))
    sk.write_prediction(pred, 8, 995, np.zeros(SHAPE, np.uint8))
    r = evaluate_prediction_files(data, pred, shape=SHAPE)
    assert r["frames"] == 1 and r["extra_predictions"] == 1


def test_progress_hook_sees_every_frame(tmp_path):
    data, pred, _ = _dataset(tmp_path)
    seen = []

    def progress(items, total):
        assert total == 3
        for it in items:
            seen.append(it)
            yield it

    evaluate_prediction_files(data, pred, shape=SHAPE, progress=progress)
    assert seen == [("08", "000000"), ("08", "000005"), ("08", "000010")]


def test_table_shows_the_numbers():
    conf = SSCConfusion()
    conf.update(np.array([1, 1, 9, 0]), np.array([1, 9, 9, 9]))
    r = conf.compute()
    r["sequences"] = ["08"]
    text = format_metrics_table(r)
    # the nested form (evaluate_prediction_files / evaluate_checkpoint) prints the same table
    assert format_metrics_table({"metrics": r, "frames": 1, "sequences": ["08"]}) == text
    lines = text.splitlines()
    assert lines[0] == "Semantic scene completion: 1 frames, sequences 08"
    # pairs (1,1) (1,9) (9,9) (0,9): C[1:,1:] = 3, precision 3/3, recall 3/4, IoU 3/(4 - 0); car 1/2, road 1/3
    assert any(line.split() == ["Precision", "100.00"] for line in lines)
    assert any(line.split() == ["Recall", "75.00"] for line in lines)
    assert any(line.split() == ["IoU", "75.00"] for line in lines)
    assert any(line.split() == ["1", "car", "50.00"] for line in lines)
    assert any(line.split() == ["9", "road", "33.33"] for line in lines)
    assert any(line.split() == ["mIoU", f"{100 * (0.5 + 1 / 3) / 19:.2f}"] for line in lines)
    assert sum(1 for line in lines if line[:2].strip().isdigit()) == 19
