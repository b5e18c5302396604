"""`agrnav demo --rerun FILE.rrd`: the recording of the demo episode, and the errors before it runs."""

import importlib.util
import sys
import textwrap

import pytest

from agrnav.cli import main

PLUGIN = textwrap.dedent('''
    from types import SimpleNamespace

    import numpy as np

    from agrnav.sim.methods import Method, register_method
    from agrnav.world.generators import perimeter, register_world
    from agrnav.world.primitives import CLS_CAR, CLS_ROAD, Box, GroundPatch


    @register_world("viewer_strip")
    def viewer_strip(rng):  # 12 x 4 m, not centred on the origin
        prims = [GroundPatch((0, 10), (12, 14), CLS_ROAD), *perimeter((0, 10), (12, 14), 0.2, 3.0),
                 Box((5.0, 12.5, 0.0), (6.0, 13.5, 1.0), CLS_CAR)]
        return {"bounds_min_m": (0, 10, 0), "bounds_max_m": (12, 14, 3), "primitives": tuple(prims),
                "start_m": (1.5, 11.5, 0.0), "goal_m": (10.5, 11.5, 0.0), "hidden_indices": ()}


    class Line:
        def __init__(self, p0, p1):
            self.p0, self.p1 = np.asarray(p0, float), np.asarray(p1, float)
            self.duration_s = float(np.linalg.norm(self.p1 - self.p0)) / 2.0

        def sample(self, t_s):
            s = np.clip(np.asarray(t_s, float) / max(self.duration_s, 1e-9), 0.0, 1.0)
            p = self.p0 + np.multiply.outer(s, self.p1 - self.p0)
            v = np.broadcast_to((self.p1 - self.p0) / max(self.duration_s, 1e-9), p.shape).copy()
            return p, v, np.zeros_like(p)


    class Straight:
        def plan(self, start, goal_m, pmap, time_budget_s=None):
            return SimpleNamespace(status=SimpleNamespace(name="OK"), trajectory=Line(start.p_m, goal_m),
                                   message="", timings_s={})


    @register_method("viewer_straight")
    def viewer_straight(checkpoints_dir=None, predictor=None, planner_config=None):
        return Method("viewer_straight", planner=Straight())
''')


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    # one file for the module: the registries refuse another function under a taken name
    f = tmp_path_factory.mktemp("plugin") / "viewer_plugin.py"
    f.write_text(PLUGIN)
    return f


def _args(tmp_path, plugin, rerun):
    return ["demo", "--plugin", str(plugin), "--env", "viewer_strip", "--method", "viewer_straight",
            "--out", str(tmp_path / "out"), "--rerun", str(rerun)]


@pytest.mark.skipif(importlib.util.find_spec("rerun") is None, reason="the optional extra 'viewer' is not installed")
def test_demo_writes_the_recording(tmp_path, capsys, plugin):
    import json

    from rerun.chunk import RrdReader

    rrd = tmp_path / "rec" / "demo.rrd"
    assert main(_args(tmp_path, plugin, rrd)) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rerun"] == str(rrd) and summary["outcome"] == "success"
    rows = {}
    for c in RrdReader(rrd).stream():
        rows[c.entity_path] = rows.get(c.entity_path, 0) + c.num_rows
    steps = round(summary["time_s"] / 0.05)
    assert rows["/robot/position"] == steps
    assert rows["/plan/trajectory"] == summary["replans"]
    assert "/map/predicted" not in rows  # a method without a network has no prediction layer
    assert (tmp_path / "out" / "demo.png").is_file()


def test_demo_refuses_before_the_episode(tmp_path, capsys, monkeypatch, plugin):
    assert main(_args(tmp_path, plugin, tmp_path / "demo.png")) == 2
    err = capsys.readouterr().err
    if importlib.util.find_spec("rerun") is not None:
        assert "--rerun: expected a file name ending in .rrd" in err
    monkeypatch.setitem(sys.modules, "rerun", None)
    assert main(_args(tmp_path, plugin, tmp_path / "demo.rrd")) == 2
    assert "viewer" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing ran
