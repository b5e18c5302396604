"""SemanticKITTI scene-completion data as a torch Dataset (`SemanticKittiDataset`), with the x-y flip
augmentation of training (`flip_xy`, `flip_choice`).

The file formats, folders and splits it reads are in `agrnav.datasets.semantic_kitti_files` (whose docstring
states them; pinned in docs/facts.md section 3); every name of that module is importable from here as well,
the home users import from. torch is imported only when the Dataset produces tensors, so
`import agrnav.datasets` works without it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from agrnav.datasets.labels import (
    IGNORE_INDEX,
    learning_to_raw,
    raw_to_completion,
    raw_to_learning,
    unknown_raw_ids,
)
from agrnav.datasets.semantic_kitti_files import (
    DEFAULT_SHAPE,
    FINE_VOXELS_DIR,
    FRAME_EXTENSIONS,
    SPLITS,
    Frame,
    PathLike,
    _check_shape,
    completion_target,
    frame_name,
    frame_paths,
    label_nbytes,
    list_frames,
    pack_grid,
    packed_nbytes,
    prediction_path,
    read_bin,
    read_frame,
    read_free,
    read_invalid,
    read_label,
    read_occluded,
    read_prediction,
    read_target,
    resolve_sequences,
    sequence_name,
    sequences_dir,
    unpack_grid,
    write_bin,
    write_frame,
    write_free,
    write_invalid,
    write_label,
    write_occluded,
    write_prediction,
)
from agrnav.errors import BadArgumentError, BadInputFileError


# ----- augmentation ------------------------------------------------------------------------------------
def flip_xy(input, target, flip_x: bool, flip_y: bool, *more) -> tuple[np.ndarray, ...]:
    """Mirror input and target grids [..., X, Y, Z] along x and/or y (the x-y flip augmentation of
    LMSCNet / SCONet training, docs/facts.md section 1), and every further grid in `more` (masks)
    the same way. Returns new contiguous arrays: (input, target, *more)."""
    arrays = [np.asarray(a) for a in (input, target, *more)]
    axes = tuple(ax for ax, f in ((-3, flip_x), (-2, flip_y)) if f)
    if axes:
        arrays = [np.flip(a, axis=axes) for a in arrays]
    return tuple(np.ascontiguousarray(a) for a in arrays)


def flip_choice(seed: int, epoch: int, index: int) -> tuple[bool, bool]:
    """The (flip_x, flip_y) of item `index` in `epoch`: a pure function of the three, so DataLoader
    workers (each holding a copy of the dataset) draw the same flips as a single process would."""
    rng = np.random.default_rng([int(seed), int(epoch), int(index)])
    fx, fy = rng.random(2) < 0.5
    return bool(fx), bool(fy)


class SemanticKittiDataset:
    """Scene-completion frames under `root/sequences/NN/voxels/` as a map-style torch Dataset.

    Item i -> (input float32 tensor [in_channels, X, Y, Z], target int64 tensor [X, Y, Z]): the
    target holds learning classes via the completion LUT with invalid voxels and unscored raw ids at
    255. Frames without ground truth (the test split) get an all-255 target. `frames[i]` is the
    (sequence, frame_id) of item i.

    `in_channels` 1 (default): the input is the `.bin` occupancy. 2 (our extension): channel 0 is
    `.bin` (occupied), channel 1 is `.free` (observed free); a frame without its `.free` file is a
    BadInputFileError naming it. With `with_unobserved`, items are (input, target, unobserved bool
    tensor [X, Y, Z]) with unobserved = the frame's `.occluded` mask (in loop data: never observed),
    all False when the frame has no `.occluded` file.

    With `augment`, each item is mirrored along x and/or y, each with probability 1/2, identically
    for every input channel, the target and the mask; the draw depends on (seed, epoch, index) only,
    so call `set_epoch` once per epoch for fresh flips that are reproducible and independent of the
    number of workers.
    """

    def __init__(self, root: PathLike, split: str | None = None, sequences: Sequence | None = None,
                 shape=DEFAULT_SHAPE, augment: bool = False, seed: int = 0, strict_labels: bool = False,
                 in_channels: int = 1, with_unobserved: bool = False):
        self.root = Path(root)
        self.shape = _check_shape(shape)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise BadArgumentError(f"SemanticKittiDataset: seed: expected an int, found {seed!r}")
        if isinstance(in_channels, bool) or in_channels not in (1, 2):
            raise BadArgumentError(f"SemanticKittiDataset: in_channels: expected 1 (occupancy) or 2 (occupancy, "
                                   f"observed free), found {in_channels!r}")
        self.augment = bool(augment)
        self.seed = int(seed)
        self.epoch = 0
        self.strict_labels = bool(strict_labels)
        self.in_channels = int(in_channels)
        self.with_unobserved = bool(with_unobserved)
        self.split = None if sequences is not None else ("train" if split is None else split)
        self.sequences = resolve_sequences(self.root, split, sequences)
        #: Sequences of the named split that the root does not hold (see `resolve_sequences`).
        self.skipped_sequences = [] if self.split is None else [n for n in SPLITS[self.split]
                                                                 if n not in self.sequences]
        seq_dir = sequences_dir(self.root)
        self.frames: list[tuple[str, str]] = []
        for seq in self.sequences:
            self.frames.extend((seq, f) for f in list_frames(seq_dir / seq / "voxels"))
        # The test split is the one that ships no labels; everywhere else a missing .label is an error.
        self.require_labels = self.split != "test"

    def __len__(self) -> int:
        return len(self.frames)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def voxels_dir(self, sequence: str) -> Path:
        return self.root / "sequences" / sequence / "voxels"

    def load_numpy(self, index: int) -> tuple[np.ndarray, ...]:
        """The arrays of item `index`, augmentation included: (input, target uint8 [X, Y, Z]) and, with
        `with_unobserved`, the unobserved bool [X, Y, Z] mask third. `input` is bool [X, Y, Z] for
        1 channel and bool [2, X, Y, Z] (occupied, observed free) for 2."""
        if not -len(self) <= index < len(self):
            raise IndexError(f"SemanticKittiDataset: index {index} out of range for {len(self)} frames")
        index = index % len(self)
        seq, fid = self.frames[index]
        vdir = self.voxels_dir(seq)
        frame = read_frame(vdir, fid, self.shape, require_labels=self.require_labels,
                           strict_labels=self.strict_labels)
        target = frame.target()  # read_frame already applied strict_labels
        if target is None:
            target = np.full(self.shape, IGNORE_INDEX, dtype=np.uint8)
        grid = frame.input
        if self.in_channels == 2:
            if frame.free is None:
                free_path = frame_paths(vdir, fid)["free"]
                raise BadInputFileError(f"{free_path}: expected the observed-free .free file of a 2-channel "
                                        f"dataset (in_channels=2) beside {free_path.stem}.bin, found none")
            grid = np.stack([grid, frame.free])  # [2, X, Y, Z]: occupied, observed free
        arrays = [grid, target]
        if self.with_unobserved:
            arrays.append(frame.occluded if frame.occluded is not None else np.zeros(self.shape, dtype=bool))
        if self.augment:
            arrays = flip_xy(*arrays[:2], *flip_choice(self.seed, self.epoch, index), *arrays[2:])
        return tuple(arrays)

    def __getitem__(self, index: int):
        import torch  # lazily: reading files and metrics must work without torch

        grid, target, *mask = self.load_numpy(index)
        x = torch.from_numpy(grid.astype(np.float32))
        if self.in_channels == 1:
            x = x.unsqueeze(0)  # [1, X, Y, Z]
        y = torch.from_numpy(target.astype(np.int64))  # [X, Y, Z]
        if mask:
            return x, y, torch.from_numpy(np.ascontiguousarray(mask[0], dtype=bool))
        return x, y


__all__ = [
    "DEFAULT_SHAPE", "FINE_VOXELS_DIR", "FRAME_EXTENSIONS", "SPLITS", "Frame", "PathLike", "SemanticKittiDataset",
    "completion_target", "flip_choice", "flip_xy", "frame_name", "frame_paths", "label_nbytes", "list_frames",
    "pack_grid", "packed_nbytes", "prediction_path", "read_bin", "read_frame", "read_free", "read_invalid",
    "read_label", "read_occluded", "read_prediction", "read_target", "resolve_sequences", "sequence_name",
    "sequences_dir", "unpack_grid", "write_bin", "write_frame", "write_free", "write_invalid", "write_label",
    "write_occluded", "write_prediction",
    # the label maps' functions, importable from here as before (agrnav.datasets.labels)
    "IGNORE_INDEX", "learning_to_raw", "raw_to_completion", "raw_to_learning", "unknown_raw_ids",
]
