"""Scene-completion training pairs from the simulator's own loop (`agrnav data loop`).

The shipped networks were first trained on single depth frames (agrnav.datasets.synthetic), but
in the loop they are given the fused map window, which looks different: denser, more floor, most
of it outside the current view. This writer records what the network is actually given: it runs
closed-loop episodes of benchmark methods on training-band world seeds (never benchmark seeds) and,
at every perception call (the episode's schedule, also for methods without a network), writes

- `.bin`      the network's input window (occupied channel), byte for byte what it was given;
- `.free`     the second input channel: voxels the map observed and found free (our extension);
- `.label`    the ground truth (`World.voxelize` of the window, raw SemanticKITTI ids), complete
              everywhere, never-observed space included: the simulator knows it;
- `.invalid`  voxels without ground truth: those outside the map (their predictions are dropped);
- `.occluded` voxels the map never observed (neither channel set): where prediction is scored;

in the SemanticKITTI layout `OUT/sequences/NN/voxels/XXXXXX.*` (docs/facts.md section 3; the
`.free` file has the `.bin` format), and `OUT/index.json` with each frame's world, world seed,
method, time, pose and window. Methods with a network collect the states the network's own policy
visits (DAgger-style, Ross et al. 2011), not only those of the network-free baselines.

Splits: training episodes use world seeds TRAIN_SEED_BASE + seed + i (sequence 00), validation
VALID_SEED_BASE + ... (08), test TEST_SEED_BASE + ... (11). A run is resumable: the index is
rewritten after every episode, and `resume=True` skips the episodes it already lists.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agrnav.config import save_yaml, to_dict
from agrnav.datasets.semantic_kitti import FINE_VOXELS_DIR
from agrnav.errors import BadArgumentError, BadConfigError, BadInputFileError
from agrnav.folder_lock import FolderLock
from agrnav.world.generators import TEST_SEED_BASE, TRAIN_SEED_BASE, VALID_SEED_BASE, world_names

INDEX_FORMAT = "agrnav-loop-v1"
#: split -> (sequence, first world seed of the band)
SPLITS = {"train": ("00", TRAIN_SEED_BASE), "valid": ("08", VALID_SEED_BASE), "test": ("11", TEST_SEED_BASE)}


@dataclass(frozen=True)
class LoopDataConfig:
    """Which episodes are run and recorded."""

    worlds: tuple[str, ...] = field(default=("square_room", "corridor"),
                                    metadata={"help": "registered worlds to run episodes in"})
    methods: tuple[str, ...] = field(default=("zhang", "agrnav"),
                                     metadata={"help": "registered methods whose episodes are recorded"})
    train_episodes: int = field(default=20, metadata={"help": "training episodes per world and method"})
    valid_episodes: int = field(default=2, metadata={"help": "validation episodes per world and method"})
    test_episodes: int = field(default=0, metadata={"help": "held-out test episodes per world and method"})
    seed: int = field(default=0, metadata={"help": "offset of the world seeds inside each band"})
    every: int = field(default=1, metadata={"help": "keep every n-th perception call of an episode"})
    checkpoints_dir: str | None = field(default=None, metadata={
        "help": "where the methods' networks come from (<dir>/<model>/); null = the shipped ones"})
    fine_voxel_m: float | None = field(default=None, metadata={
        "help": "also write each window on this finer lattice (the map's 0.1 m: the fine head's data) into "
                "sequences/NN/voxels_fine/; null = the window only, m"})

    def __post_init__(self) -> None:
        known = world_names()
        if not self.worlds or any(w not in known for w in self.worlds):
            raise BadConfigError(f"LoopDataConfig.worlds: expected names from {known}, found {list(self.worlds)}")
        from agrnav.sim.methods import method_names

        if not self.methods or any(m not in method_names() for m in self.methods):
            raise BadConfigError(f"LoopDataConfig.methods: expected names from {method_names()}, "
                                 f"found {list(self.methods)}")
        for name in ("train_episodes", "valid_episodes", "test_episodes", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise BadConfigError(f"LoopDataConfig.{name}: expected an integer >= 0, found {v!r}")
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise BadConfigError(f"LoopDataConfig.every: expected an integer >= 1, found {self.every!r}")
        fv = self.fine_voxel_m
        if fv is not None and (isinstance(fv, bool) or not isinstance(fv, (int, float)) or not fv > 0):
            raise BadConfigError(f"LoopDataConfig.fine_voxel_m: expected null or a number > 0, found {fv!r}")
        if self.train_episodes + self.valid_episodes + self.test_episodes == 0:
            raise BadConfigError("LoopDataConfig: expected at least one episode, found 0 in every split")
        if self.seed + max(self.train_episodes, self.valid_episodes, self.test_episodes) > TRAIN_SEED_BASE:
            raise BadConfigError(f"LoopDataConfig.seed: expected seed + episodes inside one seed band "
                                 f"({TRAIN_SEED_BASE}), found {self.seed}")


@dataclass(frozen=True)
class EpisodeSpec:
    split: str
    world: str
    method: str
    world_seed: int

    @property
    def key(self) -> str:
        return f"{self.split}/{self.world}/{self.method}/{self.world_seed}"


def episode_specs(cfg: LoopDataConfig) -> list[EpisodeSpec]:
    """Every episode of a run, in the order they are run (split, then index, world, method)."""
    out = []
    for split, n in (("train", cfg.train_episodes), ("valid", cfg.valid_episodes), ("test", cfg.test_episodes)):
        base = SPLITS[split][1]
        for i in range(n):
            for w in cfg.worlds:
                for m in cfg.methods:
                    out.append(EpisodeSpec(split, w, m, base + cfg.seed + i))
    return out


def sample_files(sample) -> dict[str, np.ndarray]:
    """The frame files of one PerceptionSample (agrnav.sim.episode): name -> array, see module doc."""
    from agrnav.datasets.labels import learning_to_raw

    v = sample.views
    classes = np.where(sample.truth_occupied, sample.truth_classes, 0).astype(np.uint8)
    return {"input": v.occupied, "free": v.free, "label": learning_to_raw(classes), "invalid": ~v.inside,
            "occluded": ~v.observed}


def write_sample(voxels_dir: Path, frame_id: int, sample) -> None:
    """Write one sample as frame `frame_id` of `voxels_dir` (the four SemanticKITTI files and `.free`)."""
    from agrnav.datasets.semantic_kitti import write_frame

    f = sample_files(sample)
    write_frame(voxels_dir, frame_id, f["input"], label=f["label"], invalid=f["invalid"], occluded=f["occluded"],
                free=f["free"])




def fine_sample(sample, voxel_m: float):
    """The PerceptionSample's window on the finer lattice of `voxel_m` (same map state, same truth rule)."""
    from agrnav.sim.episode_state import PerceptionSample

    views, occ, cls = sample.at_voxel(voxel_m)
    return PerceptionSample(views, occ, cls, sample.t_s, sample.position_m, sample.yaw_rad, None)


