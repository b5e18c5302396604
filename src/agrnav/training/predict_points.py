"""`agrnav predict`: one real point cloud through a checkpoint, written as SemanticKITTI files, arrays and a picture.

The cloud is read and voxelised into the checkpoint's window around the sensor by
`agrnav.perception.points` (frames, the floor rule and the observed-free channel are documented
there and in docs/CONTRACTS.md, "Perception"). A 1-channel checkpoint gets the occupancy, a 2-channel
one also the free voxels that the scan's rays crossed. The output folder receives (files of an
earlier run are replaced):

    input.bin          the input occupancy, bit-packed like a SemanticKITTI `voxels/*.bin`
    prediction.label   the predicted classes as uint16 raw SemanticKITTI ids (LEARNING_MAP_INV); an
                       occupancy-only model (OPNet) writes its occupied voxels as class 1 (raw id 10),
                       as `evaluate_checkpoint` does
    prediction.npz     occupied (bool), classes (uint8; 255 = occupied without semantics), input, free
                       (bool), origin_m, voxel_m, shape, pose (x, y, z, yaw): [X, Y, Z] arrays, C order
    prediction.png     top-down views of the input and the prediction above the floor layer

Both readers of the files know the grid from the npz (or the checkpoint): `read_bin(path, shape)`,
`read_label(path, shape)`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agrnav.datasets.labels import CLASS_NAMES, learning_to_raw
from agrnav.datasets.semantic_kitti import write_bin, write_label
from agrnav.errors import BadArgumentError
from agrnav.perception.points import SensorPose, read_point_cloud, scan_window_grid, voxelize_scan
from agrnav.perception.predictor import OCCUPIED_NO_SEMANTICS, Predictor

#: The files `predict_points` writes into its output folder.
OUTPUT_FILES = ("input.bin", "prediction.label", "prediction.npz", "prediction.png")


def predict_points(points_path: str | Path, checkpoint: str | Path, out_dir: str | Path,
                   pose: SensorPose | None = None, grid_shape=None, voxel_m: float | None = None,
                   device: str = "cpu", dtype: str = "fp32") -> dict:
    """Run `checkpoint` on the point cloud `points_path` seen from `pose` (default: the sensor at the
    world origin, on the ground) and write OUTPUT_FILES into `out_dir`; returns a summary (counts of
    points and voxels, the window, the files).

    `grid_shape` and `voxel_m` default to the checkpoint's; other values raise BadArgumentError naming
    both (the network only knows the window it was trained on).
    """
    pose = SensorPose() if pose is None else pose
    points = read_point_cloud(points_path)
    predictor = Predictor.from_checkpoint(checkpoint, device, dtype=dtype)
    if grid_shape is not None and tuple(int(n) for n in grid_shape) != predictor.grid_shape:
        raise BadArgumentError(f"grid_shape (--grid): expected the checkpoint's grid {predictor.grid_shape} "
                               f"({checkpoint}), found {tuple(grid_shape)}")
    if voxel_m is not None and not math.isclose(float(voxel_m), predictor.voxel_m, rel_tol=1e-9):
        raise BadArgumentError(f"voxel_m (--voxel-m): expected the checkpoint's voxel {predictor.voxel_m} m "
                               f"({checkpoint}), found {voxel_m}")
    grid = scan_window_grid(pose, predictor.voxel_m, predictor.grid_shape)
    window = voxelize_scan(points, pose, grid, source=str(points_path))
    occupied, classes = predictor.predict(window.occupied, window.free if predictor.in_channels == 2 else None)

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_bin(out / "input.bin", window.occupied)
    label_classes = classes if predictor.semantic else occupied.astype(np.uint8)
    write_label(out / "prediction.label", learning_to_raw(label_classes))
    np.savez_compressed(out / "prediction.npz", occupied=occupied, classes=classes, input=window.occupied,
                        free=window.free, origin_m=np.asarray(grid.origin_m), voxel_m=np.float64(grid.voxel_m),
                        shape=np.asarray(grid.shape, dtype=np.int64), pose=np.asarray(pose.to_list()))
    plot_prediction(out / "prediction.png", window.occupied, occupied, classes, grid, pose,
                    title=f"{predictor.model_name}: {Path(points_path).name}")
    return {"points_file": str(points_path), "checkpoint": str(checkpoint), "model": predictor.model_name,
            "in_channels": predictor.in_channels, "pose": dict(zip(("x_m", "y_m", "z_m", "yaw_rad"), pose.to_list())),
            "grid": grid.to_dict(), "points": window.n_points, "points_nonfinite_dropped": window.n_nonfinite,
            "points_outside_window": window.n_outside, "points_in_window": window.n_inside,
            "input_occupied_voxels": int(window.occupied.sum()), "input_free_voxels": int(window.free.sum()),
            "predicted_occupied_voxels": int(occupied.sum()),
            "files": {name: str(out / name) for name in OUTPUT_FILES}}


def _top_class(classes: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """uint8 [X, Y]: the class of the highest occupied voxel of each column (0 where none)."""
    z = classes.shape[2]
    top = z - 1 - np.argmax(occupied[:, :, ::-1], axis=2)
    picked = np.take_along_axis(classes, top[:, :, None], axis=2)[:, :, 0]
    return np.where(occupied.any(axis=2), picked, 0).astype(np.uint8)


def plot_prediction(path: str | Path, input_occupied: np.ndarray, occupied: np.ndarray, classes: np.ndarray,
                    grid, pose: SensorPose, title: str = "") -> Path:
    """Write a PNG: left, the input occupancy above the floor layer (any voxel of the column); right, the
    predicted class of the highest occupied voxel of each column above the floor; the sensor and its
    heading on both. Headless (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    lo, hi = grid.origin, grid.max_m
    extent = (lo[0], hi[0], lo[1], hi[1])
    above = slice(1, None)  # layer 0 is the floor slab
    top = _top_class(classes[:, :, above], occupied[:, :, above])
    palette = plt.get_cmap("tab20")
    rgb = np.ones((*top.shape, 3))
    present = [int(c) for c in np.unique(top) if c != 0]
    for c in present:
        rgb[top == c] = (0.45, 0.45, 0.45) if c == OCCUPIED_NO_SEMANTICS else palette(c % 20)[:3]
    fig, (ax_in, ax_out) = plt.subplots(1, 2, figsize=(12, 5.8))
    ax_in.imshow(input_occupied[:, :, above].any(axis=2).T, origin="lower", extent=extent, cmap="Greys",
                 vmin=0, vmax=1.2, interpolation="nearest")
    ax_in.set_title(f"input: {int(input_occupied.sum())} occupied voxels")
    ax_out.imshow(rgb.transpose(1, 0, 2), origin="lower", extent=extent, interpolation="nearest")
    ax_out.set_title(f"prediction: {int(occupied.sum())} occupied voxels (top class above the floor)")
    arrow = 0.08 * (hi[0] - lo[0])
    for ax in (ax_in, ax_out):
        ax.plot(pose.x_m, pose.y_m, "ro", ms=5)
        ax.arrow(pose.x_m, pose.y_m, arrow * math.cos(pose.yaw_rad), arrow * math.sin(pose.yaw_rad), color="r",
                 width=0.01 * (hi[0] - lo[0]))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
    names = list(CLASS_NAMES)
    handles = [Patch(color=(0.45, 0.45, 0.45) if c == OCCUPIED_NO_SEMANTICS else palette(c % 20),
                     label="occupied" if c == OCCUPIED_NO_SEMANTICS else names[c]) for c in present]
    if handles:
        ax_out.legend(handles=handles, loc="upper right", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=100)
    plt.close(fig)
    return p


__all__ = ["OUTPUT_FILES", "plot_prediction", "predict_points"]
