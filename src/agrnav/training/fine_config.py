"""The fine head's training settings (agrnav.training.train_fine), kept free of torch so that the
command line can list them as flags without importing it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from agrnav.errors import BadConfigError


@dataclass(frozen=True)
class FineTrainConfig:
    base: str = field(default="", metadata={
        "help": "checkpoint folder of the frozen coarse network (2 input channels)"})
    data_root: str = field(default="", metadata={
        "help": "loop data written with --fine-voxel (sequences/NN/voxels_fine)"})
    out_dir: str = field(default="runs/fine_head", metadata={"help": "output folder"})
    train_sequences: tuple[str, ...] = field(default=("00",), metadata={"help": "training sequences"})
    valid_sequences: tuple[str, ...] = field(default=("08",), metadata={"help": "validation sequences"})
    hidden: int = field(default=48, metadata={"help": "channels of the head's 3x3 convolutions"})
    batch_size: int = field(default=8, metadata={"help": "frames per step"})
    lr: float = field(default=1e-3, metadata={"help": "Adam learning rate"})
    max_steps: int = field(default=4000, metadata={"help": "optimizer steps in all"})
    max_time_s: float | None = field(default=None, metadata={"help": "wall-time budget over all runs (s); null = none"})
    valid_every: int = field(default=250, metadata={"help": "steps between validations"})
    floor_layers: int = field(default=2, metadata={
        "help": "bottom fine layers left out (the floor slab below the map)"})
    amp: bool = field(default=True, metadata={"help": "bf16 autocast for the head (CPU with native bf16)"})
    seed: int = field(default=0, metadata={"help": "shuffling and flips"})
    num_threads: int | None = field(default=None, metadata={"help": "torch threads; null = torch's default"})

    def __post_init__(self) -> None:
        for name in ("hidden", "batch_size", "max_steps", "valid_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise BadConfigError(f"FineTrainConfig.{name}: expected an integer >= 1, found {v!r}")
        if not (isinstance(self.lr, (int, float)) and math.isfinite(self.lr) and self.lr > 0):
            raise BadConfigError(f"FineTrainConfig.lr: expected a number > 0, found {self.lr!r}")
        if self.max_time_s is not None and not self.max_time_s > 0:
            raise BadConfigError(f"FineTrainConfig.max_time_s: expected null or > 0, found {self.max_time_s!r}")
        if isinstance(self.floor_layers, bool) or not isinstance(self.floor_layers, int) or self.floor_layers < 0:
            raise BadConfigError(f"FineTrainConfig.floor_layers: expected an integer >= 0, found {self.floor_layers!r}")
