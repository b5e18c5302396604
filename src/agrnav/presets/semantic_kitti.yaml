# The paper's SemanticKITTI recipe (AGRNav section IV-A; LMSCNet section 4): 256 x 256 x 32 voxels
# of 0.2 m, batch 12, 80 epochs, Adam 1e-3 x 0.98 per epoch, x-y flips, class weights from the
# SemanticKITTI voxel counts, best checkpoint by validation mIoU. Bring the dataset yourself:
#   agrnav ssc train --config semantic_kitti --override data_root=/path/to/semantic_kitti out_dir=runs/sk
model: sconet
model_kwargs: {}
data_root: data/semantic_kitti
train_split: train
train_sequences: null
valid_root: null
valid_split: valid
valid_sequences: null
grid_shape: [256, 256, 32]
voxel_m: 0.2
epochs: 80
batch_size: 12
lr: 0.001
lr_decay: 0.98
weight_decay: 0.0
class_weights: semantic_kitti
flip_augment: true
select_best_by: miou
num_workers: 4
seed: 0
device: auto
num_threads: null
out_dir: runs/sconet_semantic_kitti
max_steps_per_epoch: null
max_valid_frames: null
max_time_s: null
progress: true
resume: false
