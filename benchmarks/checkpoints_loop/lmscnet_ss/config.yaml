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
    epoch: 90
    global_step: 3600
    select_best_by: miou_above_floor
    value: 0.062243411059801496
    metrics:
      val_iou: 0.6954815729906809
      val_precision: 0.9650498793505676
      val_recall: 0.7134516141183561
      val_miou: 0.09194460960908507
      val_iou_above_floor: 0.569096186107276
      val_precision_above_floor: 0.9410634719954829
      val_recall_above_floor: 0.5901290444246882
      val_miou_above_floor: 0.062243411059801496
      val_unobserved_precision: 0.9327073552425665
      val_unobserved_recall: 0.5130113097855867
      val_unobserved_iou: 0.49470115320504826
  train_config:
    model: lmscnet_ss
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
    out_dir: /work/data/agrnav_runs_loop/lmscnet_ss
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    resume: false
