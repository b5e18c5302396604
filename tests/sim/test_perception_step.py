import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.errors import BadArgumentError
from agrnav.grid import GridSpec
from agrnav.sim.perception_step import points_input, predict_window, to_map, window_grid, window_input

MAP = GridSpec((-3.0, -2.0, 0.0), 0.1, (60, 40, 20))


def _window(cx=0.03, cy=-0.41):
    return window_grid(MAP, (cx, cy), 0.2, (8, 8, 5), -0.2)


def test_window_is_snapped_to_the_map_lattice_and_centred():
    w = _window()
    cells = (w.origin[:2] - MAP.origin[:2]) / 0.1
    assert np.allclose(cells, np.round(cells))
    centre = w.origin[:2] + w.size_m[:2] / 2
    assert np.all(np.abs(centre - [0.03, -0.41]) <= 0.05 + 1e-9)
    assert w.origin[2] == -0.2 and w.voxel_m == 0.2


def test_input_is_the_any_of_each_block_against_brute_force():
    rng = np.random.default_rng(0)
    occ = rng.random(MAP.shape) < 0.02
    known_floor = rng.random(MAP.shape[:2]) < 0.5
    w = _window(-2.5, 1.5)  # partly outside the map
    x = window_input(MAP, occ, known_floor, w)
    centers = w.centers_m()
    for i, j, k in np.ndindex(w.shape):
        c = centers[i, j, k]
        if k == 0:  # below the floor: whether the floor under it is known
            subs = [c[:2] + d for d in ((-0.05, -0.05), (-0.05, 0.05), (0.05, -0.05), (0.05, 0.05))]
            ij = [MAP.world_to_index(np.array([s[0], s[1], 0.05]))[:2] for s in subs]
            want = any(0 <= a < 60 and 0 <= b < 40 and known_floor[a, b] for a, b in ij)
        else:
            subs = c + np.array([[dx, dy, dz] for dx in (-.05, .05) for dy in (-.05, .05) for dz in (-.05, .05)])
            ijk = MAP.world_to_index(subs)
            inside = MAP.contains_index(ijk)
            want = bool(np.any(occ[tuple(ijk[inside].T)])) if inside.any() else False
        assert x[i, j, k] == want, (i, j, k)


@settings(max_examples=20, deadline=None)
@given(st.floats(-2.9, 2.9), st.floats(-1.9, 1.9), st.integers(0, 2**31 - 1))
def test_round_trip_window_to_map_to_window(cx, cy, seed):
    w = window_grid(MAP, (cx, cy), 0.2, (8, 8, 5), -0.2)
    rng = np.random.default_rng(seed)
    occ_w = rng.random(w.shape) < 0.3
    cls_w = np.where(occ_w, rng.integers(1, 20, size=w.shape), 0).astype(np.uint8)
    p = to_map(MAP, w, occ_w, cls_w)
    full = np.zeros(MAP.shape, dtype=bool)
    full[tuple(slice(a, b) for a, b in zip(p.lo_ijk, p.hi_ijk))] = p.occupied
    back = window_input(MAP, full, np.zeros(MAP.shape[:2], bool), w)
    # inside the map the upsampled prediction reads back exactly; outside it is dropped
    # a window voxel is (partly) inside the map when any map voxel of its 2x2x2 block is
    offs = np.array([[dx, dy, dz] for dx in (-.05, .05) for dy in (-.05, .05) for dz in (-.05, .05)])
    inside = np.any([MAP.contains_point(w.centers_m() + o) for o in offs], axis=0)
    assert np.array_equal(back[:, :, 1:][inside[:, :, 1:]], occ_w[:, :, 1:][inside[:, :, 1:]])
    assert not back[:, :, 1:][~inside[:, :, 1:]].any()
    assert p.floor_class.shape == p.occupied.shape[:2]


