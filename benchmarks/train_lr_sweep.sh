#!/usr/bin/env bash
# One point of the learning-rate sweep (README, "A learning-rate sweep over both models"): model $1 at Adam rate
# $2, training seed ${3:-1}, on the loop data's second draw, step-matched with the 1e-3 rows (60 epochs of 40 steps,
# batch 4, 2,400 steps), one thread; then its best checkpoint on the held-out test episodes (sequence 11, floor
# layer left out of the headline) -> $RUNS/<run>/test_metrics.json. A run folder with a trainer state is resumed.
# Usage: benchmarks/train_lr_sweep.sh MODEL LR [SEED]      Environment: DATA, RUNS, THREADS
#   Two points side by side (one core each), as the README's rows were made:
#   benchmarks/train_lr_sweep.sh sconet 0.005 & benchmarks/train_lr_sweep.sh lmscnet_ss 0.0003 & wait
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: $0 MODEL LR [SEED]" >&2; exit 2; }
model=$1 lr=$2 seed=${3:-1}
DATA=${DATA:-/work/data/loop_v1b}
RUNS=${RUNS:-/work/data/agrnav_runs_loop_b}
THREADS=${THREADS:-1}
run="$RUNS/${model}_s${seed}_lr${lr}"
[ -e "$DATA/index.json" ] || { echo "$0: no loop data at DATA=$DATA (python benchmarks/checkpoints_loop_b/gen_loop_data_ball.py $DATA)" >&2; exit 2; }
mkdir -p "$RUNS"
cmd="agrnav ssc train --config loop --override model=$model seed=$seed lr=$lr data_root=$DATA out_dir=$run
     max_time_s=14400 num_threads=$THREADS device=cpu progress=false max_valid_frames=96 batch_size=4
     max_steps_per_epoch=40 epochs=60"
[ -e "$run/last/trainer_state.pt" ] && cmd="$cmd --resume"
echo "$(date -u +%FT%TZ) $cmd" | tr -s ' \n' ' '; echo
$cmd
agrnav ssc evaluate --checkpoint "$run/best" --data "$DATA" --sequences 11 --floor-layers 1 \
    --json "$run/test_metrics.json"
