format: agrnav-checkpoint
format_version: 1
model_name: sconet
model_kwargs:
  in_channels: 2
  grid_z: 16
num_classes: 20
grid_shape:
- 64
- 64
- 16
voxel_m: 0.2
extra:
  train:
    epoch: 51
    global_step: 2040
    select_best_by: miou_above_floor
    value: 0.056746928589453155
    metrics:
      val_iou: 0.6729208157180625
      val_precision: 0.9549721778414413
      val_recall: 0.6949714533149437
      val_miou: 0.07769336408033999
      val_iou_above_floor: 0.5389254435970076
      val_precision_above_floor: 0.9233666299944991
      val_recall_above_floor: 0.5641587259151756
      val_miou_above_floor: 0.056746928589453155
      val_unobserved_precision: 0.9235296738549278
      val_unobserved_recall: 0.48421512469981404
      val_unobserved_iou: 0.4655493440483704
  train_config:
    model: sconet
    model_kwargs: {}
    data_root: data/loop_v1d
    train_split: train
    train_sequences: null
    valid_root: null
    valid_split: valid
    valid_sequences: null
    grid_shape:
    - 64
    - 64
    - 16
    voxel_m: 0.2
    epochs: 60
    batch_size: 4
    lr: 0.003
    lr_decay: 0.98
    weight_decay: 0.0
    class_weights: train_split
    flip_augment: true
    select_best_by: miou_above_floor
    in_channels: 2
    unobserved_weight: 4.0
    floor_layers: 1
    amp: 'off'
    num_workers: 0
    seed: 1
    device: cpu
    num_threads: 1
    out_dir: data/runs_loop_d/sconet_s1_lr0.003
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
