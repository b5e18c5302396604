format: agrnav-checkpoint
format_version: 1
model_name: lmscnet_ss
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
    epoch: 58
    global_step: 2320
    select_best_by: miou_above_floor
    value: 0.05859910311680405
    metrics:
      val_iou: 0.6791798202572521
      val_precision: 0.9696096174945377
      val_recall: 0.6939523084047544
      val_miou: 0.08284683346502708
      val_iou_above_floor: 0.5455437013713262
      val_precision_above_floor: 0.9476207254354972
      val_recall_above_floor: 0.5625058763256511
      val_miou_above_floor: 0.05859910311680405
      val_unobserved_precision: 0.9445327117694994
      val_unobserved_recall: 0.4880307481693878
      val_unobserved_iou: 0.4744337605616089
  train_config:
    model: lmscnet_ss
    model_kwargs: {}
    data_root: /work/data/loop_v1b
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
    lr: 0.001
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
    seed: 0
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop_b/lmscnet_ss
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: true
    init_from: null
