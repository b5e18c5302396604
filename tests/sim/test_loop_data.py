import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.datasets.semantic_kitti import SemanticKittiDataset, read_bin, read_frame
from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.grid import GridSpec
from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.loop_data import LoopDataConfig, episode_specs, generate_loop_dataset, write_sample
from agrnav.sim.methods import make_method
from agrnav.world.generators import BENCHMARK_SEED_LIMIT, TEST_SEED_BASE, TRAIN_SEED_BASE, make_world

#: A short episode: the first seconds of the benchmark's room.
SHORT = EpisodeConfig(timeout_s=4.0)


class Recording:
    """A 2-channel network stand-in that keeps what it was given and predicts nothing."""

    in_channels = 2

    def __init__(self):
        self.inputs = []

    def predict(self, x, free):
        self.inputs.append((x.copy(), free.copy()))
        return np.zeros(x.shape, bool), np.zeros(x.shape, np.uint8)


def test_written_input_is_what_the_network_was_given(tmp_path):
    net = Recording()
    samples = []
    run_episode(make_world("square_room", TRAIN_SEED_BASE), make_method("agrnav", predictor=net), SHORT,
                recorder=samples.append)
    assert len(samples) == len(net.inputs) >= 3
    for i, s in enumerate(samples):
        write_sample(tmp_path, i, s)
    for i, (x, free) in enumerate(net.inputs):
        fr = read_frame(tmp_path, i, x.shape, require_labels=True)
        assert np.array_equal(fr.input, x) and np.array_equal(read_bin(tmp_path / f"{i:06d}.free", x.shape), free)
        assert (tmp_path / f"{i:06d}.bin").read_bytes() == np.packbits(x.reshape(-1)).tobytes()


def test_loop_dataset_round_trips_through_the_reader(tmp_path):
    cfg = LoopDataConfig(worlds=("square_room",), methods=("zhang",), train_episodes=1, valid_episodes=1)
    index_path = generate_loop_dataset(tmp_path, cfg, episode_cfg=SHORT)
    index = json.loads(index_path.read_text())
    assert [e["split"] for e in index["episodes"]] == ["train", "valid"]
    assert len(index["frames"]) >= 4
    ds = SemanticKittiDataset(tmp_path, split="train", shape=(64, 64, 16))
    assert len(ds) == sum(r["sequence"] == "00" for r in index["frames"])
    for r in index["frames"]:
        vdir = tmp_path / "sequences" / r["sequence"] / "voxels"
        fr = read_frame(vdir, r["frame_id"], (64, 64, 16), require_labels=True, strict_labels=True)
        free = read_bin(vdir / f"{r['frame_id']}.free", (64, 64, 16))
        window = GridSpec.from_dict(r["grid"])
        occ, cls = make_world(r["world"], r["world_seed"]).voxelize(window)
        target = fr.target()
        inside = ~fr.invalid
        # the ground truth is complete inside the map: never-observed space included
        assert np.array_equal(target[inside], np.where(occ, cls, 0)[inside])
        assert (target[~inside] == 255).all()
        # never observed = neither channel set
        assert np.array_equal(fr.occluded, ~(fr.input | free)) and not (fr.input & free).any()
        assert r["input_voxels"] == int(fr.input.sum()) and r["free_voxels"] == int(free.sum())
        assert r["world_seed"] >= BENCHMARK_SEED_LIMIT


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 1000), st.integers(0, 50), st.integers(0, 50), st.integers(0, 50))
def test_world_seeds_never_touch_the_benchmark_band_and_splits_are_disjoint(seed, tr, va, te):
    if tr + va + te == 0:
        with pytest.raises(BadConfigError, match="at least one episode"):
            LoopDataConfig(train_episodes=0, valid_episodes=0, test_episodes=0, seed=seed)
        return
    specs = episode_specs(LoopDataConfig(train_episodes=tr, valid_episodes=va, test_episodes=te, seed=seed))
    by_split = {s: {e.world_seed for e in specs if e.split == s} for s in ("train", "valid", "test")}
    assert all(e.world_seed >= BENCHMARK_SEED_LIMIT for e in specs)
    assert not (by_split["train"] & by_split["valid"]) and not (by_split["valid"] & by_split["test"])
    assert not (by_split["train"] & by_split["test"])
    assert all(TEST_SEED_BASE <= s for s in by_split["test"])
    assert len({e.key for e in specs}) == len(specs)


