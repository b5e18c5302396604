"""The body against things overhead, in the closed loop: a fence to fly over with a duct above half of
it. With the body's capsule the robot crosses where the duct leaves room for the whole body; with the
old ball around its lowest point it flies under the duct and its top hits it."""

import pytest

from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import make_method
from agrnav.world.primitives import CLS_BUILDING, CLS_FENCE, CLS_ROAD, Box, GroundPatch
from agrnav.world.world import World


def _fence_under_a_duct() -> World:
    # 4 x 12 x 3 m; a 1 m fence across at y = 0; a duct over its left half, base 1.9 m: over the fence
    # the body's lowest point must be above ~1.35 m, so under the duct its top (0.6 m higher) would
    # reach it; the right half is open.
    prims = (GroundPatch((-2, -6), (2, 6), CLS_ROAD),
             Box((-2.0, -0.1, 0.0), (2.0, 0.1, 1.0), CLS_FENCE),
             Box((-2.0, -1.0, 1.9), (0.0, 1.0, 2.2), CLS_BUILDING))
    return World("fence_under_duct", 0, (-2.0, -6.0, 0.0), (2.0, 6.0, 3.0), prims, (-1.0, -5.0, 0.0),
                 (-1.0, 5.0, 0.0), start_yaw_rad=1.5707963)


@pytest.mark.parametrize("method", ["zhang", "agrnav_nopred"])
def test_the_capsule_crosses_where_the_whole_body_fits(method):
    m = run_episode(_fence_under_a_duct(), make_method(method), EpisodeConfig(), seed=0).metrics
    assert m["outcome"] == "success"
    assert m["air_time_s"] > 0  # it did fly over the fence
    assert m["max_height_m"] + 2 * EpisodeConfig().robot.radius_m < 3.0 - 0.1  # and kept below the top


def test_the_ball_lets_the_top_of_the_body_hit_the_duct():
    m = run_episode(_fence_under_a_duct(), make_method("zhang"), EpisodeConfig(body_clearance="ball"),
                    seed=0).metrics
    assert m["outcome"] == "collision"


# ----- never rising into space the camera has not seen -----------------------------------------
def _crown_over_the_start() -> World:
    # The robot starts under a tree crown (base 1.7 m) whose underside its forward camera cannot see
    # (it is above the camera's 32 degree half view until 2.3 m ahead), with a 1 m fence 1.7 m ahead.
    from agrnav.world.primitives import CLS_TRUNK, CLS_VEGETATION, Cylinder

    prims = (GroundPatch((-2, -6), (2, 6), CLS_ROAD),
             Box((-2.0, -3.6, 0.0), (2.0, -3.4, 1.0), CLS_FENCE),
             Cylinder((-1.3, -4.6), 0.12, 0.0, 1.7, CLS_TRUNK),
             Cylinder((-1.3, -4.6), 1.6, 1.7, 3.0, CLS_VEGETATION))
    return World("crown_over_start", 0, (-2.0, -6.0, 0.0), (2.0, 6.0, 3.0), prims, (-1.0, -5.2, 0.0),
                 (-1.0, 5.0, 0.0), start_yaw_rad=1.5707963)


@pytest.mark.parametrize("method", ["zhang", "agrnav_nopred"])
def test_a_climb_does_not_rise_into_unseen_space(method):
    m = run_episode(_crown_over_the_start(), make_method(method), EpisodeConfig(), seed=0).metrics
    assert m["outcome"] == "success" and m["air_time_s"] > 0


def test_with_unknown_free_overhead_the_climb_hits_the_unseen_crown():
    m = run_episode(_crown_over_the_start(), make_method("zhang"), EpisodeConfig(unseen_overhead_m=None),
                    seed=0).metrics
    assert m["outcome"] == "collision"


def test_unseen_overhead_by_hand():
    import numpy as np

    from agrnav.grid import GridSpec
    from agrnav.sim.planning_maps import unseen_overhead

    grid = GridSpec((0.0, 0.0, 0.0), 0.1, (20, 20, 30))
    known = np.zeros(grid.shape, bool)
    known[:, :, 20:] = True  # everything from 2.0 m up has been seen
    robot = (1.0, 1.0, 0.3)
    m = unseen_overhead(grid, known, robot, 0.5, 0.3 + 0.8)
    ijk = np.argwhere(m)
    centres = grid.index_to_world(ijk)
    # exactly the unknown voxels with centres >= 1.1 m high and within 0.5 m (x-y) of the robot
    assert np.all(centres[:, 2] >= 1.1 - 1e-9) and np.all(ijk[:, 2] < 20)
    assert np.all(np.hypot(centres[:, 0] - 1.0, centres[:, 1] - 1.0) <= 0.5 + 1e-9)
    every = grid.index_to_world(np.argwhere(np.ones(grid.shape, bool)))
    want = ((every[:, 2] >= 1.1 - 1e-9) & (np.hypot(every[:, 0] - 1.0, every[:, 1] - 1.0) <= 0.5 + 1e-9)
            & ~known.reshape(-1))
    assert len(ijk) == int(want.sum()) > 0
    assert not unseen_overhead(grid, known, (5.0, 5.0, 0.0), 0.5, 0.8).any()  # the robot outside the grid
    with pytest.raises(Exception, match="unseen_overhead_m"):
        EpisodeConfig(unseen_overhead_m=0.0)
