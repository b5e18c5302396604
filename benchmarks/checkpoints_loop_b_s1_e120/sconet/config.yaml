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
    epoch: 94
    global_step: 3760
    select_best_by: miou_above_floor
    value: 0.056873145800879425
    metrics:
      val_iou: 0.6664529336482535
      val_precision: 0.9554777789794404
      val_recall: 0.6878126698836905
      val_miou: 0.08475106583038226
      val_iou_above_floor: 0.5294714477575793
      val_precision_above_floor: 0.9235833295994982
      val_recall_above_floor: 0.5537292841532047
      val_miou_above_floor: 0.056873145800879425
      val_unobserved_precision: 0.9085096775058905
      val_unobserved_recall: 0.47797031973674
      val_unobserved_iou: 0.4560205029690705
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
    epochs: 120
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
    out_dir: /work/data/agrnav_runs_loop_b/sconet_s1_e120
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 100000.0
    progress: false
    tensorboard: false
    resume: true
    init_from: null
