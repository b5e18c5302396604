"""record_trace keeps the maps and plans over time (MapTrace) without changing the episode."""

import numpy as np
import pytest
from standins import EchoPredictor, HopPlanner

from agrnav.mapping.snapshots import replay
from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import Method
from agrnav.world.primitives import Box, GroundPatch
from agrnav.world.world import World

CFG = EpisodeConfig(timeout_s=20.0)


def _world():
    floor = GroundPatch((-10, -10), (10, 10), 9)
    boxes = (Box((-4.0, -1.5, 0.0), (-3.4, 1.5, 1.0), 1), Box((2.0, -3.0, 0.0), (2.6, -1.0, 2.0), 13))
    return World("crafted", 0, (-10, -10, 0), (10, 10, 5), (floor, *boxes), (-8.0, 0.0, 0.0), (8.0, 0.0, 0.0))


def _method():
    return Method("hop", HopPlanner(2.0), predictor=EchoPredictor(cls=14), update_rule="query")


@pytest.fixture(scope="module")
def runs():
    w = _world()
    return run_episode(w, _method(), CFG, record_trace=False), run_episode(w, _method(), CFG, record_trace=True)


def test_the_trace_does_not_change_the_row(runs):
    plain, traced = runs
    assert plain.trace is None
    strip = lambda m: {k: v for k, v in m.items() if not k.startswith("wall_")}
    assert strip(plain.metrics) == strip(traced.metrics)


def test_maps_at_every_replan_and_at_the_end(runs):
    _, r = runs
    tr, m = r.trace, r.metrics
    assert m["outcome"] == "success"
    # one ESDF slice per replan call (none failed here), one more map snapshot at the end
    assert len(tr["esdf_t_s"]) == m["replans"] + m["plan_failures"]
    np.testing.assert_allclose(tr["obs_t_s"][:-1], tr["esdf_t_s"])
    assert tr["obs_t_s"][-1] == pytest.approx(m["time_s"])
    assert tr["esdf_xy"].shape == (len(tr["esdf_t_s"]), *tr["grid_shape"][:2])
    snaps = [g.copy() for _, g in replay(tr, "obs_")]
    # the observed map only grows here (static world), and its last snapshot is the final map
    counts = [int(g.sum()) for g in snaps]
    assert counts[0] < counts[-1]
    np.testing.assert_array_equal(snaps[-1].astype(bool).any(axis=2), tr["occupied_xy"])
    pred = [g.copy() for _, g in replay(tr, "pred_")]
    np.testing.assert_array_equal(pred[-1].astype(bool).any(axis=2), tr["predicted_xy"])
    assert set(np.unique(pred[-1])) <= {0, 14}  # the echo's class


def test_plans_with_their_modes(runs):
    _, r = runs
    tr = r.trace
    np.testing.assert_allclose(tr["plan_t_s"], tr["replan_t_s"])
    starts = tr["plan_start"]
    assert len(starts) == len(tr["plan_t_s"]) + 1 and starts[-1] == len(tr["plan_p_m"]) == len(tr["plan_mode"])
    first = tr["plan_p_m"][starts[0]:starts[1]]
    # the hop planner climbs to 1.5 m: its plan holds both driving (at the start) and flying samples
    assert first[0, 2] == pytest.approx(0.0, abs=1e-6) and first[:, 2].max() == pytest.approx(1.5)
    modes = tr["plan_mode"][starts[0]:starts[1]]
    assert modes[0] == 0 and (modes == 2).any()