def _read_index(path: Path) -> dict:
    try:
        index = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise BadInputFileError(f"{path}: expected a loop-data index (JSON), found an unreadable file ({e})") from None
    if not isinstance(index, dict) or index.get("format") != INDEX_FORMAT:
        raise BadInputFileError(f"{path}: expected format {INDEX_FORMAT!r}, found "
                                f"{index.get('format') if isinstance(index, dict) else type(index).__name__!r}")
    return index


def _write_index(path: Path, index: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(index, indent=1))
    os.replace(tmp, path)  # atomic: a stopped run leaves the last complete index


def generate_loop_dataset(out_dir, cfg: LoopDataConfig | None = None, resume: bool = False,
                          progress: Callable[[EpisodeSpec, int], object] | None = None,
                          episode_cfg=None, planner_cfg=None) -> Path:
    """Run and record the episodes of `cfg` into `out_dir` (see module doc); returns index.json's path.

    A folder that already holds a dataset is an error unless `resume` (then its config, episode config and
    planner config must equal these and the episodes it lists are skipped). `progress(spec, frames_written)` is
    called after each episode. `episode_cfg` (EpisodeConfig) and `planner_cfg` (PlannerConfig, the methods on the
    kinodynamic planner; `fan` keeps its own) default to the benchmark's (the simulator's planner,
    `sim_planner_base`, which the index records).
    """
    from agrnav.sim.episode import EpisodeConfig
    from agrnav.sim.methods import sim_planner_base

    cfg = cfg or LoopDataConfig()
    episode_cfg = episode_cfg or EpisodeConfig()
    planner_cfg = planner_cfg or sim_planner_base()
    configs = {"config": (LoopDataConfig(), cfg), "episode_config": (EpisodeConfig(), episode_cfg),
               "planner_config": (sim_planner_base(), planner_cfg)}
    out = Path(out_dir)
    index_path = out / "index.json"
    if index_path.exists() or (out / "sequences").exists():
        if not resume:
            raise BadArgumentError(f"generate_loop_dataset.out_dir: expected a new or empty folder, found an "
                                   f"existing dataset in {out} (resume=True continues it)")
        index = _read_index(index_path)
        as_json = lambda c: json.loads(json.dumps(to_dict(c)))  # noqa: E731 (JSON's string keys, as the index)
        for key, (default, given) in configs.items():
            # fields added since the folder was written, and a config it does not record (older folders): defaults
            written, found = {**as_json(default), **index.get(key, {})}, as_json(given)
            changed = sorted(k for k in written.keys() | found.keys() if written.get(k) != found.get(k))
            if changed:
                raise BadArgumentError(
                    f"generate_loop_dataset: {index_path} was written with {key} "
                    f"{ {k: written.get(k) for k in changed} }, expected the same to resume, found "
                    f"{ {k: found.get(k) for k in changed} } (differs in {changed})")
    else:
        out.mkdir(parents=True, exist_ok=True)
        save_yaml(cfg, out / "loop_config.yaml")
        index = {"format": INDEX_FORMAT, **{key: to_dict(given) for key, (_d, given) in configs.items()},
                 "episodes": [], "frames": [],
                 "splits": {s: [seq] for s, (seq, _) in SPLITS.items()}}
    with FolderLock(out / ".lock"):
        return _run(out, index_path, index, cfg, episode_cfg, planner_cfg, progress)