class _Stop(Exception):
    pass


def test_a_stopped_run_resumes_to_the_same_dataset(tmp_path):
    cfg = LoopDataConfig(worlds=("square_room",), methods=("zhang",), train_episodes=2, valid_episodes=0)
    whole = generate_loop_dataset(tmp_path / "whole", cfg, episode_cfg=SHORT)

    def stop_after_first(spec, n):
        raise _Stop

    part = tmp_path / "part"
    with pytest.raises(_Stop):
        generate_loop_dataset(part, cfg, progress=stop_after_first, episode_cfg=SHORT)
    assert not (part / ".lock").exists()  # released on the way out
    (part / "sequences" / "00" / "voxels" / "000999.bin").write_bytes(b"half an episode")  # a stopped episode
    with pytest.raises(BadArgumentError, match="resume"):
        generate_loop_dataset(part, cfg, episode_cfg=SHORT)
    generate_loop_dataset(part, cfg, resume=True, episode_cfg=SHORT)
    a, b = json.loads(whole.read_text()), json.loads((part / "index.json").read_text())
    assert a["frames"] == b["frames"] and len(a["episodes"]) == len(b["episodes"]) == 2
    assert not (part / "sequences" / "00" / "voxels" / "000999.bin").exists()
    for r in a["frames"]:
        for ext in ("bin", "free", "label", "invalid", "occluded"):
            rel = f"sequences/{r['sequence']}/voxels/{r['frame_id']}.{ext}"
            assert (tmp_path / "whole" / rel).read_bytes() == (part / rel).read_bytes()


def test_resume_with_other_settings_and_a_live_second_run_are_refused(tmp_path):
    cfg = LoopDataConfig(worlds=("square_room",), methods=("zhang",), train_episodes=1, valid_episodes=0)
    generate_loop_dataset(tmp_path, cfg, episode_cfg=SHORT)
    other = LoopDataConfig(worlds=("square_room",), methods=("zhang",), train_episodes=2, valid_episodes=0)
    with pytest.raises(BadArgumentError, match="expected the same to resume"):
        generate_loop_dataset(tmp_path, other, resume=True, episode_cfg=SHORT)
    other_run = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / ".lock").write_text(str(other_run.pid))  # a live writer
        with pytest.raises(BadArgumentError, match="no other run writing"):
            generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=SHORT)
    finally:
        other_run.kill()
        other_run.wait()
    (tmp_path / ".lock").write_text("999999999")  # the lock of a run that died
    generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=SHORT)  # nothing left to do; lock taken over
    assert not (tmp_path / ".lock").exists()


def test_episode_and_planner_configs_are_recorded_used_and_checked_on_resume(tmp_path, monkeypatch):
    from dataclasses import replace

    import agrnav.sim.methods as methods
    from agrnav.config import to_dict
    from agrnav.planning.planner import PlannerConfig

    built = []
    real = methods.make_method
    monkeypatch.setattr(methods, "make_method", lambda name, **kw: built.append((name, kw)) or real(name, **kw))
    cfg = LoopDataConfig(worlds=("square_room",), methods=("zhang", "fan"), train_episodes=1, valid_episodes=0)
    planner = PlannerConfig()
    planner = replace(planner, search=replace(planner.search, horizon_m=7.0))
    index = json.loads(generate_loop_dataset(tmp_path, cfg, episode_cfg=SHORT, planner_cfg=planner).read_text())
    as_json = lambda c: json.loads(json.dumps(to_dict(c)))  # noqa: E731 (the index's JSON has string keys)
    assert index["episode_config"] == as_json(SHORT) and index["planner_config"] == as_json(planner)
    # the kinodynamic methods are built with it; fan keeps its own FanConfig
    assert [(n, kw["planner_config"]) for n, kw in built] == [("zhang", planner), ("fan", None)]
    with pytest.raises(BadArgumentError, match=r"episode_config .*differs in \['timeout_s'\]"):
        generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=EpisodeConfig(timeout_s=5.0),
                              planner_cfg=planner)
    with pytest.raises(BadArgumentError, match=r"planner_config .*differs in \['search'\]"):
        generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=SHORT)
    generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=SHORT, planner_cfg=planner)  # the same: resumes