def test_predict_window_calls_the_predictor_once_and_keeps_inputs():
    calls = []

    class Echo:
        def predict(self, x):
            calls.append(x.copy())
            return x, np.where(x, 9, 0).astype(np.uint8)

    occ = np.zeros(MAP.shape, bool)
    occ[30, 20, 3] = True
    before = occ.copy()
    w = window_grid(MAP, (0.0, 0.0), 0.2, (8, 8, 5), -0.2)
    x = window_input(MAP, occ, np.ones(MAP.shape[:2], bool), w)
    p = predict_window(Echo(), w, x, 1.5)
    assert len(calls) == 1 and np.array_equal(occ, before)
    assert p.started_s == 1.5 and p.wall_s >= 0 and p.window == w
    b = to_map(MAP, w, p.occupied, p.classes)
    full = np.zeros(MAP.shape, bool)
    full[tuple(slice(a, c) for a, c in zip(b.lo_ijk, b.hi_ijk))] = b.occupied
    assert full[30, 20, 3]  # the observed voxel comes back (as part of its 2x2x2 block)
    assert (b.floor_class == 9).all()  # the known floor was echoed as class 9


def test_points_input_is_the_training_rule():
    w = window_grid(MAP, (0.0, 0.0), 0.2, (8, 8, 5), -0.2)
    x = points_input(w, [[0.05, 0.05, -1e-4], [0.05, 0.05, 0.5], [50, 0, 0]])
    assert x.sum() == 2 and x[tuple(w.world_to_index([0.05, 0.05, -1e-4]))]


def test_bad_window_voxel():
    with pytest.raises(BadArgumentError, match="window_voxel_m"):
        window_grid(MAP, (0, 0), 0.25, (8, 8, 5), -0.2)


def test_window_blocks_stay_on_one_lattice_as_the_robot_moves():
    """Every window voxel covers the same k x k block of map voxels wherever the robot is, so a
    prediction of one place is written on the same map voxels from one call to the next."""
    k = 2
    for cx in np.linspace(-1.0, 1.0, 41):  # 5 cm steps: every offset against the 0.1 m map
        w = window_grid(MAP, (cx, 0.3), 0.2, (8, 8, 5), -0.2)
        cells = (w.origin[:2] - MAP.origin[:2]) / MAP.voxel_m
        np.testing.assert_allclose(cells, np.round(cells / k) * k, atol=1e-9)
        centre = w.origin[:2] + np.asarray(w.shape[:2]) * w.voxel_m / 2
        assert np.all(np.abs(centre - (cx, 0.3)) <= w.voxel_m / 2 + 1e-9)  # still robot-centred


def _brute_block_any(grid3d, floor2d, w):
    """Reference: window voxel set when any map voxel of its 2x2x2 block (floor layer: 2x2 columns) is."""
    out = np.zeros(w.shape, bool)
    centers = w.centers_m()
    offs2 = [(-0.05, -0.05), (-0.05, 0.05), (0.05, -0.05), (0.05, 0.05)]
    for i, j, k in np.ndindex(w.shape):
        c = centers[i, j, k]
        if k == 0:
            ij = [MAP.world_to_index(np.array([c[0] + a, c[1] + b, 0.05]))[:2] for a, b in offs2]
            out[i, j, k] = any(0 <= a < 60 and 0 <= b < 40 and floor2d[a, b] for a, b in ij)
        else:
            subs = c + np.array([[dx, dy, dz] for dx in (-.05, .05) for dy in (-.05, .05) for dz in (-.05, .05)])
            ijk = MAP.world_to_index(subs)
            ins = MAP.contains_index(ijk)
            out[i, j, k] = bool(np.any(grid3d[tuple(ijk[ins].T)])) if ins.any() else False
    return out


def test_observed_free_and_inside_against_brute_force():
    from agrnav.sim.perception_step import window_free, window_inside, window_observed

    rng = np.random.default_rng(1)
    known = rng.random(MAP.shape) < 0.1
    occ = known & (rng.random(MAP.shape) < 0.3)
    floor = rng.random(MAP.shape[:2]) < 0.5
    w = _window(-2.5, 1.5)  # partly outside the map
    obs = window_observed(MAP, known, floor, w)
    assert np.array_equal(obs, _brute_block_any(known, floor, w))
    x = window_input(MAP, occ, floor, w)
    free = window_free(x, obs)
    assert not (free & x).any() and np.array_equal(free | x, obs)  # occupied is a part of observed
    inside = window_inside(MAP, w)
    assert np.array_equal(inside, _brute_block_any(np.ones(MAP.shape, bool), np.ones(MAP.shape[:2], bool), w))
    assert inside.any() and not inside.all()


