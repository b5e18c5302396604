"""The methods registry: every registered method drives an empty room on the ground to the goal."""

import numpy as np
import pytest
from standins import EchoPredictor, StraightPlanner

from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import Method, make_method, method_names, register_method
from agrnav.world.primitives import GroundPatch
from agrnav.world.world import World


def _empty_room(seed):
    rng = np.random.default_rng(seed)
    start = (-8.0, float(rng.uniform(-3, 3)), 0.0)
    goal = (8.0, float(rng.uniform(-3, 3)), 0.0)
    floor = (GroundPatch((-10, -10), (0, 10), 9), GroundPatch((0, -10), (10, 10), 11))
    return World("empty_room", seed, (-10, -10, 0), (10, 10, 5), floor, start, goal,
                 start_yaw_rad=float(np.arctan2(goal[1] - start[1], goal[0] - start[0])))


def test_the_papers_methods_ablations_and_ceilings_are_registered():
    names = method_names()
    assert [n for n in names if n in ("fan", "zhang", "opnet", "agrnav")] == ["fan", "zhang", "opnet", "agrnav"]
    assert {"agrnav_nopred", "agrnav_nosc", "oracle_window", "oracle_world"} <= set(names)


def test_zhang_is_tabv_as_published_and_agrnav_nopred_is_agrnav_without_prediction():
    zhang, nopred = make_method("zhang"), make_method("agrnav_nopred")
    agr = make_method("agrnav", predictor=EchoPredictor())
    assert zhang.planner.cfg.search.parent_frontier_penalty and not zhang.speed_compensation
    assert not nopred.planner.cfg.search.parent_frontier_penalty and nopred.predictor is None
    assert nopred.planner.cfg == agr.planner.cfg and nopred.speed_compensation == agr.speed_compensation
    nosc = make_method("agrnav_nosc", predictor=EchoPredictor())
    assert not nosc.speed_compensation and nosc.update_rule == agr.update_rule == "query"


@pytest.mark.parametrize("name", method_names())
def test_every_method_drives_an_empty_room_to_the_goal_on_the_ground(name):
    # networks are replaced by a deterministic stand-in (the shipped checkpoints are tested elsewhere)
    method = make_method(name, predictor=EchoPredictor())
    for seed in (0,):
        m = run_episode(_empty_room(seed), method, EpisodeConfig(timeout_s=30.0), seed=seed).metrics
        assert m["outcome"] == "success", (name, seed, m["error"], m["plan_statuses"])
        assert m["air_time_s"] == 0.0 and m["takeoffs"] == 0, (name, seed)
        assert m["avg_power_w"] == pytest.approx(197.52)


def test_method_structure_is_checked():
    with pytest.raises(BadArgumentError, match="update_rule"):
        Method("x", StraightPlanner(), update_rule="mix")
    with pytest.raises(BadArgumentError, match="predictor"):
        Method("x", StraightPlanner(), predictor=EchoPredictor())
    with pytest.raises(BadArgumentError, match="planner"):
        Method("x", object())
    with pytest.raises(BadArgumentError, match="method"):
        make_method("teleport")


def test_missing_checkpoint_names_the_folder(tmp_path):
    with pytest.raises(BadInputFileError, match=str(tmp_path / "sconet")):
        make_method("agrnav", checkpoints_dir=tmp_path)


def test_registering_a_method_is_one_function():
    @register_method("straight_for_test")
    def _straight(checkpoints_dir=None, predictor=None, planner_config=None):
        return Method("straight_for_test", planner=StraightPlanner())

    try:
        assert "straight_for_test" in method_names()
        assert isinstance(make_method("straight_for_test").planner, StraightPlanner)
        # the same function again (a notebook cell run twice, a plug-in imported in a worker): quietly kept
        register_method("straight_for_test")(_straight)

        def _straight(checkpoints_dir=None, predictor=None, planner_config=None):  # noqa: F811 - the re-run cell
            return Method("straight_for_test", planner=StraightPlanner())

        register_method("straight_for_test")(_straight)
        assert isinstance(make_method("straight_for_test").planner, StraightPlanner)

        # a different function under a taken name: an error naming both
        def _other(checkpoints_dir=None, predictor=None, planner_config=None):
            return Method("straight_for_test", planner=StraightPlanner())

        with pytest.raises(BadArgumentError, match=r"'straight_for_test': already registered by .*_straight.*_other"):
            register_method("straight_for_test")(_other)
    finally:
        from agrnav.sim import methods

        methods._REGISTRY.pop("straight_for_test")
        methods._TAKES_DTYPE.pop("straight_for_test")


def test_a_factory_that_names_perception_dtype_is_given_it():
    seen = []

    @register_method("dtype_for_test")
    def _with_dtype(checkpoints_dir=None, predictor=None, planner_config=None, perception_dtype="auto"):
        seen.append(perception_dtype)
        return Method("dtype_for_test", planner=StraightPlanner())

    try:
        make_method("dtype_for_test")
        make_method("dtype_for_test", perception_dtype="fp32")
        assert seen == ["auto", "fp32"]
    finally:
        from agrnav.sim import methods

        methods._REGISTRY.pop("dtype_for_test")
        methods._TAKES_DTYPE.pop("dtype_for_test")


def test_shipped_network_methods_load_in_the_precision_asked_for():
    from agrnav.perception.predictor import resolve_dtype

    for dtype in ("fp32", "bf16", "auto"):
        m = make_method("agrnav", perception_dtype=dtype)
        assert m.predictor.dtype_name == resolve_dtype(dtype)
        assert m.predictor.model.head.channels_last == (m.predictor.dtype_name == "bf16")
    assert make_method("opnet", perception_dtype="bf16").predictor.dtype_name == "bf16"
    with pytest.raises(BadArgumentError, match="dtype"):
        make_method("agrnav", perception_dtype="int8")
