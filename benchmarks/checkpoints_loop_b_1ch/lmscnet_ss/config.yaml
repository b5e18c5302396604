format: agrnav-checkpoint
format_version: 1
model_name: lmscnet_ss
model_kwargs:
  grid_z: 16
num_classes: 20
grid_shape:
- 64
- 64
- 16
voxel_m: 0.2
extra:
  train:
    epoch: 52
    global_step: 2080
    select_best_by: miou_above_floor
    value: 0.05993765651386586
    metrics:
      val_iou: 0.664073712501021
      val_precision: 0.9511159802428789
      val_recall: 0.6875401848334552
      val_miou: 0.08525261361796954
      val_iou_above_floor: 0.5267358923075518
      val_precision_above_floor: 0.9163473209916557
      val_recall_above_floor: 0.5533436053104714
      val_miou_above_floor: 0.05993765651386586
      val_unobserved_precision: 0.9180817904262941
      val_unobserved_recall: 0.4731976731877939
      val_unobserved_iou: 0.45402759314888247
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
    in_channels: 1
    unobserved_weight: 4.0
    floor_layers: 1
    amp: 'off'
    num_workers: 0
    seed: 0
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop_b/lmscnet_ss_1ch
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
