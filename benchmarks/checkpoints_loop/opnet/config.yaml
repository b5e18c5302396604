format: agrnav-checkpoint
format_version: 1
model_name: opnet
model_kwargs:
  in_channels: 2
  grid_z: 16
num_classes: 2
grid_shape:
- 64
- 64
- 16
voxel_m: 0.2
extra:
  train:
    epoch: 212
    global_step: 8480
    select_best_by: miou_above_floor
    value: 0.551612430127409
    metrics:
      val_iou: 0.6831626020419541
      val_precision: 0.9648130513881735
      val_recall: 0.7006185794466956
      val_miou: 0.6831626020419541
      val_iou_above_floor: 0.551612430127409
      val_precision_above_floor: 0.9399191456517063
      val_recall_above_floor: 0.57177302344198
      val_miou_above_floor: 0.551612430127409
      val_unobserved_precision: 0.9215013428628505
      val_unobserved_recall: 0.48819045782407156
      val_unobserved_iou: 0.4686987739619319
  train_config:
    model: opnet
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
    out_dir: /work/data/agrnav_runs_loop/opnet
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    tensorboard: false
    resume: false
