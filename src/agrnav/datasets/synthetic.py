"""Synthetic semantic scene-completion frames in the robot's own domain, in SemanticKITTI format.

AGRNav trains SCONet (section III-A) on SemanticKITTI scene completion: a sparse occupancy grid
from one scan as input, the complete semantic grid as target, and an `invalid` mask of voxels no
scan of the sequence ever observed (Behley et al., ICCV 2019, section 4.2). This module makes the
same triple from our ground-truth worlds, so one training and evaluation path serves both:

1. Draw a world from the registry (`SynthConfig.worlds`, weighted) with the frame's seed, and a
   plausible robot pose in free space: on the ground (camera at ~0.3 m) or flying (1-2 m), looking
   roughly forward (mostly along the world's start heading), pitched slightly.
2. Grid: the robot-centred window `GridSpec.centered((x, y, -voxel_m), voxel_m, shape)`, layer 0 =
   the floor (as the simulator's perception window, docs/CONTRACTS.md).
3. input = voxels holding a depth point of the main view. Points lie exactly on surfaces; each is
   moved 0.1 mm further along its ray, into the solid it hit, so it falls in a voxel the target
   marks occupied (a floor point at z = 0 belongs to the floor layer below, not the air above).
4. target = `World.voxelize` of the same grid (learning classes, 0 = empty).
5. invalid = voxels that no ray of the main view or of `extra_views` nearby viewpoints crossed or
   ended in (Amanatides-Woo traversal; a ray with no return within range marks free space up to
   the range). occluded = voxels the main view did not observe.

Seeds: frame seeds must lie outside the benchmark band (>= BENCHMARK_SEED_LIMIT); the dataset
writer puts training frames at TRAIN_SEED_BASE + seed + i (sequence 00) and validation frames at
VALID_SEED_BASE + seed + i (sequence 08), and records every seed, pose and GridSpec in index.json.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agrnav.config import save_yaml, to_dict
from agrnav.errors import AgrnavError, BadArgumentError, BadConfigError, is_real
from agrnav.grid import GridSpec
from agrnav.world.camera import INTO_SURFACE_M, CameraConfig, CameraPose, DepthCamera
from agrnav.world.generators import (
    BENCHMARK_SEED_LIMIT,
    TRAIN_SEED_BASE,
    VALID_SEED_BASE,
    make_world,
    world_names,
)
from agrnav.world.raycast import traverse_voxels
from agrnav.world.world import World

#: Seeds of one split stay inside one band of this width.
_SEED_BAND = 10_000_000
TRAIN_SEQUENCE = "00"
VALID_SEQUENCE = "08"
INDEX_FORMAT = "agrnav-synth-v1"


@dataclass(frozen=True)
class SynthConfig:
    """How synthetic scene-completion frames are drawn."""

    grid_shape: tuple[int, int, int] = field(default=(64, 64, 16), metadata={"help": "voxels along x, y, z"})
    voxel_m: float = field(default=0.2, metadata={"help": "voxel edge (m)"})
    worlds: tuple[str, ...] = field(default=("street", "square_room_wall", "corridor_wall"),
                                    metadata={"help": "world generators to draw frames from"})
    world_weights: tuple[float, ...] = field(default=(0.5, 0.3, 0.2),
                                             metadata={"help": "relative frequency of each world"})
    extra_views: int = field(default=4, metadata={"help": "nearby viewpoints whose rays also mark voxels valid"})
    extra_view_radius_m: float = field(default=2.0, metadata={"help": "extra viewpoints lie within this distance"})
    camera: CameraConfig = field(default_factory=lambda: CameraConfig(stride_px=8),
                                 metadata={"help": "depth camera; stride 8 = the simulator's default camera, "
                                                   "so training inputs have the density the robot sees"})
    ground_probability: float = field(default=0.5, metadata={"help": "share of frames taken on the ground"})
    ground_camera_height_m: float = field(default=0.3, metadata={"help": "camera height when driving (m)"})
    flight_height_min_m: float = field(default=1.0, metadata={"help": "lowest flying camera height (m)"})
    flight_height_max_m: float = field(default=2.0, metadata={"help": "highest flying camera height (m)"})
    heading_noise_rad: float = field(default=0.6, metadata={"help": "std of the yaw around the world's heading"})
    forward_probability: float = field(default=0.6,
                                       metadata={"help": "share of frames looking along the world's heading"})
    pitch_min_rad: float = field(default=-0.1, metadata={"help": "pitch range, positive looks down (rad)"})
    pitch_max_rad: float = field(default=0.3, metadata={"help": "pitch range, positive looks down (rad)"})
    robot_radius_m: float = field(default=0.3, metadata={"help": "free radius required around a camera pose (m)"})
    valid_fraction: float = field(default=0.1, metadata={"help": "share of dataset frames written to sequence 08"})

    def __post_init__(self) -> None:
        if len(self.grid_shape) != 3 or any(isinstance(n, bool) or not isinstance(n, int) or n < 1
                                            for n in self.grid_shape):
            raise BadConfigError(f"SynthConfig.grid_shape: expected 3 integers >= 1, found {self.grid_shape!r}")
        if not (isinstance(self.voxel_m, (int, float)) and math.isfinite(self.voxel_m) and self.voxel_m > 0):
            raise BadConfigError(f"SynthConfig.voxel_m: expected a finite number > 0, found {self.voxel_m!r}")
        known = world_names()
        if not self.worlds or any(w not in known for w in self.worlds):
            raise BadConfigError(f"SynthConfig.worlds: expected names from {known}, found {list(self.worlds)}")
        w = np.asarray(self.world_weights, dtype=float)
        if w.shape != (len(self.worlds),) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise BadConfigError(f"SynthConfig.world_weights: expected {len(self.worlds)} weights >= 0 with a "
                                 f"positive sum, found {list(self.world_weights)}")
        if isinstance(self.extra_views, bool) or not isinstance(self.extra_views, int) or self.extra_views < 0:
            raise BadConfigError(f"SynthConfig.extra_views: expected an integer >= 0, found {self.extra_views!r}")
        for name in ("ground_probability", "forward_probability", "valid_fraction"):
            v = getattr(self, name)
            if not (is_real(v) and 0 <= v <= 1):
                raise BadConfigError(f"SynthConfig.{name}: expected a number in [0, 1], found {v!r}")
        if not 0 < self.flight_height_min_m <= self.flight_height_max_m:
            raise BadConfigError(f"SynthConfig: expected 0 < flight_height_min_m <= flight_height_max_m, found "
                                 f"{self.flight_height_min_m}, {self.flight_height_max_m}")
        if not self.pitch_min_rad <= self.pitch_max_rad:
            raise BadConfigError(f"SynthConfig: expected pitch_min_rad <= pitch_max_rad, found "
                                 f"{self.pitch_min_rad}, {self.pitch_max_rad}")
        for name in ("ground_camera_height_m", "extra_view_radius_m", "robot_radius_m", "heading_noise_rad"):
            v = getattr(self, name)
            if not (is_real(v) and math.isfinite(v) and v >= 0):
                raise BadConfigError(f"SynthConfig.{name}: expected a finite number >= 0, found {v!r}")


def _check_frame_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise BadArgumentError(f"generate_frame.seed: expected an integer, found {seed!r}")
    if seed < BENCHMARK_SEED_LIMIT:
        raise BadArgumentError(f"generate_frame.seed: expected >= {BENCHMARK_SEED_LIMIT} (seeds below are the "
                               f"benchmark's worlds; use TRAIN_SEED_BASE + i), found {seed}")
    return int(seed)


def _sample_pose(world: World, rng: np.random.Generator, cfg: SynthConfig, near=None, mode=None) -> tuple:
    """A free camera pose (CameraPose, mode) in `world`; near = (x, y, yaw) keeps it close to a pose."""
    lo = np.asarray(world.bounds_min_m[:2]) + 0.5
    hi = np.asarray(world.bounds_max_m[:2]) - 0.5
    for _ in range(500):
        if mode is None:
            m = "ground" if rng.random() < cfg.ground_probability else "air"
        else:
            m = mode
        z = (cfg.ground_camera_height_m if m == "ground"
             else float(rng.uniform(cfg.flight_height_min_m, cfg.flight_height_max_m)))
        if near is None:
            xy = rng.uniform(lo, hi)
            if rng.random() < cfg.forward_probability:
                yaw = world.start_yaw_rad + float(rng.normal(0.0, cfg.heading_noise_rad))
            else:
                yaw = float(rng.uniform(-math.pi, math.pi))
        else:
            r = cfg.extra_view_radius_m * math.sqrt(float(rng.random()))
            a = float(rng.uniform(-math.pi, math.pi))
            xy = np.asarray(near[:2]) + r * np.array([math.cos(a), math.sin(a)])
            yaw = float(near[2])
        if np.any(xy < lo) or np.any(xy > hi):
            continue
        # The robot body must be free: a sphere around the camera clear of obstacles and the floor.
        centre = (float(xy[0]), float(xy[1]), max(z, cfg.robot_radius_m + 1e-6))
        if world.collides_sphere(centre, cfg.robot_radius_m):
            continue
        pitch = float(rng.uniform(cfg.pitch_min_rad, cfg.pitch_max_rad))
        yaw = math.remainder(yaw, 2 * math.pi)
        return CameraPose((float(xy[0]), float(xy[1]), z), yaw, pitch), m
    raise AgrnavError(f"synthetic: no free camera pose in world {world.name!r} (seed {world.seed}) in 500 draws")


def _mark_rays(grid: GridSpec, rays, out: np.ndarray) -> np.ndarray:
    """OR into `out` every voxel a frame's rays crossed or ended in (their returns pushed into the surface)."""
    hit = np.isfinite(rays.t_m)
    length = np.where(hit, rays.t_m + INTO_SURFACE_M, rays.max_t_m)
    use = ~rays.too_near
    return traverse_voxels(grid, np.broadcast_to(rays.origin_m, rays.dirs.shape)[use], rays.dirs[use], length[use],
                           include_end=True, out=out)


