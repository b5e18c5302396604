"""The oracle methods (the ceiling of every prediction method) return exactly the ground truth."""

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.sim.episode import EpisodeConfig
from agrnav.sim.methods import make_method
from agrnav.sim.oracle import WindowOracle
from agrnav.sim.perception_step import predict_window, window_grid
from agrnav.world.generators import make_world
from agrnav.world.primitives import Box


@pytest.fixture(scope="module")
def room():
    return make_world("square_room", 3)


def test_window_oracle_returns_the_ground_truth_window_hidden_obstacles_included(room):
    from agrnav.sim.episode_config import map_grid

    grid = map_grid(room, EpisodeConfig())
    oracle = WindowOracle()
    oracle.bind_world(room)
    hidden = [room.primitives[i] for i in room.hidden_indices if isinstance(room.primitives[i], Box)]
    assert hidden
    h = hidden[0]
    # centred near a hidden obstacle, the 12.8 m window stays inside the 20 m room
    centre = np.clip([(h.min_m[0] + h.max_m[0]) / 2, (h.min_m[1] + h.max_m[1]) / 2], -3.5, 3.5)
    window = window_grid(grid, centre, 0.2, (64, 64, 16), -0.2)
    wp = predict_window(oracle, window, np.zeros(window.shape, bool))
    occ, cls = room.voxelize(window)
    np.testing.assert_array_equal(wp.occupied, occ)
    np.testing.assert_array_equal(wp.classes, np.where(occ, cls, 0))
    assert wp.occupied[:, :, 0].all()  # the floor layer is the floor
    # a hidden obstacle inside the window is predicted (the oracle sees through occluders)
    def centre_index(p):
        return window.world_to_index(np.array([(p.min_m[0] + p.max_m[0]) / 2, (p.min_m[1] + p.max_m[1]) / 2, 0.3]))

    inside = [p for p in hidden if window.contains_index(centre_index(p))]
    assert inside
    for p in inside:
        c = tuple(centre_index(p))
        assert wp.occupied[c] and wp.classes[c] == p.cls


def test_unbound_oracle_and_bare_predict_are_refused():
    with pytest.raises(BadArgumentError, match="bind_world"):
        WindowOracle().predict_window(None)
    with pytest.raises(BadArgumentError, match="predict_window"):
        WindowOracle().predict(np.zeros((4, 4, 4), bool))


def test_world_oracle_knows_the_whole_world_before_the_first_step(room):
    from agrnav.sim.episode import _start

    method = make_method("oracle_world")
    ep = _start(room, method, EpisodeConfig(), record_trace=False)
    occ, cls = room.voxelize(ep.grid)
    np.testing.assert_array_equal(ep.prediction.layer.occupied, occ)
    np.testing.assert_array_equal(ep.prediction.layer.classes[occ], cls[occ])
    xs, ys = ep.grid.axis_centers_m(0), ep.grid.axis_centers_m(1)
    xy = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    np.testing.assert_array_equal(ep.prediction.layer.ground_class.reshape(-1), room.floor_class(xy))
    # the planner's occupancy is the world, before any frame was taken
    np.testing.assert_array_equal(ep.prediction.combined(ep.omap), occ)


def test_the_window_oracle_scores_perfectly_on_never_observed_space():
    from agrnav.sim.episode import EpisodeConfig, run_episode
    from agrnav.sim.methods import make_method
    from agrnav.world.generators import make_world

    m = run_episode(make_world("square_room", 0), make_method("oracle_window"), EpisodeConfig(timeout_s=4.0)).metrics
    assert m["unobs_tp"] > 1000 and m["unobs_fp"] == 0 and m["unobs_fn"] == 0
    assert m["unobs_precision"] == m["unobs_recall"] == m["unobs_iou"] == 1.0


