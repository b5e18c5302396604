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
    epoch: 62
    global_step: 2480
    select_best_by: miou_above_floor
    value: 0.05984726892861867
    metrics:
      val_iou: 0.7018487270945233
      val_precision: 0.9551374476365145
      val_recall: 0.7257743491033322
      val_miou: 0.08420275327714523
      val_iou_above_floor: 0.5898339267484999
      val_precision_above_floor: 0.9286022277033669
      val_recall_above_floor: 0.6178540868970318
      val_miou_above_floor: 0.05984726892861867
      val_unobserved_precision: 0.9106000693262329
      val_unobserved_recall: 0.5297969774626358
      val_unobserved_iou: 0.5036026652763143
  train_config:
    model: sconet
    model_kwargs: {}
    data_root: /work/data/loop_r2
    train_split: train
    train_sequences:
    - '00'
    - r2_00
    valid_root: null
    valid_split: valid
    valid_sequences:
    - r2_08
    grid_shape:
    - 64
    - 64
    - 16
    voxel_m: 0.2
    epochs: 400
    batch_size: 4
    lr: 0.0002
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
    num_threads: 2
    out_dir: /work/data/agrnav_runs_r2/sconet
    max_steps_per_epoch: 40
    max_valid_frames: null
    max_time_s: 1800.0
    progress: false
    tensorboard: false
    resume: false
    init_from: /work/main/benchmarks/checkpoints_loop/sconet
