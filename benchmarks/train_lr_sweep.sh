#!/usr/bin/env bash
# One point of the learning-rate sweep (README, "A learning-rate sweep over both models"): model $1 at Adam rate
# $2, training seed ${3:-1}, on the loop data (DATA; the README's rows: draws b and d), step-matched with the 1e-3
# rows (60 epochs of 40 steps, batch 4, 2,400 steps), THREADS threads (1); then its best checkpoint on the held-out
# test episodes (sequence 11, floor layer left out of the headline) -> $RUNS/<run>/test_metrics.json. A run folder
# with a trainer state is resumed (a finished one is only evaluated again). With PACK=DIR the run is also copied as
# the repository ships it: DIR/<model>/ gets the best weights and config, the log, the run's settings
# (train_config.yaml), the run folder (run.tar.gz) and COMMAND.txt.
# Usage: benchmarks/train_lr_sweep.sh MODEL LR [SEED]      Environment: DATA, RUNS, THREADS, PACK
#   Two points side by side (one core each), as the README's rows were made:
#   benchmarks/train_lr_sweep.sh sconet 0.005 & benchmarks/train_lr_sweep.sh lmscnet_ss 0.0003 & wait
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: $0 MODEL LR [SEED]" >&2; exit 2; }
model=$1 lr=$2 seed=${3:-1}
DATA=${DATA:-data/loop_v1b}
RUNS=${RUNS:-runs/loop_b}
THREADS=${THREADS:-1}
PACK=${PACK:-}
run="$RUNS/${model}_s${seed}_lr${lr}"
[ -e "$DATA/index.json" ] || { echo "$0: no loop data at DATA=$DATA (python benchmarks/checkpoints_loop_b/gen_loop_data_ball.py $DATA)" >&2; exit 2; }
mkdir -p "$RUNS"
cmd="agrnav ssc train --config loop --override model=$model seed=$seed lr=$lr data_root=$DATA out_dir=$run
     max_time_s=14400 num_threads=$THREADS device=cpu progress=false max_valid_frames=96 batch_size=4
     max_steps_per_epoch=40 epochs=60"
eval_cmd="agrnav ssc evaluate --checkpoint $run/best --data $DATA --sequences 11 --floor-layers 1 --json $run/test_metrics.json"
[ -e "$run/last/trainer_state.pt" ] && cmd="$cmd --resume"
echo "$(date -u +%FT%TZ) $cmd" | tr -s ' \n' ' '; echo
$cmd
$eval_cmd
[ -n "$PACK" ] || exit 0
dest="$PACK/$model"
mkdir -p "$dest"
cp "$run/best/model.safetensors" "$run/best/config.yaml" "$run/best/train_state.json" "$dest/"
cp "$run/train_log.jsonl" "$dest/"
cp "$run/config.yaml" "$dest/train_config.yaml"
tar -czf "$dest/run.tar.gz" -C "$(dirname "$run")" "$(basename "$run")"
{
    echo "# $model on the loop data $DATA, training seed $seed, step-matched (60 epochs of 40 steps, 2,400 steps), at"
    echo "# learning rate $lr (the loop preset's is 1e-3): one point of the lr sweep (README, \"A learning-rate sweep"
    echo "# over both models\"), made by benchmarks/train_lr_sweep.sh (two points side by side, one core each)."
    echo "# Reproduce (the run folder is in run.tar.gz):"
    echo "$cmd" | tr -s ' \n' ' ' | sed 's/ --resume//; s/ $//'; echo
    echo "$eval_cmd"
} > "$dest/COMMAND.txt"
echo "packed $run -> $dest"
