format: agrnav-checkpoint
format_version: 1
model_name: sconet_no_mvit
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
    epoch: 52
    global_step: 2080
    select_best_by: miou_above_floor
    value: 0.055203507231487946
    metrics:
      val_iou: 0.632166469979556
      val_precision: 0.9761134701989728
      val_recall: 0.642099611406788
      val_miou: 0.08522689157974704
      val_iou_above_floor: 0.4776538147560827
      val_precision_above_floor: 0.9560306650991056
      val_recall_above_floor: 0.48838262411279476
      val_miou_above_floor: 0.055203507231487946
      val_unobserved_precision: 0.9574396838031455
      val_unobserved_recall: 0.4102547214858479
      val_unobserved_iou: 0.4029070143502647
  train_config:
    model: sconet_no_mvit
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
    out_dir: /work/data/agrnav_runs_loop_b/sconet_no_mvit
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