def generate_frame(seed: int, cfg: SynthConfig | None = None) -> dict:
    """One synthetic frame, deterministic for `seed` (>= BENCHMARK_SEED_LIMIT).

    Returns a dict: input bool [X, Y, Z], target uint8 [X, Y, Z] (learning classes, 0 = empty),
    invalid bool, occluded bool, pose (CameraPose), mode ('ground' or 'air'), extra_poses (list of
    CameraPose), grid (GridSpec), world (name), seed, world_resample_count, num_points.
    """
    cfg = cfg or SynthConfig()
    seed = _check_frame_seed(seed)
    # A separate stream for the world choice and the poses, derived from the seed.
    rng = np.random.default_rng([seed, 0x5EED])
    w = np.asarray(cfg.world_weights, dtype=float)
    name = cfg.worlds[int(rng.choice(len(cfg.worlds), p=w / w.sum()))]
    world = make_world(name, seed)
    pose, mode = _sample_pose(world, rng, cfg)
    grid = GridSpec.centered((pose.position_m[0], pose.position_m[1], -cfg.voxel_m), cfg.voxel_m, cfg.grid_shape)
    cam = DepthCamera(cfg.camera)
    rays = cam.cast(world, pose)
    hit = np.isfinite(rays.t_m)
    pts = rays.origin_m + rays.dirs[hit] * (rays.t_m[hit, None] + INTO_SURFACE_M)
    inp = grid.points_to_occupancy(pts)
    occupied, target = world.voxelize(grid)
    seen_main = _mark_rays(grid, rays, np.zeros(grid.shape, dtype=bool))
    valid = seen_main.copy()
    extra = []
    for _ in range(cfg.extra_views):
        p, _m = _sample_pose(world, rng, cfg, near=(*pose.position_m[:2], 0.0), mode=mode)
        # Spread the extra views' headings around the circle so they see beside and behind the robot.
        yaw = pose.yaw_rad + 2 * math.pi * (len(extra) + 1) / (cfg.extra_views + 1) + float(rng.normal(0, 0.2))
        p = CameraPose(p.position_m, math.remainder(yaw, 2 * math.pi), p.pitch_rad)
        extra.append(p)
        _mark_rays(grid, cam.cast(world, p), valid)
    return {"input": inp, "target": target, "invalid": ~valid, "occluded": ~seen_main, "pose": pose, "mode": mode,
            "extra_poses": extra, "grid": grid, "world": name, "seed": seed,
            "world_resample_count": world.resample_count, "num_points": int(hit.sum())}


