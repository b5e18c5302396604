"""Training on loop data (our extension): 2-channel input (occupied, observed free), the loss weight of
never-observed voxels against a brute-force sum, the above-floor and never-observed validation
metrics through train / evaluate_checkpoint / evaluate_prediction_files, bf16 autocast, the loop
preset, a one-window over-fit and a resumed 2-channel run."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import torch

from agrnav.datasets import semantic_kitti as sk
from agrnav.datasets.labels import learning_to_raw
from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.metrics import SSCMetrics
from agrnav.training import losses
from agrnav.training.train import (
    TrainConfig,
    accelerate_conv3d_for_cpu,
    build_train_model,
    load_train_config,
    read_train_log,
    train,
)

GRID = (16, 16, 8)


def loop_window(rng: np.random.Generator, shape=GRID):
    """A window as the simulator's loop sees it: a road floor (layer 0) with boxes of building and
    car; a sensor looking along +x observes, in every (y, z) row, free voxels up to the first
    occupied one, which it observes occupied; everything behind is never observed.
    Returns (learning classes, observed occupied, observed free, never observed)."""
    nx, ny, nz = shape
    classes = np.zeros(shape, np.uint8)
    classes[:, :, 0] = 9
    for k in range(5):
        x0, y0 = rng.integers(2, nx - 3), rng.integers(0, ny - 3)
        sx, sy, h = rng.integers(2, 5), rng.integers(2, 5), rng.integers(2, nz)
        classes[x0:x0 + sx, y0:y0 + sy, 1:h] = (13, 1)[k % 2]
    hits = np.cumsum(classes > 0, axis=0)
    seen = (classes > 0) & (hits == 1)
    free = hits == 0
    return classes, seen, free, ~seen & ~free


def write_loop_root(root, n_train=4, n_valid=2, seed=0, shape=GRID):
    """Loop-data frames: sequence 00 (train) and 08 (valid), with .free and .occluded files; the
    last x slab has no ground truth (.invalid)."""
    rng = np.random.default_rng(seed)
    for seq, n in (("00", n_train), ("08", n_valid)):
        for f in range(n):
            classes, seen, free, unobserved = loop_window(rng, shape)
            invalid = np.zeros(shape, bool)
            invalid[-1] = True
            sk.write_frame(root / "sequences" / seq / "voxels", f, seen, learning_to_raw(classes), invalid,
                           occluded=unobserved, free=free)
    return root


@pytest.fixture(scope="module")
def loop_data(tmp_path_factory):
    return write_loop_root(tmp_path_factory.mktemp("loop_data"))


def loop_cfg(data_root, out_dir, *extra: str) -> TrainConfig:
    return load_train_config("tiny", [f"data_root={data_root}", f"out_dir={out_dir}", "in_channels=2",
                                      "floor_layers=1", "unobserved_weight=4", "select_best_by=miou_above_floor",
                                      *extra])


# ----- the never-observed loss weight -----------------------------------------------------------------------
def _loss_case(seed=0):
    g = torch.Generator().manual_seed(seed)
    logits = torch.randn(2, 4, 3, 2, 3, generator=g)
    target = torch.randint(0, 4, (2, 3, 2, 3), generator=g)
    target[0, 0, 0, 0] = 255
    target[1, 2, 1, 2] = 255
    unobserved = torch.rand(2, 3, 2, 3, generator=g) < 0.5
    weight = torch.tensor([0.3, 1.0, 2.0, 0.7])
    return logits, target, unobserved, weight


def test_unobserved_weight_1_is_the_plain_loss_bit_for_bit():
    logits, target, unobserved, weight = _loss_case()
    plain = losses.ssc_cross_entropy(logits, target, weight)
    assert torch.equal(losses.ssc_cross_entropy(logits, target, weight, unobserved, 1.0), plain)
    assert torch.equal(losses.ssc_cross_entropy(logits, target, None, unobserved), losses.ssc_cross_entropy(
        logits, target, None))


@pytest.mark.parametrize("u", [0.0, 0.25, 3.5])
@pytest.mark.parametrize("with_class_weights", [True, False])
def test_weighted_loss_equals_the_brute_force_sum(u, with_class_weights):
    logits, target, unobserved, weight = _loss_case(1)
    w_class = weight if with_class_weights else torch.ones(4)
    logp = torch.log_softmax(logits, dim=1)
    num = den = 0.0
    for b, x, y, z in np.ndindex(*target.shape):
        t = int(target[b, x, y, z])
        if t == 255:
            continue
        w = float(w_class[t]) * (u if bool(unobserved[b, x, y, z]) else 1.0)
        num += -w * float(logp[b, t, x, y, z])
        den += w
    got = losses.ssc_cross_entropy(logits, target, weight if with_class_weights else None, unobserved, u)
    assert float(got) == pytest.approx(num / den, rel=1e-5)


def test_weighted_loss_invariants():
    logits, target, unobserved, weight = _loss_case(2)
    plain = float(losses.ssc_cross_entropy(logits, target, weight))
    everywhere = torch.ones_like(unobserved)
    # the same factor on every voxel cancels in the weighted mean
    assert float(losses.ssc_cross_entropy(logits, target, weight, everywhere, 2.5)) == pytest.approx(plain, rel=1e-6)
    # weight 0 is the plain loss with the never-observed voxels ignored, and gives them no gradient
    leaf = logits.clone().requires_grad_()
    zero = losses.ssc_cross_entropy(leaf, target, weight, unobserved, 0.0)
    masked = torch.where(unobserved, 255, target)
    assert zero.item() == pytest.approx(float(losses.ssc_cross_entropy(logits, masked, weight)), rel=1e-6)
    zero.backward()
    assert torch.all(leaf.grad.permute(0, 2, 3, 4, 1)[unobserved] == 0)
    assert leaf.grad.abs().sum() > 0
    # all never observed at weight 0: zero loss with a graph, not NaN
    leaf2 = logits.clone().requires_grad_()
    none = losses.ssc_cross_entropy(leaf2, target, weight, everywhere, 0.0)
    none.backward()
    assert none.item() == 0.0 and torch.all(leaf2.grad == 0)


def test_weighted_loss_bad_arguments():
    logits, target, unobserved, weight = _loss_case()
    with pytest.raises(BadArgumentError, match=r"unobserved_weight expected a finite number >= 0, found -1"):
        losses.ssc_cross_entropy(logits, target, weight, unobserved, -1.0)
    with pytest.raises(BadArgumentError, match=r"unobserved expected the target's shape \(2, 3, 2, 3\)"):
        losses.ssc_cross_entropy(logits, target, weight, unobserved[:, :2], 2.0)


# ----- config -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("override, match", [
    ("in_channels=3", r"in_channels: expected 1 \(occupancy\) or 2"),
    ("unobserved_weight=-0.5", "unobserved_weight: expected a finite number >= 0"),
    ("floor_layers=8", r"floor_layers: expected an int in \[0, grid_shape\[2\] = 8\)"),
    ("amp=fp16", "amp"),
    ("model_kwargs={in_channels: 2}", r"model_kwargs\['in_channels'\]: expected TrainConfig.in_channels \(1\)"),
])
def test_bad_loop_settings_are_named(override, match):
    with pytest.raises(BadConfigError, match=match):
        load_train_config("tiny", [override])


def test_in_channels_lives_in_train_config_and_reaches_model_kwargs():
    two = load_train_config("tiny", ["in_channels=2", "model_kwargs={in_channels: 2}"])
    model, kwargs = build_train_model(two)
    assert kwargs == {"in_channels": 2, "grid_z": 8} and model.in_channels == 2
    model, kwargs = build_train_model(load_train_config("tiny", ["in_channels=2", "model=opnet"]))
    assert kwargs == {"in_channels": 2, "grid_z": 8} and model.in_channels == 2
    # 1 channel: model_kwargs as they always were, so 1-channel checkpoints' configs are unchanged
    model, kwargs = build_train_model(load_train_config("tiny"))
    assert kwargs == {"grid_z": 8} and model.in_channels == 1


def test_loop_preset():
    cfg = load_train_config("loop")
    assert (cfg.in_channels, cfg.floor_layers, cfg.unobserved_weight) == (2, 1, 4.0)
    assert cfg.select_best_by == "miou_above_floor" and cfg.class_weights == "train_split"
    assert cfg.grid_shape == (64, 64, 16) and cfg.voxel_m == 0.2
    synthetic = load_train_config("synthetic")
    same = {k for k in ("model", "epochs", "batch_size", "lr", "lr_decay", "flip_augment", "max_steps_per_epoch")
            if getattr(cfg, k) == getattr(synthetic, k)}
    assert same == {"model", "epochs", "batch_size", "lr", "lr_decay", "flip_augment", "max_steps_per_epoch"}


# ----- a one-window over-fit with 2 channels ----------------------------------------------------------------
def test_two_channel_sconet_overfits_one_window_hidden_voxels_included():
    """A small 2-channel SCONet learns one 16 x 16 x 8 window, its never-observed voxels included,
    in a few seconds on one thread: the network reads both channels and completes occluded space."""
    from agrnav.perception import build_model

    classes, seen, free, unobserved = loop_window(np.random.default_rng(0))
    x = torch.from_numpy(np.stack([seen, free]).astype(np.float32))[None]
    y = torch.from_numpy(classes.astype(np.int64))[None]
    u = torch.from_numpy(unobserved)[None]
    assert 0.1 < unobserved.mean() < 0.6  # the window has hidden space to complete
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        torch.manual_seed(0)
        model = build_model("sconet", grid_z=GRID[2], in_channels=2, channels=(8, 8, 8, 8))
        accelerate_conv3d_for_cpu(model)
        opt = torch.optim.Adam(model.parameters(), lr=1e-2)
        t0 = time.monotonic()
        first = None
        for _ in range(150):
            loss = losses.ssc_cross_entropy(model(x), y, None, u, 4.0)
            first = loss.item() if first is None else first
            opt.zero_grad()
            loss.backward()
            opt.step()
        seconds = time.monotonic() - t0
        with torch.no_grad():
            pred = model.eval()(x).argmax(1)
    finally:
        torch.set_num_threads(threads)
    assert loss.item() < 0.05 * first
    m = SSCMetrics(20)
    m.update(pred[0], y[0].to(torch.uint8), unobserved=unobserved)
    r = m.compute()
    assert r["iou"] > 0.95 and r["unobserved_iou"] > 0.9, r
    assert float((pred == y).float().mean()) > 0.98
    assert seconds < 40, seconds


# ----- train / evaluate on 2-channel loop data ----------------------------------------------------------------
def test_two_channel_training_resumes_and_scores_above_the_floor(loop_data, tmp_path):
    from safetensors.torch import load_file

    from agrnav.perception import Predictor, load_checkpoint
    from agrnav.training.evaluate_checkpoint import evaluate_checkpoint

    straight = train(loop_cfg(loop_data, tmp_path / "a", "epochs=2"))
    half = train(loop_cfg(loop_data, tmp_path / "b", "epochs=1"))
    resumed = train(load_train_config("tiny", [f"data_root={loop_data}", f"out_dir={half}", "in_channels=2",
                                               "floor_layers=1", "unobserved_weight=4",
                                               "select_best_by=miou_above_floor", "epochs=2"], resume=True))
    rows_a, rows_b = read_train_log(straight), read_train_log(resumed)
    assert [r["epoch"] for r in rows_b] == [1, 2]
    assert rows_b[1]["train_loss"] == pytest.approx(rows_a[1]["train_loss"], rel=1e-6)
    wa, wb = load_file(str(straight / "last" / "model.safetensors")), load_file(str(resumed / "last" /
                                                                                     "model.safetensors"))
    for k in wa:
        torch.testing.assert_close(wb[k], wa[k], atol=1e-6, rtol=1e-5, msg=k)
    # the headline metric picks the best epoch; the never-observed scores exist (the frames have .occluded)
    values = [r["val_miou_above_floor"] for r in rows_a]
    best_epoch = int(np.argmax(values)) + 1
    assert [r["best"] for r in rows_a][best_epoch - 1]
    assert all(r["val_unobserved_iou"] is not None and math.isfinite(r["val_unobserved_iou"]) for r in rows_a)
    assert all(r["val_iou_above_floor"] != r["val_iou"] for r in rows_a)  # the floor layer holds scored voxels

    model, cfg = load_checkpoint(straight / "best")
    assert cfg.in_channels == 2 and cfg.model_kwargs["in_channels"] == 2 and model.in_channels == 2
    res = evaluate_checkpoint(straight / "best", loop_data, split="valid", floor_layers=1)
    assert res["in_channels"] == 2 and res["frames"] == 2
    for key in ("iou", "miou", "iou_above_floor", "miou_above_floor", "unobserved_iou", "unobserved_recall"):
        assert res["metrics"][key] == pytest.approx(rows_a[best_epoch - 1][f"val_{key}"], abs=1e-9), key
    # the same scores from the navigation Predictor fed (occupied, free) and the numpy SSCMetrics
    predictor = Predictor(model, cfg)
    oracle = SSCMetrics(20, floor_layers=1)
    for fid in ("000000", "000001"):
        fr = sk.read_frame(loop_data / "sequences" / "08" / "voxels", fid, GRID)
        _, classes = predictor.predict(fr.input, fr.free)
        oracle.update(classes, fr.target(), unobserved=fr.occluded)
    want = oracle.compute()
    for key in ("iou", "precision", "recall", "miou", "iou_above_floor", "precision_above_floor",
                "recall_above_floor", "miou_above_floor", "unobserved_precision", "unobserved_recall",
                "unobserved_iou", "voxels_above_floor", "unobserved_voxels"):
        assert res["metrics"][key] == pytest.approx(want[key], abs=1e-9), key


def test_bf16_autocast_training_runs_and_lowers_the_loss(loop_data, tmp_path):
    out = train(loop_cfg(loop_data, tmp_path / "bf16", "amp=bf16", "epochs=3", "max_steps_per_epoch=2",
                         "lr=0.01", "flip_augment=false", "batch_size=4"))
    rows = read_train_log(out)
    losses_ = [r["train_loss"] for r in rows]
    assert all(math.isfinite(v) for v in losses_) and losses_[-1] < losses_[0], losses_
    assert all(math.isfinite(r["val_iou_above_floor"]) for r in rows)


def test_evaluate_prediction_files_above_floor_and_unobserved(loop_data, tmp_path):
    from agrnav.training.evaluate import evaluate_prediction_files, format_metrics_table

    rng = np.random.default_rng(4)
    oracle = SSCMetrics(20, floor_layers=2)
    vdir = loop_data / "sequences" / "08" / "voxels"
    for fid in ("000000", "000001"):
        fr = sk.read_frame(vdir, fid, GRID)
        guess = sk.raw_to_learning(fr.label).copy()
        noise = rng.random(GRID) < 0.2
        guess[noise] = rng.integers(0, 20, size=int(noise.sum()))
        sk.write_prediction(tmp_path / "pred", "08", fid, guess)
        oracle.update(guess, fr.target(), unobserved=fr.occluded)
    res = evaluate_prediction_files(loop_data, tmp_path / "pred", split="valid", shape=GRID, floor_layers=2)
    assert res["metrics"] == oracle.compute()
    assert res["metrics"]["unobserved_voxels"] > 0 and res["metrics"]["floor_layers"] == 2
    # the table leads with the above-floor scores, then all layers, then the never-observed row
    lines = format_metrics_table(res).splitlines()
    labels = [" ".join(line.split()[:-1]) for line in lines[3:14]]
    assert labels == ["IoU above floor (z >= 2)", "Precision above floor (z >= 2)", "Recall above floor (z >= 2)",
                      "mIoU above floor (z >= 2)", "IoU all layers", "Precision all layers", "Recall all layers",
                      "mIoU all layers", "IoU never observed, z >= 2", "Precision never observed, z >= 2",
                      "Recall never observed, z >= 2"]
    assert lines[3].split()[-1] == f"{100 * res['metrics']['iou_above_floor']:.2f}"
    assert lines[7].split()[-1] == f"{100 * res['metrics']['iou']:.2f}"
    assert lines[11].split()[-1] == f"{100 * res['metrics']['unobserved_iou']:.2f}"
    car = next(line for line in lines if line.split()[:2] == ["1", "car"])
    assert car.split()[2:] == [f"{100 * res['metrics']['per_class_iou_above_floor'][1]:.2f}",
                               f"{100 * res['metrics']['per_class_iou'][1]:.2f}"]
    with pytest.raises(BadArgumentError, match=r"floor_layers expected an int in \[0, 8\)"):
        evaluate_prediction_files(loop_data, tmp_path / "pred", split="valid", shape=GRID, floor_layers=8)


@pytest.mark.parametrize("native", [True, False])
def test_amp_auto_is_bf16_only_where_the_cpu_has_it_and_the_run_records_which(loop_data, tmp_path, monkeypatch,
                                                                             native):
    import agrnav.perception.predictor as predictor
    from agrnav.config import load_yaml
    from agrnav.training.train_config import TrainConfig, resolve_amp

    monkeypatch.setattr(predictor, "native_bf16_cpu", lambda: native)
    cpu = torch.device("cpu")
    assert resolve_amp("auto", cpu) == ("bf16" if native else "off")
    assert resolve_amp("off", cpu) == "off" and resolve_amp("bf16", cpu) == "bf16"
    assert load_train_config("loop").amp == "auto"
    out = train(loop_cfg(loop_data, tmp_path / "auto", "amp=auto", "epochs=1", "max_steps_per_epoch=1",
                         "batch_size=2"))
    assert load_yaml(TrainConfig, out / "config.yaml").amp == ("bf16" if native else "off")
