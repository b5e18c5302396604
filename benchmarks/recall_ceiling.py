"""How much of the never-observed obstacle space a completion network can know from its window, measured on
recorded loop windows (`agrnav data loop`), per world.

A never-observed occupied voxel (truth occupied, `.occluded`, scored, above the floor layers) is *attached* when
the obstacle it belongs to (its 26-connected component of truly occupied voxels above the floor, inside the
window) has at least one voxel the map observed occupied (the `.bin` input): the window then holds evidence of
that obstacle, and completing it is scene completion. Otherwise the whole obstacle is unseen inside the window
and only a prior over where obstacles stand could place it. The attached share bounds what completion can
recall without guessing; the issue's in-loop target (recall >= 0.5 on never-observed voxels) needs at least that
share to be >= 0.5 or the network to predict unseen obstacles.

With `--checkpoint`, the network's recall on both kinds and its precision on never-observed voxels are printed
too (argmax, and at `--confidence` on p(occupied), the simulator's `prediction_min_confidence`), and with `--curve`
the precision and recall on never-observed voxels per world at each of the listed thresholds on p(occupied).

    python benchmarks/recall_ceiling.py DATA [--sequence 11] [--checkpoint CKPT] [--confidence 0.8] [--curve 0.3,0.5]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import ndimage

from agrnav.datasets.semantic_kitti import read_frame

#: 26-connectivity: voxels touching by a face, an edge or a corner belong to one obstacle
_STRUCTURE = np.ones((3, 3, 3), dtype=bool)


def attached_hidden(truth_occ: np.ndarray, observed_occ: np.ndarray, hidden: np.ndarray) -> np.ndarray:
    """bool [X,Y,Z]: the `hidden` voxels whose 26-connected component of `truth_occ` holds an `observed_occ`
    voxel (see the module doc). All three are bool grids of one window, the floor layers already cleared."""
    labels, n = ndimage.label(truth_occ, structure=_STRUCTURE)
    if n == 0:
        return np.zeros_like(hidden)
    seen = np.zeros(n + 1, dtype=bool)
    seen[np.unique(labels[observed_occ & truth_occ])] = True
    seen[0] = False
    return hidden & seen[labels]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", help="a loop dataset root (index.json, sequences/NN/voxels/)")
    ap.add_argument("--sequence", default="11", help="sequence to read (default 11: held-out test episodes)")
    ap.add_argument("--checkpoint", help="checkpoint folder: also the network's recall on both kinds")
    ap.add_argument("--confidence", type=float, default=0.8, help="p(occupied) threshold (default 0.8)")
    ap.add_argument("--floor-layers", type=int, default=1)
    ap.add_argument("--curve", default="", help="comma-separated p(occupied) thresholds (with --checkpoint)")
    args = ap.parse_args()
    root = Path(args.data)
    index = json.loads((root / "index.json").read_text())
    frames = [r for r in index["frames"] if r["sequence"] == args.sequence]
    pred = None
    if args.checkpoint:
        from agrnav.perception.predictor import Predictor

        pred = Predictor.from_checkpoint(args.checkpoint, dtype="fp32")
    keys = ("windows", "hidden", "attached", "hit_att", "hit_un", "hit_att_c", "hit_un_c", "pos", "tp", "pos_c",
            "tp_c")
    sums: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(keys, 0))
    nf = args.floor_layers
    curve = [float(t) for t in args.curve.split(",") if t]
    # world -> threshold -> [predicted never-observed, of them truly occupied, never-observed truly occupied]
    pr: dict[str, dict[float, list[int]]] = defaultdict(lambda: {t: [0, 0, 0] for t in curve})
    for r in frames:
        shape = tuple(r["grid"]["shape"])
        fr = read_frame(root / "sequences" / args.sequence / "voxels", r["frame_id"], shape, require_labels=True)
        target = fr.target()  # completion classes, 255 = no ground truth
        scored = target != 255
        scored[..., :nf] = False
        truth = (target > 0) & scored
        hidden = truth & fr.occluded
        att = attached_hidden(truth, fr.input & scored, hidden)
        s = sums[r["world"]]
        s["windows"] += 1
        s["hidden"] += int(hidden.sum())
        s["attached"] += int(att.sum())
        if pred is not None:
            free = fr.free if pred.in_channels == 2 else None
            occ, _, p_occ = pred.predict_and_proba(fr.input, free)
            conf = p_occ >= args.confidence
            unobs = fr.occluded & scored
            for t in curve:
                c = pr[r["world"]][t]
                hit = (p_occ >= t) & unobs
                c[0] += int(hit.sum())
                c[1] += int((hit & truth).sum())
                c[2] += int((unobs & truth).sum())
            for suffix, p in (("", occ), ("_c", conf)):
                s["hit_att" + suffix] += int((p & att).sum())
                s["hit_un" + suffix] += int((p & hidden & ~att).sum())
                s["pos" + suffix] += int((p & unobs).sum())
                s["tp" + suffix] += int((p & unobs & truth).sum())
    f = lambda a, b: float("nan") if b == 0 else 100.0 * a / b  # noqa: E731
    head = f"{'world':<18}{'windows':>8}{'hidden voxels':>14}{'attached %':>11}"
    if pred is not None:
        head += (f"{'recall %':>10}{'on attached %':>15}{'on unseen %':>13}{'precision %':>13}"
                 f"{'@conf recall %':>16}{'on attached %':>15}{'on unseen %':>13}{'precision %':>13}")
    print(head)
    total = dict.fromkeys(keys, 0)
    for world in sorted(sums) + ["all"]:
        s = sums[world] if world != "all" else total
        if world != "all":
            for k in keys:
                total[k] += s[k]
        row = f"{world:<18}{s['windows']:>8}{s['hidden']:>14}{f(s['attached'], s['hidden']):>11.1f}"
        if pred is not None:
            un = s["hidden"] - s["attached"]
            for suffix in ("", "_c"):
                row += (f"{f(s['hit_att' + suffix] + s['hit_un' + suffix], s['hidden']):>{10 if not suffix else 16}.1f}"
                        f"{f(s['hit_att' + suffix], s['attached']):>15.1f}{f(s['hit_un' + suffix], un):>13.1f}"
                        f"{f(s['tp' + suffix], s['pos' + suffix]):>13.1f}")
        print(row)
    if curve and pred is not None:
        print(f"\n{'world':<18}{'threshold':>10}{'precision %':>13}{'recall %':>10}")
        for world in sorted(pr):
            for t in curve:
                npos, tp, ntrue = pr[world][t]
                print(f"{world:<18}{t:>10.2f}{f(tp, npos):>13.1f}{f(tp, ntrue):>10.1f}")


if __name__ == "__main__":
    main()
