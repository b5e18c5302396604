format: agrnav-checkpoint
format_version: 1
model_name: sconet_no_dsc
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
    epoch: 14
    global_step: 560
    select_best_by: miou
    value: 0.045485178619109785
    metrics:
      val_iou: 0.5121597166442472
      val_precision: 0.8364363383487167
      val_recall: 0.5691624365482234
      val_miou: 0.045485178619109785
  train_config:
    model: sconet_no_dsc
    model_kwargs: {}
    data_root: /work/data/agrnav_synth/train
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
    epochs: 80
    batch_size: 4
    lr: 0.001
    lr_decay: 0.98
    weight_decay: 0.0
    class_weights: train_split
    flip_augment: true
    select_best_by: miou
    num_workers: 0
    seed: 0
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs/sconet_no_dsc
    max_steps_per_epoch: 40
    max_valid_frames: 64
    max_time_s: 1080.0
    progress: false
    resume: false
