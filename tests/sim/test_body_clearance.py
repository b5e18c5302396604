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
