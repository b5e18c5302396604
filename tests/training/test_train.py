"""Training pipeline: loss and weights against their formulas, config loading, the CPU conv
rewrite against nn.Conv3d, and end-to-end runs of the tiny preset (loss decreases, best = max,
resume replays an uninterrupted run exactly, budgets and bad folders)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.training import losses
from agrnav.training.train import (
    SubgridDilatedConv3d,
    TrainConfig,
    accelerate_conv3d_for_cpu,
    is_better,
    load_train_config,
    read_train_log,
    train,
)

TINY_GRID = (16, 16, 8)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    """4 training (sequence 00) and 2 validation (08) synthetic frames at the tiny grid."""
    from agrnav.datasets.synthetic import SynthConfig, generate_dataset

    root = tmp_path_factory.mktemp("tiny_data")
    generate_dataset(root, frames=6, grid=TINY_GRID, voxel_m=0.2, seed=0, cfg=SynthConfig(valid_fraction=0.34))
    return root


def tiny_cfg(data_root, out_dir, *extra: str) -> TrainConfig:
    return load_train_config("tiny", [f"data_root={data_root}", f"out_dir={out_dir}", *extra])


def assert_same_last_weights(a: Path, b: Path) -> None:
    """The two run folders' `last/` weights are the same tensors (up to float noise)."""
    from safetensors.torch import load_file

    wa, wb = load_file(str(a / "last" / "model.safetensors")), load_file(str(b / "last" / "model.safetensors"))
    assert wa.keys() == wb.keys()
    for k in wa:
        torch.testing.assert_close(wb[k], wa[k], atol=1e-6, rtol=1e-5, msg=k)


# ----- losses -------------------------------------------------------------------------------------------
def test_class_weights_follow_the_formula():
    counts = np.array([math.e - 0.001, math.e ** 2 - 0.001, 0.0, 1e6])
    w = losses.class_weights(counts)
    np.testing.assert_allclose(w, [1.0, 0.5, 0.0, 1.0 / math.log(1e6 + 0.001)], rtol=1e-12)


def test_semantic_kitti_weights_favour_rare_classes():
    w = losses.class_weights(losses.SEMANTIC_KITTI_CLASS_COUNTS)
    c = losses.SEMANTIC_KITTI_CLASS_COUNTS
    assert np.all(w > 0)
    # Weight order is the reverse of count order: the rarest class weighs most.
    assert np.array_equal(np.argsort(w), np.argsort(-c))
    assert w[0] == pytest.approx(1 / math.log(5.41773033e9 + 0.001))


@pytest.mark.parametrize("bad", [np.array([1.0, -1.0]), np.array([np.nan, 1.0]), np.zeros(3), np.ones(1)])
def test_class_weights_reject_bad_counts(bad):
    with pytest.raises(BadArgumentError, match="class_weights"):
        losses.class_weights(bad)


def test_count_classes_matches_bincount_and_rejects_unknown_labels():
    rng = np.random.default_rng(1)
    grids = [rng.choice(np.array([0, 3, 19, 255], dtype=np.uint8), size=(4, 5, 6)) for _ in range(3)]
    counts = losses.count_classes(grids)
    flat = np.concatenate([g.ravel() for g in grids])
    assert counts.sum() == np.count_nonzero(flat != 255)
    assert counts[3] == np.count_nonzero(flat == 3) and counts[19] == np.count_nonzero(flat == 19)
    with pytest.raises(BadArgumentError, match=r"found \[20\]"):
        losses.count_classes([np.full((2, 2, 2), 20, dtype=np.uint8)])


def test_weighted_cross_entropy_equals_hand_computed_mean():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 3, 2, 3, 2, generator=g)
    target = torch.randint(0, 3, (2, 2, 3, 2), generator=g)
    target[0, 0, 0, 0] = 255
    target[1, 1, 2, 1] = 255
    weight = torch.tensor([0.2, 1.0, 3.0])
    logp = torch.log_softmax(logits, dim=1)
    num, den = 0.0, 0.0
    for b, x, y, z in np.ndindex(2, 2, 3, 2):
        t = int(target[b, x, y, z])
        if t == 255:
            continue
        num += -float(weight[t] * logp[b, t, x, y, z])
        den += float(weight[t])
    assert float(losses.ssc_cross_entropy(logits, target, weight)) == pytest.approx(num / den, rel=1e-5)


