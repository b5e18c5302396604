"""Ground truth for simulation and synthetic data: primitives, worlds, generators, depth camera.

See docs/CONTRACTS.md, "Pipeline": the same world and camera feed the simulator and the synthetic
scene-completion dataset.
"""

from agrnav.world.camera import CameraConfig, CameraPose, Capture, DepthCamera, Rays
from agrnav.world.generators import (
    BENCHMARK_SEED_LIMIT,
    TEST_SEED_BASE,
    TRAIN_SEED_BASE,
    VALID_SEED_BASE,
    make_world,
    register_world,
    world_names,
)
from agrnav.world.primitives import GROUND_THICKNESS_M, Box, Cylinder, GroundPatch
from agrnav.world.world import World

__all__ = [
    "BENCHMARK_SEED_LIMIT", "GROUND_THICKNESS_M", "TEST_SEED_BASE", "TRAIN_SEED_BASE", "VALID_SEED_BASE",
    "Box", "CameraConfig", "CameraPose", "Capture", "Cylinder", "DepthCamera", "GroundPatch", "Rays", "World",
    "make_world", "register_world", "world_names",
]
