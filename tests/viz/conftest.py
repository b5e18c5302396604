import sys
from pathlib import Path

import pytest

# The sim stand-ins (tests/sim/standins.py) drive the episodes drawn here (pytest's importlib mode
# puts no test folder on sys.path).
sys.path.insert(0, str(Path(__file__).parents[1] / "sim"))


def crafted_world():
    from agrnav.world.primitives import Box, Cylinder, GroundPatch
    from agrnav.world.world import World

    floor = GroundPatch((-10, -10), (10, 10), 9)
    prims = (floor, Box((-4.0, -1.5, 0.0), (-3.4, 1.5, 1.0), 1), Box((2.0, -3.0, 0.0), (2.6, -1.0, 2.0), 13),
             Cylinder((0.0, 2.5), 0.3, 0.0, 3.0, 18))
    return World("crafted", 0, (-10, -10, 0), (10, 10, 5), prims, (-8.0, 0.0, 0.0), (8.0, 0.0, 0.0))


@pytest.fixture(scope="session")
def episode():
    """(world, EpisodeResult with its trace): a hop over a crafted room, its window echoed as the
    prediction (class 14), so the trace holds observed and predicted voxels, plans and both modes."""
    from standins import EchoPredictor, HopPlanner

    from agrnav.sim.episode import EpisodeConfig, run_episode
    from agrnav.sim.methods import Method

    w = crafted_world()
    method = Method("hop", HopPlanner(2.0), predictor=EchoPredictor(cls=14), update_rule="query")
    return w, run_episode(w, method, EpisodeConfig(timeout_s=20.0), record_trace=True)