def test_the_window_oracle_at_map_resolution_writes_the_world_at_0_1_m():
    from agrnav.grid import GridSpec
    from agrnav.sim.oracle import WindowOracle
    from agrnav.sim.perception_step import fine_window, predict_window, window_grid
    from agrnav.world.generators import make_world

    world = make_world("corridor", 0)
    oracle = WindowOracle()
    oracle.bind_world(world)
    map_grid = GridSpec((-1.5, -15.0, 0.0), 0.1, (30, 300, 30))
    w = window_grid(map_grid, (0.0, -8.0), 0.2, (64, 64, 16), -0.2)
    x = np.zeros(w.shape, bool)
    wp = predict_window(oracle, w, x, map_voxel_m=0.1)
    fine = fine_window(w, 0.1)
    assert wp.window == fine and wp.occupied.shape == (128, 128, 32)
    assert np.array_equal(wp.occupied, world.voxelize(fine)[0])
    assert np.array_equal(wp.coarse, world.voxelize(w)[0])
    # the 0.2 m blocks cover the 0.1 m truth and more: the fattening the map resolution avoids
    blocks = wp.coarse.repeat(2, 0).repeat(2, 1).repeat(2, 2)
    assert not (wp.occupied & ~blocks).any() and (blocks & ~wp.occupied).any()
    with pytest.raises(BadArgumentError, match="whole divisor"):
        fine_window(w, 0.15)


class _PatternNet:
    """A stand-in network answering a fixed random pattern with class 7, whatever its input."""

    in_channels = 1

    def __init__(self, shape, seed=0):
        self.occ = np.random.default_rng(seed).random(shape) < 0.2

    def predict(self, x):
        return self.occ.copy(), np.where(self.occ, 7, 0).astype(np.uint8)


@pytest.mark.parametrize("mode", ["hits", "phantoms"])
def test_truth_filtered_network_removes_one_kind_of_error_only(room, mode):
    from agrnav.sim.episode_config import map_grid
    from agrnav.sim.oracle import TruthFiltered

    window = window_grid(map_grid(room, EpisodeConfig()), (0.0, 0.0), 0.2, (64, 64, 16), -0.2)
    net = _PatternNet(window.shape)
    wrapped = TruthFiltered(net, mode)
    wrapped.bind_world(room)
    assert wrapped.in_channels == 1 and wrapped.needs_world
    wp = predict_window(wrapped, window, np.zeros(window.shape, bool))
    truth, t_cls = room.voxelize(window)
    assert (net.occ & ~truth).any() and (truth & ~net.occ).any()  # both kinds of error exist to be removed
    # voxel by voxel against the definition: hits = net and truth; phantoms = net or truth
    for idx in np.ndindex(*window.shape[:2]):
        col = (idx[0], idx[1])
        n, t = net.occ[col], truth[col]
        want = (n & t) if mode == "hits" else (n | t)
        assert np.array_equal(wp.occupied[col], want), col
        want_cls = np.where(n & want, 7, np.where(want, t_cls[col], 0))
        assert np.array_equal(wp.classes[col], want_cls), col
    tp, fp = (wp.occupied & truth).sum(), (wp.occupied & ~truth).sum()
    if mode == "hits":  # precision 1, the network's recall
        assert fp == 0 and tp == (net.occ & truth).sum()
    else:  # recall 1, the network's false positives
        assert tp == truth.sum() and fp == (net.occ & ~truth).sum()
    with pytest.raises(BadArgumentError, match="mode"):
        TruthFiltered(net, "both")


def test_truth_filtered_methods_wrap_the_network_of_agrnav():
    from standins import EchoPredictor

    from agrnav.sim.oracle import TruthFiltered

    echo = EchoPredictor()
    for name, mode in (("agrnav_hits", "hits"), ("oracle_phantoms", "phantoms")):
        m = make_method(name, predictor=echo)
        assert isinstance(m.predictor, TruthFiltered) and m.predictor.network is echo and m.predictor.mode == mode
        assert m.planner.cfg == make_method("agrnav", predictor=echo).planner.cfg and m.update_rule == "query"