def _drop_orphans(out: Path, counters: dict[str, int]) -> None:
    """Delete the frame files of an episode that was stopped half way (numbered past the index)."""
    for seq, n in counters.items():
        for vdir in (out / "sequences" / seq / "voxels", out / "sequences" / seq / FINE_VOXELS_DIR):
            if vdir.is_dir():
                for f in vdir.iterdir():
                    if f.stem.isdigit() and int(f.stem) >= n:
                        f.unlink()


def _run(out: Path, index_path: Path, index: dict, cfg: LoopDataConfig, episode_cfg, planner_cfg, progress
         ) -> Path:
    from agrnav.sim.episode import run_episode
    from agrnav.sim.methods import make_method, planner_config_for
    from agrnav.world.generators import make_world

    done = {e["key"] for e in index["episodes"]}
    counters = {seq: 0 for seq, _ in SPLITS.values()}
    for r in index["frames"]:
        counters[r["sequence"]] = max(counters[r["sequence"]], int(r["frame_id"]) + 1)
    _drop_orphans(out, counters)
    methods: dict[str, object] = {}
    for spec in episode_specs(cfg):
        if spec.key in done:
            continue
        if spec.method not in methods:
            methods[spec.method] = make_method(spec.method, checkpoints_dir=cfg.checkpoints_dir,
                                               planner_config=planner_config_for(spec.method, planner_cfg))
        seq = SPLITS[spec.split][0]
        vdir = out / "sequences" / seq / "voxels"
        records: list[dict] = []
        calls = [0]

        def record(sample, spec=spec, seq=seq, vdir=vdir, records=records, calls=calls) -> None:
            calls[0] += 1
            if (calls[0] - 1) % cfg.every:
                return
            fid = counters[seq]
            counters[seq] += 1
            write_sample(vdir, fid, sample)
            v = sample.views
            extra = {}
            if cfg.fine_voxel_m is not None:
                fs = fine_sample(sample, cfg.fine_voxel_m)
                write_sample(vdir.parent / FINE_VOXELS_DIR, fid, fs)
                extra = {"fine_grid": fs.views.window.to_dict()}
            records.append({**extra, "sequence": seq, "frame_id": f"{fid:06d}", "world": spec.world,
                            "world_seed": spec.world_seed, "method": spec.method, "t_s": sample.t_s,
                            "position_m": [float(x) for x in sample.position_m], "yaw_rad": float(sample.yaw_rad),
                            "grid": v.window.to_dict(), "input_voxels": int(v.occupied.sum()),
                            "free_voxels": int(v.free.sum()), "unobserved_voxels": int((~v.observed).sum()),
                            "occupied_voxels": int(sample.truth_occupied.sum())})

        world = make_world(spec.world, spec.world_seed)
        res = run_episode(world, methods[spec.method], episode_cfg, seed=spec.world_seed, recorder=record)
        index["frames"].extend(records)
        index["episodes"].append({"key": spec.key, "split": spec.split, "world": spec.world,
                                  "method": spec.method, "world_seed": spec.world_seed,
                                  "outcome": res.metrics["outcome"], "frames": len(records),
                                  "time_s": res.metrics["time_s"]})
        _write_index(index_path, index)
        if progress is not None:
            progress(spec, len(records))
    return index_path
