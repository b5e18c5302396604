format: agrnav-checkpoint
format_version: 1
model_name: sconet_no_cca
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
    value: 0.05250552329875565
    metrics:
      val_iou: 0.6450936132046775
      val_precision: 0.9592777310769386
      val_recall: 0.6632568003812106
      val_miou: 0.07942818273530845
      val_iou_above_floor: 0.4985603216910917
      val_precision_above_floor: 0.9279826136515795
      val_recall_above_floor: 0.5186267530638442
      val_miou_above_floor: 0.05250552329875565
      val_unobserved_precision: 0.927691794005578
      val_unobserved_recall: 0.4444041954127081
      val_unobserved_iou: 0.4295259595732249
  train_config:
    model: sconet_no_cca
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
    seed: 1
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop_b/sconet_no_cca_s1
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
