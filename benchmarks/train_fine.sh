#!/usr/bin/env bash
# The fine occupancy head: the loop-trained SCONet's predictions at the map's 0.1 m (issue: prediction that pays,
# item 5, "predictions at the map's resolution"). Stages:
#   data     closed-loop episodes with the windows also on the map's lattice (agrnav data loop --fine-voxel 0.1):
#            zhang and agrnav (the loop-trained SCONet in the loop: the states its policy visits) in the benchmark's
#            two worlds, training-band seeds; -> $DATA
#   train    the head on the frozen SCONet of $BASE (agrnav ssc train-fine), $BUDGET_S of wall time, 2 threads;
#            a folder with a trainer state is resumed
#   eval     held-out test windows (sequence 11): the head at 0.5 against the block rule on never-observed fine voxels
#            -> $RUN/test_metrics.json
#   install  a copy of $BASE with the trained head as sconet/fine/ -> $CKPT (what `agrnav bench --checkpoints` reads)
# Usage: benchmarks/train_fine.sh [stage...]    Environment: DATA, RUN, BASE, CKPT, BUDGET_S, THREADS
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-/work/data/loop_fine}
RUN=${RUN:-/work/data/agrnav_runs_fine/sconet_fine}
BASE=${BASE:-benchmarks/checkpoints_loop/sconet}
CKPT=${CKPT:-benchmarks/checkpoints_fine}
BUDGET_S=${BUDGET_S:-1800}
THREADS=${THREADS:-2}
STAGES=${*:-"data train eval install"}
has() { [[ " $STAGES " == *" $1 "* ]]; }

if has data; then
  [ -e "$DATA/index.json" ] && resume=--resume || resume=
  agrnav data loop --out "$DATA" --worlds square_room,corridor --methods zhang,agrnav \
      --checkpoints "$(dirname "$BASE")" --train-episodes 60 --valid-episodes 4 --test-episodes 4 --fine-voxel 0.1 $resume
fi

if has train; then
  mkdir -p "$(dirname "$RUN")"
  cmd="agrnav ssc train-fine --fine.base $BASE --fine.data-root $DATA --fine.out-dir $RUN --fine.max-time-s $BUDGET_S"
  cmd="$cmd --fine.max-steps 100000 --fine.num-threads $THREADS"
  [ -e "$RUN/last/trainer_state.pt" ] && cmd="$cmd --resume"
  echo "$(date -u +%FT%TZ) $cmd"
  $cmd 2>&1 | tee "$RUN.log"
fi

if has eval; then
  python - "$BASE" "$RUN" "$DATA" <<'PY'
import json, sys
from agrnav.perception.predictor import Predictor
from agrnav.training.train_fine import evaluate_head, load_fine_frames
base, run, data = sys.argv[1:]
pred = Predictor.from_checkpoint(base, dtype="auto", fine=False)
pred.attach_fine_head(f"{run}/best")
frames = load_fine_frames(data, ["11"], pred, floor_layers=2)
m = evaluate_head(pred.fine_head.float(), frames, amp=False)
m["frames"] = len(frames)
json.dump(m, open(f"{run}/test_metrics.json", "w"), indent=1)
for who in ("block", "head"):
    k = m[who]
    print(f"{who:<6} precision {k['precision']:.4f} recall {k['recall']:.4f} IoU {k['iou']:.4f} "
          f"(tp {k['tp']}, fp {k['fp']}, fn {k['fn']}; {len(frames)} frames)")
PY
fi

if has install; then
  mkdir -p "$CKPT"
  rm -rf "$CKPT/sconet"
  cp -r "$BASE" "$CKPT/sconet"
  rm -f "$CKPT/sconet/run.tar.gz"
  cp -r "$RUN/best" "$CKPT/sconet/fine"
  cp "$RUN/train_log.jsonl" "$CKPT/sconet/fine/"
  [ -e "$RUN/test_metrics.json" ] && cp "$RUN/test_metrics.json" "$CKPT/sconet/fine/"
  echo "benchmarks/train_fine.sh $STAGES  (DATA=$DATA RUN=$RUN BASE=$BASE BUDGET_S=$BUDGET_S THREADS=$THREADS)" \
      > "$CKPT/sconet/fine/COMMAND.txt"
  echo "installed: $CKPT/sconet (fine head in $CKPT/sconet/fine)"
fi
