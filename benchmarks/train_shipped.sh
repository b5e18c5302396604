#!/usr/bin/env bash
# Reproduces the shipped checkpoints in src/agrnav/checkpoints/ (results: README, "Scene completion, synthetic domain"):
#   1. synthetic data in the robot's domain at the simulator window (64 x 64 x 16, 0.2 m), outside the repo:
#      training (sequence 00, seeds TRAIN_SEED_BASE + i) and validation (08, VALID_SEED_BASE + i) frames via
#      `agrnav data synth`, and held-out test frames (sequence 11, seeds TEST_SEED_BASE + i);
#   2. every model trained one after another under the SAME wall-time budget (max_time_s), synthetic preset;
#   3. best checkpoints copied into src/agrnav/checkpoints/<name>/ with their logs and COMMAND.txt;
#   4. each evaluated on the held-out test frames -> $DATA/test_metrics.md (markdown table) and .json.
# Usage: benchmarks/train_shipped.sh [stage...]   stages: data train ship eval (default: all)
# Environment: DATA (default /work/data/agrnav_synth), RUNS (default /work/data/agrnav_runs),
#   TRAIN_FRAMES (1300, 10 % of them validation), TEST_FRAMES (100), BUDGET_S (per model, 1080),
#   MODELS (default "sconet opnet lmscnet_ss"; the ablations sconet_no_dsc sconet_no_cca sconet_no_mvit were
#   trained the same way in a later session), THREADS (1: on a shared 2-core machine two OpenMP threads ran a
#   step 3-8x slower than one), CKPT_ROOT (where `ship` copies to; default src/agrnav/checkpoints, the packaged
#   defaults; the ablations went to benchmarks/checkpoints, in the repository but not in the package).
#   `eval` looks for each model in CKPT_ROOT, then in src/agrnav/checkpoints.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-/work/data/agrnav_synth}
RUNS=${RUNS:-/work/data/agrnav_runs}
TRAIN_FRAMES=${TRAIN_FRAMES:-1300}
TEST_FRAMES=${TEST_FRAMES:-100}
BUDGET_S=${BUDGET_S:-1080}
THREADS=${THREADS:-1}
MODELS=${MODELS:-"sconet opnet lmscnet_ss"}
CKPT_ROOT=${CKPT_ROOT:-src/agrnav/checkpoints}
STAGES=${*:-"data train ship eval"}

has() { [[ " $STAGES " == *" $1 "* ]]; }

if has data; then
  [ -e "$DATA/train/index.json" ] || agrnav data synth --out "$DATA/train" --frames "$TRAIN_FRAMES" --grid 64 64 16 \
      --voxel-m 0.2 --seed 0
  [ -e "$DATA/test/sequences/11" ] || python - "$DATA/test" "$TEST_FRAMES" <<'PY'
import sys
from agrnav.datasets.labels import learning_to_raw
from agrnav.datasets.semantic_kitti import write_frame
from agrnav.datasets.synthetic import SynthConfig, generate_frame
from agrnav.world.generators import TEST_SEED_BASE
out, n = sys.argv[1], int(sys.argv[2])
cfg = SynthConfig(grid_shape=(64, 64, 16), voxel_m=0.2)
for i in range(n):
    fr = generate_frame(TEST_SEED_BASE + i, cfg)
    write_frame(f"{out}/sequences/11/voxels", i, fr["input"], label=learning_to_raw(fr["target"]),
                invalid=fr["invalid"], occluded=fr["occluded"])
PY
fi

command_for() {  # the exact training command of model $1
  echo "agrnav ssc train --config synthetic --override model=$1 data_root=$DATA/train out_dir=$RUNS/$1" \
       "max_time_s=$BUDGET_S num_threads=$THREADS device=cpu progress=false max_valid_frames=64 batch_size=4" \
       "max_steps_per_epoch=40"
}

if has train; then
  for m in $MODELS; do
    cmd=$(command_for "$m")
    # A folder with a trainer state is continued (--resume): the budget counts over all its runs, so an
    # interrupted or shorter-budget run is topped up to BUDGET_S and a finished one does nothing.
    [ -e "$RUNS/$m/last/trainer_state.pt" ] && cmd="$cmd --resume"
    echo "$(date -u +%FT%TZ) $cmd"
    $cmd
  done
fi

if has ship; then
  for m in $MODELS; do
    dst=$CKPT_ROOT/$m
    mkdir -p "$dst"
    cp "$RUNS/$m/best/model.safetensors" "$RUNS/$m/best/config.yaml" "$RUNS/$m/best/train_state.json" "$dst/"
    cp "$RUNS/$m/train_log.jsonl" "$dst/train_log.jsonl"
    cp "$RUNS/$m/config.yaml" "$dst/train_config.yaml"
    { echo "# Reproduce: benchmarks/train_shipped.sh (data, then this command, then copy best/ here)";
      command_for "$m"; } > "$dst/COMMAND.txt"
  done
fi

if has eval; then
  python - "$DATA/test" "$CKPT_ROOT" $MODELS <<'PY'
import json, os, sys
from agrnav.training.evaluate_checkpoint import evaluate_checkpoint
root, ckpt_root, models = sys.argv[1], sys.argv[2], sys.argv[3:]
rows, results = [], {}
for m in models:
    d = next(p for p in (f"{ckpt_root}/{m}", f"src/agrnav/checkpoints/{m}") if os.path.isdir(p))
    r = evaluate_checkpoint(d, root, sequences=["11"], batch_size=4)
    results[m] = r["metrics"]
    k = r["metrics"]
    miou = "n/a (occupancy only)" if r["num_classes"] == 2 else f"{100 * k['miou']:.2f}"
    steps = json.load(open(f"{d}/train_state.json"))
    rows.append(f"| {m} | {100 * k['iou']:.2f} | {100 * k['precision']:.2f} | {100 * k['recall']:.2f} | {miou} "
                f"| {steps['epoch']} | {steps['global_step']} | {r['frames']} |")
table = "\n".join(["| model | IoU % | precision % | recall % | mIoU % | best epoch | steps at best | test frames |",
                   "|---|---|---|---|---|---|---|---|", *rows])
open(f"{root}/../test_metrics.md", "w").write(table + "\n")
json.dump(results, open(f"{root}/../test_metrics.json", "w"), indent=1)
print(table)
PY
fi