def test_all_ignored_batch_gives_zero_loss_with_a_graph():
    logits = torch.randn(1, 20, 2, 2, 2, requires_grad=True)
    loss = losses.ssc_cross_entropy(logits, torch.full((1, 2, 2, 2), 255), None)
    loss.backward()
    assert loss.item() == 0.0 and torch.all(logits.grad == 0)


def test_cross_entropy_rejects_mismatched_shapes():
    with pytest.raises(BadArgumentError, match="ssc_cross_entropy"):
        losses.ssc_cross_entropy(torch.zeros(1, 20, 2, 2, 2), torch.zeros(1, 2, 2, 3, dtype=torch.long), None)


def test_occupancy_target_maps_classes_and_keeps_ignore():
    t = torch.tensor([0, 1, 9, 19, 255])
    assert losses.to_occupancy_target(t).tolist() == [0, 1, 1, 1, 255]
    np.testing.assert_array_equal(losses.occupancy_counts(np.arange(20)), [0, 190])


# ----- config -------------------------------------------------------------------------------------------
def test_presets_load_with_the_papers_recipe():
    sk = load_train_config("semantic_kitti")
    assert (sk.grid_shape, sk.batch_size, sk.epochs, sk.lr, sk.lr_decay) == ((256, 256, 32), 12, 80, 1e-3, 0.98)
    assert sk.class_weights == "semantic_kitti"
    syn = load_train_config("synthetic")
    assert syn.grid_shape == (64, 64, 16) and syn.voxel_m == 0.2
    assert load_train_config("tiny").grid_shape == TINY_GRID


def test_overrides_are_typed_and_strings_stay_strings(tmp_path):
    cfg = load_train_config("tiny", ["epochs=5", "train_sequences=00,01", "valid_sequences=[08]", "lr=0.01",
                                     "max_time_s=null", "model_kwargs={channels: [8, 8, 8, 8]}"], resume=True)
    assert cfg.epochs == 5 and cfg.lr == 0.01 and cfg.resume
    assert cfg.train_sequences == ("00", "01") and cfg.valid_sequences == ("08",)
    assert cfg.model_kwargs == {"channels": [8, 8, 8, 8]}
    path = tmp_path / "c.yaml"
    path.write_text("epochs: 3\nbatch_size: 1\n")
    assert load_train_config(path).epochs == 3


@pytest.mark.parametrize("override, match", [("epoch=3", "unknown key 'epoch'"), ("epochs=three", "epochs"),
                                              ("epochs=0", "epochs"), ("select_best_by=loss", "select_best_by"),
                                              ("noequals", "KEY=VALUE")])
def test_bad_overrides_are_named(override, match):
    with pytest.raises(BadConfigError, match=match):
        load_train_config("tiny", [override])


def test_unknown_config_is_named():
    with pytest.raises(BadConfigError, match="no_such_preset"):
        load_train_config("no_such_preset")