def test_an_index_written_before_planner_config_was_recorded_resumes_with_the_default(tmp_path):
    cfg = LoopDataConfig(worlds=("square_room",), methods=("zhang",), train_episodes=1, valid_episodes=0)
    path = generate_loop_dataset(tmp_path, cfg, episode_cfg=SHORT)
    index = json.loads(path.read_text())
    from agrnav.config import to_dict
    from agrnav.sim.methods import sim_planner_base

    # without a planner config the episodes ran on the simulator's, and the index says so
    assert index["planner_config"] == json.loads(json.dumps(to_dict(sim_planner_base())))
    del index["planner_config"]  # as the loop datasets of earlier versions were written
    path.write_text(json.dumps(index))
    generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=SHORT)  # the default planner: resumes


def test_unknown_world_or_method_is_named():
    with pytest.raises(BadConfigError, match="worlds"):
        LoopDataConfig(worlds=("nowhere",))
    with pytest.raises(BadConfigError, match="methods"):
        LoopDataConfig(methods=("nobody",))


def test_fine_windows_are_the_map_voxels_of_the_same_window(tmp_path):
    from agrnav.datasets.semantic_kitti import FINE_VOXELS_DIR

    cfg = LoopDataConfig(worlds=("corridor",), methods=("zhang",), train_episodes=1, valid_episodes=0,
                         fine_voxel_m=0.1)
    index = json.loads(generate_loop_dataset(tmp_path, cfg, episode_cfg=SHORT).read_text())
    assert len(index["frames"]) >= 3
    seen_sub_block = False
    for r in index["frames"]:
        coarse = read_frame(tmp_path / "sequences/00/voxels", r["frame_id"], (64, 64, 16), require_labels=True)
        fine = read_frame(tmp_path / "sequences/00" / FINE_VOXELS_DIR, r["frame_id"], (128, 128, 32),
                          require_labels=True)
        fw = GridSpec.from_dict(r["fine_grid"])
        assert fw.voxel_m == 0.1 and fw.shape == (128, 128, 32)
        assert np.allclose(fw.origin, GridSpec.from_dict(r["grid"]).origin)  # the same window
        # above the floor slab each coarse voxel is the any-of its 2x2x2 fine block: input, free-or-occupied, truth
        blocks = lambda g: g.reshape(64, 2, 64, 2, 16, 2).any(axis=(1, 3, 5))[:, :, 1:]  # noqa: E731
        assert np.array_equal(blocks(fine.input), coarse.input[:, :, 1:])
        assert np.array_equal(blocks(~fine.occluded), ~coarse.occluded[:, :, 1:])
        occ_f, _ = make_world("corridor", r["world_seed"]).voxelize(fw)
        inside = ~fine.invalid
        assert np.array_equal((fine.label > 0)[inside], occ_f[inside])
        # the fine input is finer than its blocks somewhere (the point of writing it)
        seen_sub_block |= bool((fine.input != coarse.input.repeat(2, 0).repeat(2, 1).repeat(2, 2)).any())
    assert seen_sub_block


def test_an_index_written_before_fine_voxel_m_existed_resumes(tmp_path):
    cfg = LoopDataConfig(worlds=("square_room",), methods=("zhang",), train_episodes=1, valid_episodes=0)
    path = generate_loop_dataset(tmp_path, cfg, episode_cfg=SHORT)
    index = json.loads(path.read_text())
    del index["config"]["fine_voxel_m"]  # as the first loop datasets were written
    path.write_text(json.dumps(index))
    generate_loop_dataset(tmp_path, cfg, resume=True, episode_cfg=SHORT)  # nothing to do, no refusal
    with pytest.raises(BadConfigError, match="fine_voxel_m"):
        LoopDataConfig(fine_voxel_m=-0.1)
