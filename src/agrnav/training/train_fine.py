"""Training of the fine occupancy head on a frozen scene-completion network (`agrnav ssc train-fine`).

The head (agrnav.perception.fine_head) refines a coarse network's occupancy to the map's 0.1 m.
It is trained on loop data written with `agrnav data loop --fine-voxel 0.1`: every frame has the
coarse window (`sequences/NN/voxels/`) and the same window on the map's lattice
(`sequences/NN/voxels_fine/`: the map's own occupied / observed-free voxels, the ground truth, the
never-observed and no-ground-truth masks).

What is learned and where: binary cross-entropy on the fine voxels that the map has never
observed, inside the map, above the floor slab. Only there does the head's answer reach the
planner: a voxel observed free always wins over a prediction and one observed occupied is an
obstacle anyway (agrnav.mapping.prediction_update). The coarse network is frozen and run once per
frame before training (its occupancy logit, 64 x 64 x 16 floats per frame, is all the head reads
of it), so training costs the head's own steps only. Random x-y flips as in the coarse recipe.

Validation (every `valid_every` steps, and at the end): precision / recall / IoU on the same voxels
of the validation split, for the head at 0.5 and for the block rule (the coarse voxel's answer
on all its fine voxels, which is what entered the map before); the best checkpoint is kept by the
head's IoU.

Output folder: `best/` and `last/` (fine-head checkpoints: model.safetensors + config.yaml, its
`extra` naming the base checkpoint and the metrics), `last/trainer_state.pt` (optimizer, step,
elapsed time, best so far) for `resume` (which continues from the last validation; its batches are drawn from a
stream seeded with seed + step, not the uninterrupted run's), `train_log.jsonl` (one row per validation). A network uses
its head when the head is copied into its checkpoint folder as `fine/`.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F

from agrnav.config import save_yaml, to_dict
from agrnav.datasets.semantic_kitti import FINE_VOXELS_DIR
from agrnav.errors import BadArgumentError, BadInputFileError
from agrnav.perception.fine_head import (
    FINE_HEAD_NAME,
    FineHeadConfig,
    FineOccupancyHead,
    build_fine_head,
    upsample_blocks,
)
from agrnav.training.fine_config import FineTrainConfig

__all__ = ["FineTrainConfig", "evaluate_head", "load_fine_frames", "train_fine"]


@dataclass
class FineFrames:
    """Frames of some sequences in memory: the frozen network's occupancy logit (float16 [N, X, Y, Z]) and the
    fine grids bit-packed (uint8 [N, bytes]) -- input occupied, input free, target occupied, scored mask."""

    coarse: np.ndarray
    fine_occ: np.ndarray
    fine_free: np.ndarray
    target: np.ndarray
    scored: np.ndarray
    fine_shape: tuple[int, int, int]

    def __len__(self) -> int:
        return len(self.coarse)

    def batch(self, idx, flips=None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(coarse logit [B,X,Y,Z], fine input [B,2,kX,kY,kZ], target [B,kX,kY,kZ], scored mask) as tensors."""
        n = int(np.prod(self.fine_shape))
        unpack = lambda a: np.unpackbits(a[idx], axis=1, count=n).reshape(len(idx), *self.fine_shape)  # noqa: E731
        c = self.coarse[idx].astype(np.float32)
        fo, ff, t, m = unpack(self.fine_occ), unpack(self.fine_free), unpack(self.target), unpack(self.scored)
        if flips is not None:
            for j, (fx, fy) in enumerate(flips):
                axes = tuple(a for a, f in ((0, fx), (1, fy)) if f)
                if axes:
                    c[j], fo[j], ff[j], t[j], m[j] = (np.flip(g[j], axes) for g in (c, fo, ff, t, m))
        x = torch.from_numpy(np.stack([fo, ff], 1).astype(np.float32))
        return (torch.from_numpy(np.ascontiguousarray(c)), x, torch.from_numpy(t.astype(np.float32)),
                torch.from_numpy(m.astype(bool)))