def test_unobserved_scores_hand_computed():
    from agrnav.sim.perception_step import unobserved_scores

    shape = (2, 2, 3)
    pred, truth, observed, inside = (np.zeros(shape, bool) for _ in range(4))
    inside[:] = True
    pred[0, 0, 1] = truth[0, 0, 1] = True          # TP
    pred[0, 1, 1] = True                           # FP
    truth[1, 0, 2] = truth[1, 1, 2] = True         # 2 FN
    pred[1, 1, 1] = truth[1, 1, 1] = observed[1, 1, 1] = True  # observed: not scored
    pred[0, 0, 0] = truth[1, 1, 0] = True          # floor layer: not scored
    truth[0, 1, 2] = True
    inside[0, 1, 2] = False                        # outside the map: not scored
    assert unobserved_scores(pred, truth, observed, inside, 1) == (1, 1, 2)
    assert unobserved_scores(pred, truth, observed, inside, 0) == (1, 2, 3)


def test_predict_window_gives_a_two_channel_predictor_its_free_channel():
    got = []

    class TwoChannel:
        in_channels = 2

        def predict(self, x, free):
            got.append((x.copy(), free.copy()))
            return free, np.zeros(x.shape, np.uint8)

    w = _window()
    x = np.zeros(w.shape, bool)
    free = np.zeros(w.shape, bool)
    free[1, 2, 3] = True
    p = predict_window(TwoChannel(), w, x, 0.0, free=free)
    assert len(got) == 1 and np.array_equal(got[0][1], free) and p.occupied[1, 2, 3] and p.free is free


def test_a_confidence_threshold_keeps_only_voxels_sure_enough():
    class Proba:
        in_channels = 1

        def predict(self, x):
            raise AssertionError("with a threshold the probabilities are used")

        def predict_proba(self, x):
            p = np.zeros(x.shape, np.float32)
            p[0, 0, 1], p[0, 0, 2], p[0, 0, 3] = 0.3, 0.6, 0.9
            return p, np.full(x.shape, 7, np.uint8)

    w = _window()
    x = np.zeros(w.shape, bool)
    for t, want in ((0.25, 3), (0.5, 2), (0.75, 1), (0.95, 0)):
        wp = predict_window(Proba(), w, x, min_confidence=t)
        assert int(wp.occupied.sum()) == want and set(np.unique(wp.classes[wp.occupied])) <= {7}
        assert not wp.classes[~wp.occupied].any()


def test_predict_proba_matches_the_softmax_and_the_argmax():
    import torch

    from agrnav.perception import Predictor
    from agrnav.perception.checkpoint import CheckpointConfig
    from agrnav.perception.registry import build_model

    torch.manual_seed(0)
    model = build_model("sconet", grid_z=8, channels=(8, 8, 8, 8))
    cfg = CheckpointConfig(model_name="sconet", model_kwargs={"grid_z": 8, "channels": [8, 8, 8, 8]},
                           grid_shape=(16, 16, 8), voxel_m=0.2, num_classes=20)
    pred = Predictor(model, cfg)
    x = np.random.default_rng(0).random((16, 16, 8)) < 0.1
    logits = pred.predict_logits(x)
    p, cls = pred.predict_proba(x)
    e = np.exp(logits - logits.max(axis=0))
    assert np.allclose(p, 1 - e[0] / e.sum(axis=0), atol=1e-5)
    assert np.array_equal(cls, logits[1:].argmax(axis=0) + 1)
    occ, labels = pred.predict(x)
    # wherever the argmax says occupied, the occupied classes together beat empty
    assert (p[occ] > 0.5 - 1e-6).all() and np.array_equal(labels[occ], cls[occ])


