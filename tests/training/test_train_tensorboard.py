"""TensorBoard scalars of `ssc train` (TrainConfig.tensorboard): the event files of a tiny run, read back with
TensorBoard's own EventAccumulator, hold exactly the train_log.jsonl values at steps = epochs, also after a
resume (turned on then, or after a kill between an epoch's state and its scalars); a missing package is a
config error naming the extra, before anything is written."""

from __future__ import annotations

import sys

import pytest

from agrnav.errors import BadConfigError
from agrnav.training.train import VALIDATION_EXTRA_KEYS, load_train_config, read_train_log, train


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    """4 training (sequence 00) and 2 validation (08) synthetic frames at 16 x 16 x 8."""
    from agrnav.datasets.synthetic import SynthConfig, generate_dataset

    root = tmp_path_factory.mktemp("tiny_data")
    generate_dataset(root, frames=6, grid=(16, 16, 8), voxel_m=0.2, seed=0, cfg=SynthConfig(valid_fraction=0.34))
    return root


def _scalars(folder) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(folder), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def _expected(rows: list[dict]) -> dict[str, list[tuple[int, float]]]:
    from agrnav.datasets.labels import CLASS_NAMES

    out: dict[str, list[tuple[int, float]]] = {}

    def put(tag, epoch, value):
        if value is not None:
            out.setdefault(tag, []).append((epoch, value))

    for r in rows:
        put("train/loss", r["epoch"], r["train_loss"])
        put("train/lr", r["epoch"], r["lr"])
        for k in ("iou", "precision", "recall", "miou", *VALIDATION_EXTRA_KEYS):
            put(f"val/{k}", r["epoch"], r[f"val_{k}"])
        for i, v in enumerate(r["val_per_class_iou"]):
            put(f"val/per_class_iou/{i:02d}_{CLASS_NAMES[i]}", r["epoch"], v)
    return out


def _assert_same(got, want):
    assert sorted(got) == sorted(want)
    for tag, series in want.items():
        assert [s for s, _ in got[tag]] == [s for s, _ in series], tag
        assert [v for _, v in got[tag]] == pytest.approx([v for _, v in series], rel=1e-6, abs=1e-12), tag


def test_event_files_hold_the_train_log_values(tiny_data, tmp_path):
    out = train(load_train_config("tiny", [f"data_root={tiny_data}", f"out_dir={tmp_path / 'run'}",
                                           "tensorboard=true"]))
    rows = read_train_log(out)
    assert [r["epoch"] for r in rows] == [1, 2]
    got = _scalars(out / "tensorboard")
    want = _expected(rows)
    assert "val/unobserved_iou" in want and "val/per_class_iou/13_building" in want  # the test sees every kind
    _assert_same(got, want)
    assert got["train/lr"][1][1] == pytest.approx(1e-3 * 0.98)  # the decay, as logged


def test_tensorboard_may_be_turned_on_at_resume(tiny_data, tmp_path):
    run = tmp_path / "run"
    base = [f"data_root={tiny_data}", f"out_dir={run}"]
    train(load_train_config("tiny", [*base, "epochs=1"]))
    assert not (run / "tensorboard").exists()
    train(load_train_config("tiny", [*base, "epochs=2", "tensorboard=true"], resume=True))
    rows = read_train_log(run)
    assert [r["epoch"] for r in rows] == [1, 2]
    _assert_same(_scalars(run / "tensorboard"), _expected(rows))  # epoch 1 written again from the log at resume


def test_a_run_killed_between_its_trainer_state_and_its_scalars_resumes_to_the_logs_scalars(tiny_data, tmp_path,
                                                                                             monkeypatch):
    from agrnav.training import tb_log

    run = tmp_path / "run"
    base = [f"data_root={tiny_data}", f"out_dir={run}", "tensorboard=true"]
    real = tb_log.write_row

    def killed_at_epoch_2(writer, row):
        if row["epoch"] == 2:
            raise KeyboardInterrupt("killed after the state of epoch 2, before its scalars")
        real(writer, row)

    monkeypatch.setattr(tb_log, "write_row", killed_at_epoch_2)
    with pytest.raises(KeyboardInterrupt):
        train(load_train_config("tiny", [*base, "epochs=3"]))
    monkeypatch.setattr(tb_log, "write_row", real)
    assert [r["epoch"] for r in read_train_log(run)] == [1, 2]  # the state and the log have epoch 2
    assert [s for s, _ in _scalars(run / "tensorboard")["train/loss"]] == [1]  # TensorBoard has not
    train(load_train_config("tiny", [*base, "epochs=3"], resume=True))
    rows = read_train_log(run)
    assert [r["epoch"] for r in rows] == [1, 2, 3]
    _assert_same(_scalars(run / "tensorboard"), _expected(rows))  # each epoch once, epoch 2 included
    assert len(list((run / "tensorboard").iterdir())) == 2  # two event files; the first one's copies hidden


def test_a_missing_tensorboard_package_names_the_extra_before_writing(tiny_data, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)  # import now fails as if not installed
    with pytest.raises(BadConfigError, match=r"TrainConfig\.tensorboard: expected the tensorboard package.*\.\[tb\]"):
        train(load_train_config("tiny", [f"data_root={tiny_data}", f"out_dir={tmp_path / 'run'}",
                                         "tensorboard=true"]))
    assert not (tmp_path / "run").exists()
