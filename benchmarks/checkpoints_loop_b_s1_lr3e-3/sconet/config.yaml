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
    epoch: 57
    global_step: 2280
    select_best_by: miou_above_floor
    value: 0.05701537656232509
    metrics:
      val_iou: 0.6561778454494804
      val_precision: 0.9722370757791612
      val_recall: 0.6687078436768032
      val_miou: 0.07884423513140681
      val_iou_above_floor: 0.5124312410695108
      val_precision_above_floor: 0.9507024194833907
      val_recall_above_floor: 0.5264190007272253
      val_miou_above_floor: 0.05701537656232509
      val_unobserved_precision: 0.9505449707131388
      val_unobserved_recall: 0.44699633759946933
      val_unobserved_iou: 0.4368370963960112
  train_config:
    model: sconet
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
    out_dir: /work/data/agrnav_runs_loop_b/sconet_s1_lr0.003
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