def frame_seeds(frames: int, seed: int, valid_fraction: float) -> list[tuple[str, int]]:
    """(sequence, frame seed) of each dataset frame: training first (sequence 00), then validation (08)."""
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 1:
        raise BadArgumentError(f"generate_dataset.frames: expected an integer >= 1, found {frames!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BadArgumentError(f"generate_dataset.seed: expected an integer >= 0, found {seed!r}")
    if seed + frames > _SEED_BAND:
        raise BadArgumentError(f"generate_dataset: expected seed + frames <= {_SEED_BAND} (one seed band), "
                               f"found {seed} + {frames}")
    # At least one validation frame whenever there is a share for it, so that a small dataset can
    # still be scored on its valid split (sequence 08); at least one training frame always.
    n_valid = min(max(int(round(frames * valid_fraction)), 1 if valid_fraction > 0 else 0), frames - 1)
    n_train = frames - n_valid
    out = [(TRAIN_SEQUENCE, TRAIN_SEED_BASE + seed + i) for i in range(n_train)]
    out += [(VALID_SEQUENCE, VALID_SEED_BASE + seed + i) for i in range(n_valid)]
    assert all(s >= BENCHMARK_SEED_LIMIT for _, s in out)  # never a benchmark world
    return out


def generate_dataset(out_dir, frames: int, grid=(64, 64, 16), voxel_m: float = 0.2, seed: int = 0,
                     progress: Callable[[int], object] | None = None, cfg: SynthConfig | None = None,
                     overwrite: bool = False) -> Path:
    """Write `frames` synthetic frames under out_dir/sequences/{00,08}/voxels/ and out_dir/index.json.

    Each frame: XXXXXX.bin (input), .label (raw ids via learning_map_inv), .invalid, .occluded.
    `grid` and `voxel_m` override `cfg.grid_shape` / `cfg.voxel_m`. `progress`, if given, is called
    with 1 after each frame is written (e.g. a `tqdm` bar's `update`). An out_dir that already holds a
    dataset is an error unless `overwrite`. Returns the path of index.json.
    """
    from agrnav.config import replace
    from agrnav.datasets.labels import learning_to_raw
    from agrnav.datasets.semantic_kitti import frame_name, write_frame

    base = cfg or SynthConfig()
    try:
        cfg = replace(base, grid_shape=tuple(int(n) for n in grid), voxel_m=float(voxel_m))
    except (TypeError, ValueError) as e:
        raise BadArgumentError(f"generate_dataset: grid / voxel_m: {e}") from None
    out = Path(out_dir)
    index_path = out / "index.json"
    if not overwrite and (index_path.exists() or (out / "sequences").exists()):
        raise BadArgumentError(f"generate_dataset.out_dir: expected a new or empty folder, found an existing "
                               f"dataset in {out} (pass overwrite=True to replace it)")
    plan = frame_seeds(frames, seed, cfg.valid_fraction)
    out.mkdir(parents=True, exist_ok=True)
    save_yaml(cfg, out / "synth_config.yaml")
    counters = {TRAIN_SEQUENCE: 0, VALID_SEQUENCE: 0}
    records = []
    for sequence, frame_seed in plan:
        fr = generate_frame(frame_seed, cfg)
        fid = frame_name(counters[sequence])
        counters[sequence] += 1
        write_frame(out / "sequences" / sequence / "voxels", fid, fr["input"], label=learning_to_raw(fr["target"]),
                    invalid=fr["invalid"], occluded=fr["occluded"])
        records.append({"sequence": sequence, "frame_id": fid, "seed": frame_seed, "world": fr["world"],
                        "world_resample_count": fr["world_resample_count"], "mode": fr["mode"],
                        "pose": fr["pose"].to_dict(), "extra_poses": [p.to_dict() for p in fr["extra_poses"]],
                        "grid": fr["grid"].to_dict(), "num_points": fr["num_points"],
                        "input_voxels": int(fr["input"].sum()), "occupied_voxels": int((fr["target"] > 0).sum()),
                        "invalid_voxels": int(fr["invalid"].sum())})
        if progress is not None:
            progress(1)
    index = {"format": INDEX_FORMAT, "seed": int(seed), "frames": records,
             "splits": {"train": [TRAIN_SEQUENCE], "valid": [VALID_SEQUENCE] if counters[VALID_SEQUENCE] else []},
             "grid_shape": list(cfg.grid_shape), "voxel_m": cfg.voxel_m, "config": to_dict(cfg)}
    index_path.write_text(json.dumps(index, indent=1))
    return index_path


def read_index(out_dir) -> dict:
    """The index.json of a synthetic dataset, with each frame's GridSpec and CameraPose rebuilt."""
    p = Path(out_dir) / "index.json"
    if not p.is_file():
        from agrnav.errors import BadInputFileError
        raise BadInputFileError(f"{p}: expected a synthetic dataset index, found no such file")
    index = json.loads(p.read_text())
    for r in index["frames"]:
        r["grid"] = GridSpec.from_dict(r["grid"])
        r["pose"] = CameraPose(**r["pose"])
    return index
