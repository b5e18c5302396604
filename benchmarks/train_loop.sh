#!/usr/bin/env bash
# Loop-trained networks (issue: SCONet trained on what the robot actually sees). Stages:
#   data   closed-loop episodes on training-band seeds -> $DATA (agrnav data loop; ~17 min here, 7,412 frames)
#   train  each of $MODELS under the same wall-time budget $BUDGET_S (3 x the shipped checkpoints' 1080 s),
#          preset `loop` (2 input channels, never-observed voxels x4 in the loss, bf16 autocast where native), 1 thread each;
#          a folder with a trainer state is resumed (the budget counts over all its runs)
#   eval   held-out test episodes (sequence 11) with the floor layer left out of the headline -> $RUNS/test_metrics.md
# Usage: benchmarks/train_loop.sh [stage...]    Environment: DATA, RUNS, BUDGET_S, MODELS, THREADS, PARALLEL
#   PARALLEL=1 trains the models at the same time (one core each; the shipped ones were trained one after another).
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-/work/data/loop_v1}
RUNS=${RUNS:-/work/data/agrnav_runs_loop}
BUDGET_S=${BUDGET_S:-3240}
THREADS=${THREADS:-1}
MODELS=${MODELS:-"sconet lmscnet_ss"}
PARALLEL=${PARALLEL:-1}
STAGES=${*:-"data train eval"}
has() { [[ " $STAGES " == *" $1 "* ]]; }

if has data; then
  [ -e "$DATA/index.json" ] && resume=--resume || resume=
  agrnav data loop --out "$DATA" --worlds square_room,corridor,square_room_wall,corridor_wall \
      --methods zhang,fan,agrnav --train-episodes 40 --valid-episodes 3 --test-episodes 4 $resume
fi

command_for() {  # the exact training command of model $1
  echo "agrnav ssc train --config loop --override model=$1 data_root=$DATA out_dir=$RUNS/$1 max_time_s=$BUDGET_S" \
       "num_threads=$THREADS device=cpu progress=false max_valid_frames=96 batch_size=4 max_steps_per_epoch=40 epochs=400"
}

if has train; then
  mkdir -p "$RUNS"
  for m in $MODELS; do
    cmd=$(command_for "$m")
    [ -e "$RUNS/$m/last/trainer_state.pt" ] && cmd="$cmd --resume"
    echo "$(date -u +%FT%TZ) $cmd"
    if [ "$PARALLEL" = 1 ]; then $cmd > "$RUNS/$m.log" 2>&1 & else $cmd > "$RUNS/$m.log" 2>&1; fi
  done
  wait
fi

if has eval; then
  python - "$DATA" "$RUNS" $MODELS <<'PY'
import json, sys
from agrnav.training.evaluate_checkpoint import evaluate_checkpoint
data, runs, models = sys.argv[1], sys.argv[2], sys.argv[3:]
rows, results = [], {}
for m in models:
    r = evaluate_checkpoint(f"{runs}/{m}/best", data, sequences=["11"], batch_size=4, floor_layers=1)
    k = results[m] = r["metrics"]
    st = json.load(open(f"{runs}/{m}/best/train_state.json"))
    f = lambda v: "n/a" if v is None else f"{100 * v:.2f}"
    rows.append(f"| {m} | {f(k['iou_above_floor'])} | {f(k['miou_above_floor'])} | {f(k['iou'])} | {f(k['miou'])} "
                f"| {f(k['unobserved_precision'])} | {f(k['unobserved_recall'])} | {st['epoch']} | {st['global_step']} "
                f"| {r['frames']} |")
table = "\n".join(["| model | IoU above floor % | mIoU above floor % | IoU all % | mIoU all % | never-observed "
                   "precision % | never-observed recall % | best epoch | steps at best | test frames |",
                   "|---|---|---|---|---|---|---|---|---|---|", *rows])
open(f"{runs}/test_metrics.md", "w").write(table + "\n")
json.dump(results, open(f"{runs}/test_metrics.json", "w"), indent=1)
print(table)
PY
fi