# ----- the CPU conv rewrite -----------------------------------------------------------------------------
@pytest.mark.parametrize("d, shape", [(2, (2, 3, 8, 6, 5)), (3, (1, 2, 7, 9, 4))])
def test_subgrid_dilated_conv_equals_conv3d(d, shape):
    torch.manual_seed(d)
    ref = torch.nn.Conv3d(shape[1], 4, 3, padding=d, dilation=d, bias=True)
    fast = SubgridDilatedConv3d(shape[1], 4, 3, padding=d, dilation=d, bias=True)
    fast.load_state_dict(ref.state_dict())
    x = torch.randn(shape, requires_grad=True)
    x2 = x.detach().clone().requires_grad_()
    y_ref, y = ref(x), fast(x2)
    torch.testing.assert_close(y, y_ref, atol=1e-5, rtol=1e-5)
    g = torch.randn_like(y_ref)
    y_ref.backward(g)
    y.backward(g)
    torch.testing.assert_close(x2.grad, x.grad, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(fast.weight.grad, ref.weight.grad, atol=1e-4, rtol=1e-4)


def test_accelerate_keeps_names_and_outputs():
    from agrnav.perception import build_model

    torch.manual_seed(0)
    model = build_model("sconet", grid_z=8).eval()
    x = (torch.rand(1, 1, 16, 16, 8) > 0.7).float()
    before, keys = model(x), list(model.state_dict())
    n = accelerate_conv3d_for_cpu(model)
    assert n == 4  # the dilation-2 and dilation-3 branches of the 3D head, two convs each
    assert list(model.state_dict()) == keys
    torch.testing.assert_close(model(x), before, atol=1e-5, rtol=1e-5)


# ----- training --------------------------------------------------------------------------------------------
def test_loss_decreases_over_steps_on_one_batch(tiny_data):
    from agrnav.datasets.semantic_kitti import SemanticKittiDataset
    from agrnav.perception import build_model

    torch.manual_seed(0)
    ds = SemanticKittiDataset(tiny_data, split="train", shape=TINY_GRID)
    x = torch.stack([ds[i][0] for i in range(2)])
    y = torch.stack([ds[i][1] for i in range(2)])
    counts = losses.count_classes(ds.load_numpy(i)[1] for i in range(len(ds)))
    w = torch.as_tensor(losses.class_weights(counts), dtype=torch.float32)
    model = build_model("sconet", grid_z=8)
    accelerate_conv3d_for_cpu(model)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    history = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as the tiny preset: on a busy 2-core machine 2 OpenMP threads run 3-8x slower
    try:
        for _ in range(12):
            loss = losses.ssc_cross_entropy(model(x), y, w)
            opt.zero_grad()
            loss.backward()
            opt.step()
            history.append(loss.item())
    finally:
        torch.set_num_threads(threads)
    assert history[-1] < 0.6 * history[0], history


def test_is_better_is_strict_and_ignores_nan():
    assert is_better(0.1, None) and is_better(0.2, 0.1)
    assert not is_better(0.1, 0.1) and not is_better(float("nan"), None)


def test_tiny_run_writes_logs_and_keeps_the_best_epoch(tiny_data, tmp_path):
    from agrnav.perception import load_checkpoint
    from agrnav.training.evaluate_checkpoint import evaluate_checkpoint

    out = train(tiny_cfg(tiny_data, tmp_path / "run", "epochs=3", "lr=0.01"))
    rows = read_train_log(out)
    assert [r["epoch"] for r in rows] == [1, 2, 3]
    assert all(r["steps"] == 2 and r["val_frames"] == 2 for r in rows)
    assert [r["lr"] for r in rows] == pytest.approx([0.01, 0.0098, 0.009604])
    csv_lines = (out / "metrics.csv").read_text().splitlines()
    assert len(csv_lines) == 4 and csv_lines[0].startswith("epoch,")
    values = [r["val_miou"] for r in rows]
    best_epoch = 1 + int(np.argmax(values))  # argmax takes the first of ties, as the strict ">" does
    state = json.loads((out / "best" / "train_state.json").read_text())
    assert state["epoch"] == best_epoch and state["value"] == pytest.approx(max(values))
    assert [r["best"] for r in rows][best_epoch - 1]
    # The best folder holds the weights of that epoch: evaluating it reproduces the logged score.
    model, ckpt = load_checkpoint(out / "best")
    assert ckpt.model_name == "sconet" and tuple(ckpt.grid_shape) == TINY_GRID
    res = evaluate_checkpoint(out / "best", tiny_data, split="valid")
    assert res["frames"] == 2
    assert res["metrics"]["miou"] == pytest.approx(max(values), abs=1e-9)
    assert res["metrics"]["iou"] == pytest.approx(rows[best_epoch - 1]["val_iou"], abs=1e-9)
    last = evaluate_checkpoint(out / "last", tiny_data, split="valid")
    assert last["metrics"]["iou"] == pytest.approx(rows[-1]["val_iou"], abs=1e-9)


def test_resume_replays_an_uninterrupted_run(tiny_data, tmp_path):

    straight = train(tiny_cfg(tiny_data, tmp_path / "a", "epochs=2"))
    half = train(tiny_cfg(tiny_data, tmp_path / "b", "epochs=1"))
    assert [r["epoch"] for r in read_train_log(half)] == [1]
    resumed = train(load_train_config("tiny", [f"data_root={tiny_data}", f"out_dir={tmp_path / 'b'}", "epochs=2"],
                                      resume=True))
    rows_a, rows_b = read_train_log(straight), read_train_log(resumed)
    assert [r["epoch"] for r in rows_b] == [1, 2] and [r["global_step"] for r in rows_b] == [2, 4]
    assert rows_b[1]["train_loss"] == pytest.approx(rows_a[1]["train_loss"], rel=1e-6)
    assert rows_b[1]["lr"] == pytest.approx(rows_a[1]["lr"])
    assert_same_last_weights(straight, resumed)
    sa = torch.load(straight / "last" / "trainer_state.pt", weights_only=True)
    sb = torch.load(resumed / "last" / "trainer_state.pt", weights_only=True)
    assert sa["scheduler"] == sb["scheduler"] and sa["epoch"] == sb["epoch"] == 2
    # provenance: one record per run of the folder, each completed, the resumed run appended
    from agrnav.provenance import read_provenance

    runs = read_provenance(resumed)["runs"]
    assert len(runs) == 2 and [r["status"] for r in runs] == ["completed", "completed"]
    assert all(r["extra"]["kind"] == "train" and r["ended_utc"] for r in runs)


def test_a_run_copied_elsewhere_resumes_there_and_the_original_stays(tiny_data, tmp_path):
    """out_dir may change at resume (the run folder copied or moved): the copy continues to the uninterrupted run
    and the original folder is left as it was."""
    import shutil


    straight = train(tiny_cfg(tiny_data, tmp_path / "a", "epochs=2"))
    half = train(tiny_cfg(tiny_data, tmp_path / "b", "epochs=1"))
    before = (half / "train_log.jsonl").read_bytes()
    shutil.copytree(half, tmp_path / "c")
    resumed = train(tiny_cfg(tiny_data, tmp_path / "c", "epochs=2", "resume=true"))
    assert [r["epoch"] for r in read_train_log(resumed)] == [1, 2]
    assert read_train_log(resumed)[1]["train_loss"] == pytest.approx(read_train_log(straight)[1]["train_loss"],
                                                                     rel=1e-6)
    assert_same_last_weights(straight, resumed)
    assert (half / "train_log.jsonl").read_bytes() == before and len(read_train_log(half)) == 1
    # the copy's saved config names where it is now
    assert str(tmp_path / "c") in (resumed / "config.yaml").read_text()


def test_resume_refuses_a_changed_config_and_a_missing_state(tiny_data, tmp_path):
    with pytest.raises(BadArgumentError, match="trainer state"):
        train(tiny_cfg(tiny_data, tmp_path / "none", "resume=true"))
    out = train(tiny_cfg(tiny_data, tmp_path / "r", "epochs=1", "max_steps_per_epoch=1"))
    with pytest.raises(BadArgumentError, match="new output folder"):
        train(tiny_cfg(tiny_data, out))
    with pytest.raises(BadConfigError, match="lr"):
        train(tiny_cfg(tiny_data, out, "resume=true", "lr=0.5", "epochs=2"))


def test_time_budget_stops_validates_and_saves(tiny_data, tmp_path):
    out = train(tiny_cfg(tiny_data, tmp_path / "t", "epochs=50", "max_time_s=1e-6"))
    rows = read_train_log(out)
    assert len(rows) == 1 and rows[0]["steps"] == 1 and rows[0]["stopped_by_time"]
    assert (out / "best" / "model.safetensors").is_file()
    # The budget is over all runs of the folder: resuming with the same budget does no more work.
    again = train(tiny_cfg(tiny_data, out, "epochs=50", "max_time_s=1e-6", "resume=true"))
    assert len(read_train_log(again)) == 1


def test_occupancy_model_trains_on_two_classes(tiny_data, tmp_path):
    from agrnav.training.evaluate_checkpoint import evaluate_checkpoint

    out = train(tiny_cfg(tiny_data, tmp_path / "o", "model=opnet", "epochs=1", "select_best_by=iou"))
    counts = json.loads((out / "class_counts.json").read_text())["counts"]
    assert len(counts) == 20
    res = evaluate_checkpoint(out / "best", tiny_data, split="valid")
    assert res["num_classes"] == 2 and len(res["metrics"]["per_class_iou"]) == 2
    # With two classes the "mIoU" is the occupied class's IoU, which is the completion IoU.
    assert res["metrics"]["miou"] == pytest.approx(res["metrics"]["iou"])
    assert res["metrics"]["iou"] == pytest.approx(read_train_log(out)[0]["val_iou"], abs=1e-9)


def test_evaluate_checkpoint_writes_prediction_files(tiny_data, tmp_path):
    from agrnav.datasets.semantic_kitti import read_prediction
    from agrnav.training.evaluate import evaluate_prediction_files
    from agrnav.training.evaluate_checkpoint import evaluate_checkpoint

    out = train(tiny_cfg(tiny_data, tmp_path / "p", "epochs=1", "max_steps_per_epoch=1"))
    pred_root = tmp_path / "pred"
    res = evaluate_checkpoint(out / "best", tiny_data, split="valid", write_predictions_to=pred_root)
    grid = read_prediction(pred_root, "08", "000000", shape=TINY_GRID)
    assert grid.shape == TINY_GRID and grid.max() < 20
    from_files = evaluate_prediction_files(tiny_data, pred_root, shape=TINY_GRID, split="valid")
    assert from_files["metrics"]["iou"] == pytest.approx(res["metrics"]["iou"])
    assert from_files["metrics"]["miou"] == pytest.approx(res["metrics"]["miou"])


@pytest.mark.parametrize("damage", ["state_truncated", "state_foreign", "old_state_weights_garbage"])
def test_resume_over_a_damaged_last_folder_is_an_error_naming_the_file(tiny_data, tmp_path, damage):
    from agrnav.errors import BadInputFileError

    out = train(tiny_cfg(tiny_data, tmp_path / "d", "epochs=1", "max_steps_per_epoch=1"))
    last = out / "last"
    if damage == "state_truncated":
        target = last / "trainer_state.pt"
        target.write_bytes(target.read_bytes()[:100])
    elif damage == "state_foreign":
        target = last / "trainer_state.pt"
        torch.save({"epoch": 1}, target)
    else:  # a state of an earlier version (no weights of its own) resumes from last/'s weights: garbage there
        state = torch.load(last / "trainer_state.pt", weights_only=True)
        torch.save({k: v for k, v in state.items() if k not in ("model", "row", "info")}, last / "trainer_state.pt")
        target = last / "model.safetensors"
        target.write_bytes(b"not a safetensors file")
    before = target.read_bytes()
    with pytest.raises(BadInputFileError, match=str(target)):
        train(tiny_cfg(tiny_data, out, "resume=true", "epochs=2", "max_steps_per_epoch=1"))
    assert target.read_bytes() == before  # nothing of the previous run was touched


def _same_run(a, b):
    """The same epochs, losses, scores and final weights (wall-clock fields aside), and a metrics.csv row per
    log row."""
    import csv


    assert _strip_times(a) == _strip_times(b)
    with (b / "metrics.csv").open() as f:
        assert [int(r["epoch"]) for r in csv.DictReader(f)] == [r["epoch"] for r in read_train_log(b)]
    assert_same_last_weights(a, b)


def _strip_times(out):
    """The log with its wall-clock fields set to 0 (they differ between two runs of the same work)."""
    rows = read_train_log(out)
    for r in rows:
        for k in [k for k in r if "time" in k or k.endswith("_s")]:
            r[k] = 0
    return rows


def test_a_run_killed_after_its_trainer_state_resumes_to_the_uninterrupted_run(tiny_data, tmp_path):
    # Killed right after the epoch-2 state was written, before its copies (last/ and the log row): the state is
    # the resume point, and the resumed run writes the copies from it.
    import shutil

    straight = train(tiny_cfg(tiny_data, tmp_path / "a", "epochs=2"))
    killed = train(tiny_cfg(tiny_data, tmp_path / "b", "epochs=1"))
    shutil.copy(straight / "last" / "trainer_state.pt", killed / "last" / "trainer_state.pt")
    assert len(read_train_log(killed)) == 1
    resumed = train(tiny_cfg(tiny_data, killed, "epochs=2", "resume=true"))
    assert [r["epoch"] for r in read_train_log(resumed)] == [1, 2]
    assert read_train_log(resumed)[1] == read_train_log(straight)[1]  # the state's own row, times included
    _same_run(straight, resumed)
    info = json.loads((resumed / "last" / "train_state.json").read_text())
    assert info == json.loads((straight / "last" / "train_state.json").read_text())


def test_a_kill_while_the_trainer_state_is_written_keeps_the_previous_epoch(tiny_data, tmp_path, monkeypatch):
    import agrnav.training.train_state as ts

    straight = train(tiny_cfg(tiny_data, tmp_path / "a", "epochs=2"))
    real_replace, calls = ts.os.replace, []

    def dies_on_the_second_state(src, dst):
        calls.append(dst)
        if str(dst).endswith("trainer_state.pt") and sum(str(c).endswith("trainer_state.pt") for c in calls) == 2:
            raise KeyboardInterrupt  # the process dies with the new state half written in the temporary
        return real_replace(src, dst)

    monkeypatch.setattr(ts.os, "replace", dies_on_the_second_state)
    with pytest.raises(KeyboardInterrupt):
        train(tiny_cfg(tiny_data, tmp_path / "b", "epochs=2"))
    monkeypatch.undo()
    b = tmp_path / "b"
    assert torch.load(b / "last" / "trainer_state.pt", weights_only=True)["epoch"] == 1  # the previous one, whole
    resumed = train(tiny_cfg(tiny_data, b, "epochs=2", "resume=true"))
    _same_run(straight, resumed)


def test_a_damaged_last_copy_is_written_again_from_the_trainer_state(tiny_data, tmp_path):
    straight = train(tiny_cfg(tiny_data, tmp_path / "a", "epochs=2"))
    out = train(tiny_cfg(tiny_data, tmp_path / "b", "epochs=1"))
    (out / "last" / "model.safetensors").write_bytes(b"not a safetensors file")
    resumed = train(tiny_cfg(tiny_data, out, "epochs=2", "resume=true"))
    _same_run(straight, resumed)  # the weights of last/ readable again, and the uninterrupted run's


def test_init_from_starts_at_the_checkpoint_and_refuses_another_model(tiny_data, tmp_path):
    from agrnav.errors import CheckpointMismatchError
    from agrnav.perception.checkpoint import load_checkpoint

    first = train(tiny_cfg(tiny_data, tmp_path / "a", "epochs=1"))
    start, _ = load_checkpoint(first / "last")
    # a learning rate so small that one epoch cannot move the weights visibly: they are the init's
    tuned = train(tiny_cfg(tiny_data, tmp_path / "b", "epochs=1", "lr=1e-12", "seed=7",
                           f"init_from={first / 'last'}"))
    after, _ = load_checkpoint(tuned / "last")
    fresh = train(tiny_cfg(tiny_data, tmp_path / "c", "epochs=1", "lr=1e-12", "seed=7"))
    other, _ = load_checkpoint(fresh / "last")
    # the parameters (batch-norm running statistics move whatever the learning rate)
    p_start, p_after, p_other = (dict(m.named_parameters()) for m in (start, after, other))
    for k, v in p_start.items():
        assert torch.allclose(p_after[k], v, atol=1e-6), k
    assert any(not torch.allclose(p_other[k], v, atol=1e-6) for k, v in p_start.items())
    with pytest.raises(CheckpointMismatchError, match="model_name"):
        train(tiny_cfg(tiny_data, tmp_path / "d", "epochs=1", "model=opnet", f"init_from={first / 'last'}"))
