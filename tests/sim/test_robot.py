import math

import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.sim.robot import RobotConfig, RobotState, body_centers, swept_positions, track_step


def _state(p=(0, 0, 0), v=(0, 0, 0)):
    return RobotState(np.array(p, float), np.array(v, float))


def test_perfect_tracking_lands_on_the_reference_and_does_not_mutate():
    s = _state()
    ref = np.array([1.0, 2.0, 0.5])
    out = track_step(s, ref, (1, 0, 0), 0.1, RobotConfig())
    assert np.array_equal(out.position_m, ref) and np.array_equal(out.velocity_mps, [1, 0, 0])
    assert np.array_equal(s.position_m, [0, 0, 0])
    out.position_m[0] = 99.0
    assert ref[0] == 1.0  # the state does not alias the caller's reference array


def test_first_order_lag_matches_the_exponential_solution():
    cfg = RobotConfig(lag_time_constant_s=0.5, max_speed_mps=100.0)
    s = _state()
    for _ in range(10):  # hold a fixed reference for 1 s
        s = track_step(s, (1.0, 0.0, 0.0), (0, 0, 0), 0.1, cfg)
    assert s.position_m[0] == pytest.approx(1.0 - math.exp(-1.0 / 0.5), rel=1e-12)
    assert s.velocity_mps[0] > 0


def test_lag_respects_the_speed_limit():
    cfg = RobotConfig(lag_time_constant_s=0.01, max_speed_mps=2.5)
    s = track_step(_state(), (10.0, 0.0, 0.0), (0, 0, 0), 0.1, cfg)
    assert s.position_m[0] == pytest.approx(0.25)
    assert np.linalg.norm(s.velocity_mps) == pytest.approx(2.5)


def test_robot_never_goes_below_the_floor():
    s = track_step(_state(), (0.0, 0.0, -0.3), (0, 0, 0), 0.1, RobotConfig())
    assert s.position_m[2] == 0.0


def test_swept_positions_spacing_and_endpoints():
    p = swept_positions((0, 0, 0), (1.0, 0, 0), 0.3)
    assert np.allclose(p[0], 0) and np.allclose(p[-1], [1, 0, 0])
    assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) <= 0.3 / 4 + 1e-12
    assert swept_positions((1, 1, 1), (1, 1, 1), 0.3).shape == (2, 3)


def test_body_centre_sits_one_radius_above_the_position():
    assert np.allclose(body_centers([[1, 2, 0]], 0.3), [[1, 2, 0.3]])


@pytest.mark.parametrize("kw", [{"radius_m": 0.0}, {"max_speed_mps": -1.0}, {"lag_time_constant_s": -0.1},
                                {"radius_m": float("nan")}])
def test_bad_config_raises(kw):
    with pytest.raises(BadArgumentError, match=list(kw)[0]):
        RobotConfig(**kw)


def test_bad_step_inputs_raise():
    with pytest.raises(BadArgumentError, match="dt_s"):
        track_step(_state(), (0, 0, 0), (0, 0, 0), 0.0, RobotConfig())
    with pytest.raises(BadArgumentError, match="ref_position_m"):
        track_step(_state(), (0, float("nan"), 0), (0, 0, 0), 0.1, RobotConfig())


# ----- collision of the body against the ground-truth world ---------------------------------------
def _world(prims):
    from agrnav.world.world import World

    return World("crafted", 0, (-5, -5, 0), (5, 5, 5), tuple(prims), (-4, 0, 0), (4, 0, 0))


def test_driving_on_the_floor_next_to_nothing_is_free():
    from agrnav.sim.robot import step_collides

    assert not step_collides(_world([]), (-1, 0, 0), (1, 0, 0), RobotConfig())


def test_thin_wall_between_two_steps_is_detected():
    from agrnav.sim.robot import step_collides
    from agrnav.world.primitives import Box

    w = _world([Box((0.0, -2, 0), (0.02, 2, 1.0), 13)])
    # both end points are clear of the wall; only the sweep finds it
    assert not w.collides_sphere(body_centers([[-0.5, 0, 0]], 0.3)[0], 0.3)
    assert not w.collides_sphere(body_centers([[0.6, 0, 0]], 0.3)[0], 0.3)
    assert step_collides(w, (-0.5, 0, 0), (0.6, 0, 0), RobotConfig())
    # flying over the 1 m wall with the body's lowest point at 1.05 m clears it
    assert not step_collides(w, (-0.5, 0, 1.05), (0.6, 0, 1.05), RobotConfig())
    # at 0.95 m the body scrapes the top
    assert step_collides(w, (-0.5, 0, 0.95), (0.6, 0, 0.95), RobotConfig())


def test_lateral_clearance_equal_to_radius_is_touching_not_collision():
    from agrnav.sim.robot import step_collides
    from agrnav.world.primitives import Cylinder

    w = _world([Cylinder((0.0, 0.0), 0.5, 0.0, 2.0, 18)])
    assert not step_collides(w, (-2, 0.81, 0), (2, 0.81, 0), RobotConfig())
    assert step_collides(w, (-2, 0.79, 0), (2, 0.79, 0), RobotConfig())


def test_out_of_bounds_counts_walls_and_ceiling():
    from agrnav.sim.robot import out_of_bounds

    w = _world([])
    cfg = RobotConfig()
    assert not out_of_bounds(w, (0, 0, 0), cfg)
    assert out_of_bounds(w, (4.8, 0, 0), cfg)
    assert out_of_bounds(w, (0, 0, 4.5), cfg)
