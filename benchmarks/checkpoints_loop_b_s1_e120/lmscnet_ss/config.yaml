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
    epoch: 106
    global_step: 4240
    select_best_by: miou_above_floor
    value: 0.061433870036199496
    metrics:
      val_iou: 0.6960038133545767
      val_precision: 0.9625509765462735
      val_recall: 0.715375270974973
      val_miou: 0.08531579543141414
      val_iou_above_floor: 0.5704344392076679
      val_precision_above_floor: 0.9371380930726088
      val_recall_above_floor: 0.593129927718796
      val_miou_above_floor: 0.061433870036199496
      val_unobserved_precision: 0.9275161994278366
      val_unobserved_recall: 0.5208700377060247
      val_unobserved_iou: 0.5004972470594617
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
    out_dir: /work/data/agrnav_runs_loop_b/lmscnet_ss_s1_e120
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 100000.0
    progress: false
    tensorboard: false
    resume: true
    init_from: null
