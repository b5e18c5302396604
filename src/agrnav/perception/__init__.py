"""Perception: SCONet, its ablations and baselines, checkpoints and the navigation Predictor.

Torch is imported here and in `agrnav.training` only (docs/CONTRACTS.md, "Dependencies").
"""

from agrnav.perception.checkpoint import CheckpointConfig, load_checkpoint, save_checkpoint
from agrnav.perception.predictor import Predictor
from agrnav.perception.registry import build_model, model_names, register_model

__all__ = ["CheckpointConfig", "Predictor", "build_model", "load_checkpoint", "model_names", "register_model",
           "save_checkpoint"]