class FineStandIn:
    """A 2-channel predictor with a fine head of factor 2: p = 0.9 on fine voxels its fine input marks occupied."""

    in_channels = 2
    fine_factor = 2

    def __init__(self):
        self.calls = []

    def predict(self, x, free):
        raise AssertionError("with a fine head at the map's resolution, predict_fine answers")

    def predict_fine(self, x, free, fine_occ, fine_free):
        self.calls.append((x.copy(), free.copy(), fine_occ.copy(), fine_free.copy()))
        p_c = np.where(x, 0.7, 0.1).astype(np.float32)
        p_f = np.where(fine_occ, 0.9, np.where(fine_free, 0.0, 0.6)).astype(np.float32)
        return p_c, np.full(x.shape, 9, np.uint8), p_f, np.full(fine_occ.shape, 9, np.uint8)


def test_a_fine_head_answers_at_the_map_resolution_with_the_map_views():
    from agrnav.sim.perception_step import WindowViews, fine_window

    w = _window()
    x = np.zeros(w.shape, bool)
    x[2, 2, 2] = True
    free = np.zeros(w.shape, bool)
    fw = fine_window(w, 0.1)
    focc = np.zeros(fw.shape, bool)
    focc[4, 5, 4] = True
    ffree = np.zeros(fw.shape, bool)
    ffree[0, 0, 0] = True
    asked = []

    def views(voxel_m):
        asked.append(voxel_m)
        return WindowViews(fw, focc, ffree, focc | ffree, np.ones(fw.shape, bool), 2)

    net = FineStandIn()
    for thr, n_fine in ((None, focc.size - 1), (0.8, 1)):  # 0.5: everything but the observed-free voxel; 0.8: focc
        wp = predict_window(net, w, x, free=free, min_confidence=thr, map_voxel_m=0.1, fine_views=views)
        assert wp.window == fw and int(wp.occupied.sum()) == n_fine and wp.occupied[4, 5, 4]
        assert np.array_equal(wp.coarse, x if thr is None else np.zeros(w.shape, bool))  # p_c 0.7 where x, else 0.1
        assert set(np.unique(wp.classes[wp.occupied])) == {9} and not wp.classes[~wp.occupied].any()
    assert asked == [0.1, 0.1] and np.array_equal(net.calls[0][2], focc)
    # at the window's resolution the fine head is not asked
    with pytest.raises(AssertionError, match="predict_fine answers"):
        predict_window(net, w, x, free=free, fine_views=views)


@settings(max_examples=60, deadline=None)
@given(st.floats(-2.0, 2.0), st.floats(-1.5, 1.5), st.floats(-20.0, 20.0), st.floats(-20.0, 20.0),
       st.one_of(st.just(0.0), st.floats(1e-3, 0.8)))
def test_a_led_window_is_centred_lead_metres_towards_the_goal(x, y, gx, gy, lead):
    from agrnav.sim.perception_step import window_center

    robot, goal = np.array([x, y, 0.0]), np.array([gx, gy, 0.0])
    c = window_center(robot, goal, lead)
    d = np.hypot(gx - x, gy - y)
    if d <= 1e-9 or lead == 0:
        np.testing.assert_allclose(c, robot[:2])
        return
    np.testing.assert_allclose(np.hypot(*(c - robot[:2])), lead, atol=1e-9)  # lead metres away
    np.testing.assert_allclose(np.cross(np.append(c - robot[:2], 0), np.append(goal[:2] - robot[:2], 0))[2], 0.0,
                               atol=1e-9 * max(1.0, d))  # on the line to the goal
    assert np.dot(c - robot[:2], goal[:2] - robot[:2]) > 0  # on the goal's side
    w = window_grid(MAP, c, 0.2, (8, 8, 5), -0.2)
    assert np.all(np.abs(w.origin[:2] + w.size_m[:2] / 2 - c) <= 0.1 + 1e-9)  # snapped within half a voxel
    assert window_center(robot, None, lead) == pytest.approx(robot[:2])  # no goal (replay): robot-centred
