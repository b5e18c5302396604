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
    epoch: 57
    global_step: 2280
    select_best_by: miou_above_floor
    value: 0.05644996929782178
    metrics:
      val_iou: 0.6480834445936702
      val_precision: 0.9728245923985621
      val_recall: 0.6600326176685749
      val_miou: 0.07934236578590946
      val_iou_above_floor: 0.5008179175352172
      val_precision_above_floor: 0.9512252282322696
      val_recall_above_floor: 0.5140177949531717
      val_miou_above_floor: 0.05644996929782178
      val_unobserved_precision: 0.9451586723115654
      val_unobserved_recall: 0.4300791991174485
      val_unobserved_iou: 0.419608023133061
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
    out_dir: /work/data/agrnav_runs_loop_b/lmscnet_ss_s1_lr0.003
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
