# The robot's domain: synthetic frames (agrnav data synth) at the simulator's perception window,
# 64 x 64 x 16 voxels of 0.2 m centred on the robot (docs/CONTRACTS.md "Simulator perception
# window"); `agrnav data synth --out data/synthetic --frames 1300` writes training (sequence 00)
# and validation (08) frames. Class weights are counted on the training split, whose class mix is not SemanticKITTI's.
# An "epoch" is capped at 100 steps so that validation, the lr decay and checkpointing happen
# regularly within a CPU time budget (max_time_s). The shipped checkpoints were trained with it;
# see src/agrnav/checkpoints/*/COMMAND.txt and benchmarks/train_shipped.sh.
model: sconet
model_kwargs: {}
data_root: data/synthetic
train_split: train
train_sequences: null
valid_root: null
valid_split: valid
valid_sequences: null
grid_shape: [64, 64, 16]
voxel_m: 0.2
epochs: 80
batch_size: 8
lr: 0.001
lr_decay: 0.98
weight_decay: 0.0
class_weights: train_split
flip_augment: true
select_best_by: miou
num_workers: 0
seed: 0
device: auto
num_threads: null
out_dir: runs/sconet_synthetic
max_steps_per_epoch: 100
max_valid_frames: null
max_time_s: null
progress: true
resume: false
