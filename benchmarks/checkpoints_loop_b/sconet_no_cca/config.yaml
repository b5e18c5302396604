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
    epoch: 58
    global_step: 2320
    select_best_by: miou_above_floor
    value: 0.05393480040345074
    metrics:
      val_iou: 0.6470812717128118
      val_precision: 0.970542084850638
      val_recall: 0.6600446982865656
      val_miou: 0.07852608974899729
      val_iou_above_floor: 0.4997239238626782
      val_precision_above_floor: 0.947227732224497
      val_recall_above_floor: 0.5140350641550852
      val_miou_above_floor: 0.05393480040345074
      val_unobserved_precision: 0.9434106970974433
      val_unobserved_recall: 0.43112123086766196
      val_unobserved_iou: 0.42025336772714245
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
    seed: 0
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop_b/sconet_no_cca_s0
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
