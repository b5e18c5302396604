"""The Rerun recording of an episode: written headless, read back, every entity where the docs say."""

import importlib.util
import sys

import numpy as np
import pytest

from agrnav.errors import AgrnavError, BadArgumentError
from agrnav.mapping.snapshots import replay
from agrnav.viz.rerun_log import TIMELINE, TRACE_ENTITIES, WORLD_ENTITIES, log_episode

needs_rerun = pytest.mark.skipif(importlib.util.find_spec("rerun") is None,
                                 reason="the optional extra 'viewer' (rerun-sdk) is not installed")


def _read(path) -> dict[str, list[tuple[float | None, dict]]]:
    """entity -> [(sim time or None when static, {component column: instances in that row})]."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        times = batch.column(TIMELINE).to_pylist() if TIMELINE in names else [None] * batch.num_rows
        comps = [n for n in names if ":" in n]
        for i, t in enumerate(times):
            row = {}
            for c in comps:
                v = batch.column(c)[i].as_py()
                row[c] = len(v) if isinstance(v, list) else (0 if v is None else 1)
            secs = None if t is None else (t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9)
            out.setdefault(chunk.entity_path.lstrip("/"), []).append((secs, row))
    for rows in out.values():
        rows.sort(key=lambda r: -1.0 if r[0] is None else r[0])
    return out


@needs_rerun
def test_the_recording_holds_every_entity_over_sim_time(tmp_path, episode):
    world, result = episode
    tr = result.trace
    path = log_episode(tr, world, tmp_path / "sub" / "ep.rrd")
    assert path.is_file()
    got = _read(path)
    assert set(WORLD_ENTITIES + TRACE_ENTITIES) - set(got) == set()
    # static world: two boxes, one cylinder, one floor patch
    assert got["world/obstacles"][0][0] is None and got["world/obstacles"][0][1]["Boxes3D:half_sizes"] == 2
    assert got["world/cylinders"][0][1]["Cylinders3D:radii"] == 1
    # one robot position per simulated step, at the trace's times
    pos = got["robot/position"]
    assert len(pos) == len(tr["t_s"]) == round(result.metrics["time_s"] / 0.05)
    np.testing.assert_allclose([t for t, _ in pos], tr["t_s"], atol=1e-6)
    assert len(got["plots/height_m"]) == len(tr["t_s"])
    # the maps at every replan and at the end; the last observed snapshot has the final map's voxels
    obs = got["map/observed"]
    np.testing.assert_allclose([t for t, _ in obs], tr["obs_t_s"], atol=1e-6)
    final = [g.copy() for _, g in replay(tr, "obs_")][-1]
    assert obs[-1][1]["Boxes3D:centers"] == int(final.sum()) > 0
    pred = got["map/predicted"]
    assert pred[-1][1]["Boxes3D:centers"] == int(np.count_nonzero([g.copy() for _, g in replay(tr, "pred_")][-1]))
    esdf = got["map/esdf"]
    assert len(esdf) == len(tr["esdf_t_s"])
    last = tr["esdf_xy"][-1].astype(np.float32)
    assert esdf[-1][1]["Boxes3D:centers"] == int(np.sum(last < np.abs(tr["esdf_xy"]).max() - 1e-3)) > 0
    # one trajectory per accepted plan; the hop planner's plan drives, then flies: at least two strips
    plans = got["plan/trajectory"]
    assert len(plans) == result.metrics["replans"]
    assert all(row["LineStrips3D:strips"] >= 2 for _, row in plans)
    # the events: every plan and the outcome
    assert len(got["events"]) == result.metrics["replans"] + 1


@needs_rerun
def test_a_trace_without_maps_still_records_the_robot(tmp_path, episode):
    world, result = episode
    old = {k: v for k, v in result.trace.items() if not k.startswith(("obs_", "pred_", "esdf_", "plan_"))}
    got = _read(log_episode(old, world, tmp_path / "old.rrd"))
    assert len(got["robot/position"]) == len(old["t_s"])
    assert not any(e.startswith(("map/", "plan/")) for e in got)


@needs_rerun
def test_bad_targets_and_traces_are_refused(tmp_path, episode):
    world, result = episode
    with pytest.raises(BadArgumentError, match=r"\.rrd, found .*ep\.png"):
        log_episode(result.trace, world, tmp_path / "ep.png")
    with pytest.raises(BadArgumentError, match="'p_m'"):
        log_episode({"t_s": np.zeros(3), "mode": np.zeros(3)}, world, tmp_path / "x.rrd")


def test_without_rerun_the_error_names_the_extra(monkeypatch, tmp_path, episode):
    from agrnav.viz import rerun_log

    monkeypatch.setitem(sys.modules, "rerun", None)  # `import rerun` now raises ImportError
    with pytest.raises(AgrnavError, match=r'viewer.*pip install -c constraints.txt -e "\.\[viewer\]"'):
        rerun_log.log_episode(episode[1].trace, episode[0], tmp_path / "ep.rrd")
    assert not (tmp_path / "ep.rrd").exists()


def _rerun_cli():
    import shutil
    from pathlib import Path

    exe = Path(sys.executable).parent / "rerun"
    return str(exe) if exe.is_file() else shutil.which("rerun")


@needs_rerun
@pytest.mark.skipif(_rerun_cli() is None, reason="the rerun command of rerun-sdk is not on this machine")
def test_rerun_itself_verifies_the_recording(tmp_path, episode):
    import subprocess

    path = log_episode(episode[1].trace, episode[0], tmp_path / "ep.rrd")
    done = subprocess.run([_rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "1 file verified without error" in done.stdout + done.stderr, done.stderr
