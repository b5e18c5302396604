# A few steps in seconds on a CPU, for tests and smoke runs: 16 x 16 x 8 voxels, 2 epochs of 2 steps, 1 thread.
#   agrnav data synth --out data/tiny --frames 8 --grid 16 16 8
#   agrnav ssc train --config tiny
model: sconet
model_kwargs: {}
data_root: data/tiny
train_split: train
train_sequences: null
valid_root: null
valid_split: valid
valid_sequences: null
grid_shape: [16, 16, 8]
voxel_m: 0.2
epochs: 2
batch_size: 2
lr: 0.001
lr_decay: 0.98
weight_decay: 0.0
class_weights: train_split
flip_augment: true
select_best_by: miou
num_workers: 0
seed: 0
device: cpu
num_threads: 1
out_dir: runs/tiny
max_steps_per_epoch: 2
max_valid_frames: null
max_time_s: null
progress: false
resume: false
