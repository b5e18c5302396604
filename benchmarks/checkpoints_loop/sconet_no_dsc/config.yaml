format: agrnav-checkpoint
format_version: 1
model_name: sconet_no_dsc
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
    epoch: 90
    global_step: 3600
    select_best_by: miou_above_floor
    value: 0.06254436084645873
    metrics:
      val_iou: 0.6898776184792161
      val_precision: 0.965038275510279
      val_recall: 0.707561790678527
      val_miou: 0.0923406234904464
      val_iou_above_floor: 0.5611300861300861
      val_precision_above_floor: 0.9407056568309548
      val_recall_above_floor: 0.5817044024431077
      val_miou_above_floor: 0.06254436084645873
      val_unobserved_precision: 0.9418524668451284
      val_unobserved_recall: 0.505577283534843
      val_unobserved_iou: 0.4902743346887764
  train_config:
    model: sconet_no_dsc
    model_kwargs: {}
    data_root: /work/data/loop_v1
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
    epochs: 400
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
    amp: bf16
    num_workers: 0
    seed: 0
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop/sconet_no_dsc
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
