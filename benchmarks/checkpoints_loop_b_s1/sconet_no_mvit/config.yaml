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
    epoch: 57
    global_step: 2280
    select_best_by: miou_above_floor
    value: 0.05441098030963694
    metrics:
      val_iou: 0.6481705320115796
      val_precision: 0.9698729025376195
      val_recall: 0.6614890032819012
      val_miou: 0.08003247373224724
      val_iou_above_floor: 0.5013728710246855
      val_precision_above_floor: 0.9461513025981609
      val_recall_above_floor: 0.516099693183846
      val_miou_above_floor: 0.05441098030963694
      val_unobserved_precision: 0.9383494925126051
      val_unobserved_recall: 0.4373193203977127
      val_unobserved_iou: 0.4251050655545038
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
    seed: 1
    device: cpu
    num_threads: 1
    out_dir: /work/data/agrnav_runs_loop_b/sconet_no_mvit_s1
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 14400.0
    progress: false
    tensorboard: false
    resume: true
    init_from: null
