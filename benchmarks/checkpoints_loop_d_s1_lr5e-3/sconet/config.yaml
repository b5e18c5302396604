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
    epoch: 55
    global_step: 2200
    select_best_by: miou_above_floor
    value: 0.05870082374506024
    metrics:
      val_iou: 0.6537613105910519
      val_precision: 0.9672022117819925
      val_recall: 0.6685831435566817
      val_miou: 0.08739984408927158
      val_iou_above_floor: 0.5099346323020749
      val_precision_above_floor: 0.9420335415442231
      val_recall_above_floor: 0.5264536826627456
      val_miou_above_floor: 0.05870082374506024
      val_unobserved_precision: 0.9458348579706367
      val_unobserved_recall: 0.44080613360494125
      val_unobserved_iou: 0.42995256041597363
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
    lr: 0.005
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
    out_dir: data/runs_loop_d/sconet_s1_lr0.005
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
