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
    epoch: 55
    global_step: 2200
    select_best_by: miou_above_floor
    value: 0.053831093807741946
    metrics:
      val_iou: 0.6550705739948985
      val_precision: 0.9587082549276768
      val_recall: 0.6740893393634196
      val_miou: 0.08504474272315055
      val_iou_above_floor: 0.513063950098461
      val_precision_above_floor: 0.9279579235008921
      val_recall_above_floor: 0.5343479672312716
      val_miou_above_floor: 0.053831093807741946
      val_unobserved_precision: 0.9212711832703603
      val_unobserved_recall: 0.4602352897203248
      val_unobserved_iou: 0.4428191250247244
  train_config:
    model: lmscnet_ss
    model_kwargs: {}
    data_root: data/loop_v1d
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
    lr: 0.0003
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
    out_dir: data/runs_loop_d/lmscnet_ss_s1_lr0.0003
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
