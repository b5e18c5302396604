#!/usr/bin/env bash
# DAgger round 2 (issue: SCONet trained on what the robot actually sees, item 1): the loop-trained SCONet fine-tuned
# on the windows of round 1 plus the windows its own policy visits (the loop data of benchmarks/train_fine.sh, which
# ran the loop-trained SCONet in the loop), then a fine head trained on the new network. Stages:
#   root     $ROOT/sequences: 00/08/11 of round 1 ($V1) and r2_00/r2_08/r2_11 of round 2 ($V2), as symbolic links
#   train    fine-tune from $INIT (init_from), preset `loop`, $BUDGET_S of wall time, validation on r2_08 (the new
#            policy's windows), lr 2e-4 (round 1's best checkpoint was at lr 1.6e-4)
#   eval     both rounds on the held-out windows of both policies (11, r2_11), floor layer left out -> $RUN/test_metrics.md
#   fine     the fine head on the new network (agrnav ssc train-fine, $FINE_BUDGET_S) and the install into $CKPT
# Usage: benchmarks/train_round2.sh [stage...]
set -euo pipefail
cd "$(dirname "$0")/.."
V1=${V1:-/work/data/loop_v1}
V2=${V2:-/work/data/loop_fine}
ROOT=${ROOT:-/work/data/loop_r2}
RUN=${RUN:-/work/data/agrnav_runs_r2/sconet}
INIT=${INIT:-benchmarks/checkpoints_loop/sconet}
CKPT=${CKPT:-benchmarks/checkpoints_r2}
BUDGET_S=${BUDGET_S:-1800}
FINE_BUDGET_S=${FINE_BUDGET_S:-900}
THREADS=${THREADS:-2}
STAGES=${*:-"root train eval fine"}
has() { [[ " $STAGES " == *" $1 "* ]]; }

if has root; then
  mkdir -p "$ROOT/sequences"
  for s in 00 08 11; do ln -sfn "$V1/sequences/$s" "$ROOT/sequences/$s"; ln -sfn "$V2/sequences/$s" "$ROOT/sequences/r2_$s"; done
fi

if has train; then
  mkdir -p "$(dirname "$RUN")"
  cmd="agrnav ssc train --config loop --override model=sconet data_root=$ROOT out_dir=$RUN max_time_s=$BUDGET_S"
  cmd="$cmd num_threads=$THREADS device=cpu progress=false batch_size=4 max_steps_per_epoch=40 epochs=400 lr=0.0002"
  cmd="$cmd train_sequences=[00,r2_00] valid_sequences=[r2_08] init_from=$INIT"
  [ -e "$RUN/last/trainer_state.pt" ] && cmd="$cmd --resume"
  echo "$(date -u +%FT%TZ) $cmd"
  $cmd > "$RUN.log" 2>&1
fi

if has eval; then
  python - "$ROOT" "$INIT" "$RUN" <<'PY'
import json, sys
from agrnav.training.evaluate_checkpoint import evaluate_checkpoint
root, init, run = sys.argv[1:]
rows, out = [], {}
for name, ck in (("round 1 (loop-trained)", init), ("round 2 (DAgger fine-tune)", f"{run}/best")):
    for seq in ("11", "r2_11"):
        k = evaluate_checkpoint(ck, root, sequences=[seq], batch_size=4, floor_layers=1)["metrics"]
        out[f"{name} {seq}"] = k
        f = lambda v: "n/a" if v is None else f"{100 * v:.2f}"
        rows.append(f"| {name} | {seq} | {f(k['iou_above_floor'])} | {f(k['miou_above_floor'])} "
                    f"| {f(k['unobserved_precision'])} | {f(k['unobserved_recall'])} |")
table = "\n".join(["| network | test windows | IoU above floor % | mIoU above floor % | never-observed precision % "
                   "| never-observed recall % |", "|---|---|---|---|---|---|", *rows])
open(f"{run}/test_metrics.md", "w").write(table + "\n")
json.dump(out, open(f"{run}/test_metrics.json", "w"), indent=1)
print(table)
PY
fi

if has fine; then
  mkdir -p "$CKPT"
  rm -rf "$CKPT/sconet"
  cp -r "$RUN/best" "$CKPT/sconet"
  cp "$RUN/train_log.jsonl" "$CKPT/sconet/"
  [ -e "$RUN/test_metrics.md" ] && cp "$RUN/test_metrics.md" "$RUN/test_metrics.json" "$CKPT/sconet/"
  echo "benchmarks/train_round2.sh (ROOT=$ROOT INIT=$INIT BUDGET_S=$BUDGET_S THREADS=$THREADS)" > "$CKPT/sconet/COMMAND.txt"
  tar -czf "$CKPT/sconet/run.tar.gz" -C "$(dirname "$RUN")" "$(basename "$RUN")"
  BASE="$CKPT/sconet" RUN="$RUN-fine" CKPT="$CKPT-fine" BUDGET_S=$FINE_BUDGET_S DATA=$V2 \
      bash benchmarks/train_fine.sh train eval
  cp -r "$RUN-fine/best" "$CKPT/sconet/fine"
  cp "$RUN-fine/train_log.jsonl" "$RUN-fine/test_metrics.json" "$CKPT/sconet/fine/"
  tar -czf "$CKPT/sconet/fine/run.tar.gz" -C "$(dirname "$RUN")" "$(basename "$RUN")-fine"
  echo "installed: $CKPT/sconet (with fine/)"
fi
