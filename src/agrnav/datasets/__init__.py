"""Scene-completion data: SemanticKITTI-format files (`semantic_kitti_files`), their torch Dataset
(`semantic_kitti`, which re-exports the file functions), label maps (`labels`), synthetic frames (`synthetic`).

Nothing here imports torch at import time; `SemanticKittiDataset` imports it when it builds tensors.
"""

from agrnav.datasets.labels import (
    CLASS_FREQUENCIES,
    CLASS_NAMES,
    IGNORE_INDEX,
    LEARNING_MAP,
    LEARNING_MAP_INV,
    NUM_CLASSES,
    completion_lut,
)
from agrnav.datasets.semantic_kitti import (
    DEFAULT_SHAPE,
    SPLITS,
    Frame,
    SemanticKittiDataset,
    read_bin,
    read_frame,
    read_free,
    read_label,
    read_prediction,
    write_bin,
    write_frame,
    write_free,
    write_label,
    write_prediction,
)

__all__ = [
    "CLASS_FREQUENCIES", "CLASS_NAMES", "IGNORE_INDEX", "LEARNING_MAP", "LEARNING_MAP_INV", "NUM_CLASSES",
    "completion_lut", "DEFAULT_SHAPE", "SPLITS", "Frame", "SemanticKittiDataset", "read_bin", "read_frame",
    "read_free", "read_label", "read_prediction", "write_bin", "write_frame", "write_free", "write_label",
    "write_prediction",
]