def load_fine_frames(data_root, sequences, predictor, floor_layers: int, max_frames: int | None = None,
                     factor: int = FineHeadConfig.factor) -> FineFrames:
    """Read the frames of `sequences` that have a fine window (`factor` fine voxels per window voxel along each
    axis), run the frozen network on each (once; its occupancy logit as the Predictor gives it in the loop)."""
    from agrnav.datasets.semantic_kitti import list_frames, read_frame, sequence_name

    if predictor.in_channels != 2:
        raise BadArgumentError(f"base: expected a 2-channel network (occupied, observed free), found in_channels "
                               f"{predictor.in_channels}")
    shape = predictor.grid_shape
    fshape = tuple(n * factor for n in shape)
    rows: dict[str, list] = {n: [] for n in ("coarse", "fine_occ", "fine_free", "target", "scored")}
    for seq in sequences:
        sdir = Path(data_root) / "sequences" / sequence_name(seq)
        cdir, fdir = sdir / "voxels", sdir / FINE_VOXELS_DIR
        if not fdir.is_dir():
            raise BadInputFileError(f"{fdir}: expected the fine windows of `agrnav data loop --fine-voxel 0.1`, "
                                    f"found no such folder")
        for fid in list_frames(fdir):
            if max_frames is not None and len(rows["coarse"]) >= max_frames:
                break
            c = read_frame(cdir, fid, shape=shape, require_labels=False)
            f = read_frame(fdir, fid, shape=fshape, require_labels=True)
            if c.free is None or f.free is None or f.occluded is None:
                raise BadInputFileError(f"{fdir}/{fid}: expected .free and .occluded files beside .bin")
            scored = f.occluded.astype(bool) & ~f.invalid.astype(bool)
            scored[:, :, :floor_layers] = False
            rows["coarse"].append(np.clip(predictor.predict_occupancy_logit(c.input, c.free), -60, 60)
                                  .astype(np.float16))
            for name, g in (("fine_occ", f.input), ("fine_free", f.free), ("target", f.label > 0), ("scored", scored)):
                rows[name].append(np.packbits(np.asarray(g, dtype=bool).ravel()))
    if not rows["coarse"]:
        raise BadInputFileError(f"{data_root}: expected fine frames in sequences {list(sequences)}, found none")
    return FineFrames(*(np.stack(rows[n]) for n in ("coarse", "fine_occ", "fine_free", "target", "scored")),
                      fine_shape=fshape)


def fine_loss(logit: torch.Tensor, target: torch.Tensor, scored: torch.Tensor) -> torch.Tensor:
    """Mean binary cross-entropy over the scored voxels (0 when none is scored)."""
    n = scored.sum()
    if int(n) == 0:
        return logit.sum() * 0.0
    return F.binary_cross_entropy_with_logits(logit[scored], target[scored], reduction="sum") / n


def scores(pred: torch.Tensor, target: torch.Tensor, scored: torch.Tensor) -> np.ndarray:
    """(tp, fp, fn) of bool `pred` against `target` on `scored` voxels."""
    p, t = pred & scored, (target > 0.5) & scored
    tp = int((p & t).sum())
    return np.array([tp, int(p.sum()) - tp, int(t.sum()) - tp], dtype=np.int64)


def prf(c: np.ndarray) -> dict:
    tp, fp, fn = (int(v) for v in c)
    div = lambda a, b: a / b if b else None  # noqa: E731
    return {"precision": div(tp, tp + fp), "recall": div(tp, tp + fn), "iou": div(tp, tp + fp + fn),
            "tp": tp, "fp": fp, "fn": fn}


def evaluate_head(head: FineOccupancyHead, frames: FineFrames, batch_size: int = 8, amp: bool = False) -> dict:
    """Scores on never-observed fine voxels of the head at 0.5 and of the block rule (coarse logit >= 0)."""
    k = head.factor
    head_c, block_c = np.zeros(3, np.int64), np.zeros(3, np.int64)
    head.eval()
    for s in range(0, len(frames), batch_size):
        idx = np.arange(s, min(s + batch_size, len(frames)))
        c, x, t, m = frames.batch(idx)
        with torch.inference_mode(), torch.autocast("cpu", torch.bfloat16, enabled=amp):
            logit = head.forward_occupancy(c, x).float()
        head_c += scores(logit >= 0, t, m)
        block = upsample_blocks(c, k) >= 0
        block_c += scores(block, t, m)
    return {"head": prf(head_c), "block": prf(block_c)}


