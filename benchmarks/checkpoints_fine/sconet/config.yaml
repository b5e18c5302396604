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
    epoch: 90
    global_step: 3600
    select_best_by: miou_above_floor
    value: 0.055982141767593814
    metrics:
      val_iou: 0.6628139478815069
      val_precision: 0.9622078038184042
      val_recall: 0.6805302186418697
      val_miou: 0.08417196547316819
      val_iou_above_floor: 0.5230421067068989
      val_precision_above_floor: 0.9342265126610984
      val_recall_above_floor: 0.5430391828597599
      val_miou_above_floor: 0.055982141767593814
      val_unobserved_precision: 0.92780010997554
      val_unobserved_recall: 0.46030521604771324
      val_unobserved_iou: 0.4443871782180466
  train_config:
    model: sconet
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
    out_dir: /work/data/agrnav_runs_loop/sconet
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    resume: false
