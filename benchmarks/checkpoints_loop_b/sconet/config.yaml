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
    epoch: 58
    global_step: 2320
    select_best_by: miou_above_floor
    value: 0.05779171708930921
    metrics:
      val_iou: 0.6511404514369293
      val_precision: 0.9726121494591318
      val_recall: 0.6633024382713978
      val_miou: 0.08075411297652854
      val_iou_above_floor: 0.505203018647888
      val_precision_above_floor: 0.9510442027047946
      val_recall_above_floor: 0.5186919922710728
      val_miou_above_floor: 0.05779171708930921
      val_unobserved_precision: 0.9437986958532606
      val_unobserved_recall: 0.43680418506295704
      val_unobserved_iou: 0.42573058926291124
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
    amp: 'off'
    num_workers: 0
    seed: 0
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop_b/sconet
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