def train_fine(cfg: FineTrainConfig, resume: bool = False, log=print) -> Path:
    """Train the head of `cfg` (see module doc); returns the output folder."""
    from agrnav.perception.checkpoint import save_checkpoint
    from agrnav.perception.predictor import Predictor
    from agrnav.training.train_state import save_trainer_state

    if cfg.num_threads is not None:
        torch.set_num_threads(cfg.num_threads)
    out = Path(cfg.out_dir)
    state_path = out / "last" / "trainer_state.pt"
    if resume and not state_path.is_file():  # said before anything is read or written
        raise BadArgumentError(f"{state_path}: resume expected the trainer state of a previous run, found none")
    if out.exists() and any(out.iterdir()) and not resume:
        raise BadArgumentError(f"train_fine.out_dir: expected a new or empty folder, found {out} (resume continues it)")
    out.mkdir(parents=True, exist_ok=True)
    save_yaml(cfg, out / "config.yaml")
    torch.manual_seed(cfg.seed)
    base = Predictor.from_checkpoint(cfg.base, dtype="auto", fine=False)
    t_load = time.perf_counter()
    hcfg = FineHeadConfig(coarse_z=base.grid_shape[2], in_channels=2, hidden=cfg.hidden)
    train = load_fine_frames(cfg.data_root, cfg.train_sequences, base, cfg.floor_layers, factor=hcfg.factor)
    valid = load_fine_frames(cfg.data_root, cfg.valid_sequences, base, cfg.floor_layers, factor=hcfg.factor)
    log(f"frames: train {len(train)}, valid {len(valid)} ({time.perf_counter() - t_load:.0f} s with the base network)")
    head = FineOccupancyHead(hcfg)
    opt = torch.optim.Adam(head.parameters(), lr=cfg.lr)
    step, elapsed0, best = 0, 0.0, None
    if resume:
        st = torch.load(state_path, map_location="cpu", weights_only=True)
        head.load_state_dict(st["head"])
        opt.load_state_dict(st["optimizer"])
        step, elapsed0, best = int(st["step"]), float(st["elapsed_s"]), st["best"]
    rng = np.random.default_rng(cfg.seed + step)
    t0 = time.perf_counter()

    def elapsed() -> float:
        return elapsed0 + time.perf_counter() - t0

    extra = {"base": str(cfg.base), "base_model": base.model_name, "train_frames": len(train),
             "valid_frames": len(valid), "fine_voxel_m": base.voxel_m / hcfg.factor}

    def save(folder: Path, metrics: dict) -> None:
        save_checkpoint(folder, head, FINE_HEAD_NAME, to_dict(hcfg), {**extra, "metrics": metrics, "step": step},
                        grid_shape=train.fine_shape, voxel_m=base.voxel_m / hcfg.factor, builder=build_fine_head)

    losses: list[float] = []
    while True:
        done = step >= cfg.max_steps or (cfg.max_time_s is not None and elapsed() >= cfg.max_time_s)
        if done or (step and step % cfg.valid_every == 0 and losses):
            m = evaluate_head(head, valid, cfg.batch_size, cfg.amp)
            row = {"step": step, "elapsed_s": round(elapsed(), 1), "train_loss": float(np.mean(losses)) if losses
                   else None, **{f"{who}_{k}": v for who in ("head", "block") for k, v in m[who].items()}}
            with open(out / "train_log.jsonl", "a") as fh:
                fh.write(json.dumps(row) + "\n")
            log(f"step {step}: loss {row['train_loss']}, valid IoU head {m['head']['iou']} block {m['block']['iou']}")
            iou = m["head"]["iou"] or 0.0
            if best is None or iou > best:
                best = iou
                save(out / "best", m)
            save(out / "last", m)
            save_trainer_state(state_path, {"head": head.state_dict(), "optimizer": opt.state_dict(), "step": step,
                                            "elapsed_s": elapsed(), "best": best})  # whole or not at all
            losses = []
            if done:
                return out
        head.train()
        idx = rng.integers(0, len(train), cfg.batch_size)
        flips = rng.random((cfg.batch_size, 2)) < 0.5
        c, x, t, m = train.batch(idx, flips)
        with torch.autocast("cpu", torch.bfloat16, enabled=cfg.amp):
            logit = head.forward_occupancy(c, x)
        loss = fine_loss(logit.float(), t, m)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        step += 1
