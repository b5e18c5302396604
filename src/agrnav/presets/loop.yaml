# The simulator's loop data: the robot's 64 x 64 x 16 window at 0.2 m as its map saw it, written in the
# SemanticKITTI layout plus our `.free` file (the voxels observed free); `.occluded` = never observed,
# `.invalid` = no ground truth. The synthetic recipe with our extensions: 2 input channels (occupied,
# observed free), the loss of never-observed voxels x4 (that is where completion has to predict), the
# floor slab (layer 0) left out of the headline metrics, best checkpoint by mIoU above the floor, and
# bf16 autocast where the CPU has native bf16 (amp: auto): 1.8-1.9x the fp32 training steps/s on an AMX /
# AVX-512-BF16 CPU (benchmarks/bench_train_amp.py); elsewhere fp32 (emulated bf16 was 25x slower than fp32 on
# an AVX2 CPU).
#   agrnav ssc train --config loop --override data_root=data/loop out_dir=runs/sconet_loop
model: sconet
model_kwargs: {}
data_root: data/loop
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
select_best_by: miou_above_floor
in_channels: 2
unobserved_weight: 4.0
floor_layers: 1
amp: auto
num_workers: 0
seed: 0
device: auto
num_threads: null
out_dir: runs/sconet_loop
max_steps_per_epoch: 100
max_valid_frames: null
max_time_s: null
progress: true
resume: false
