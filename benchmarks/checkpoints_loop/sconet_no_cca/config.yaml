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
    epoch: 90
    global_step: 3600
    select_best_by: miou_above_floor
    value: 0.0546046659849574
    metrics:
      val_iou: 0.6583263106754386
      val_precision: 0.9538810536189134
      val_recall: 0.6799692190131787
      val_miou: 0.08253386572371169
      val_iou_above_floor: 0.5178835624872496
      val_precision_above_floor: 0.9201976363321674
      val_recall_above_floor: 0.5422367443704226
      val_miou_above_floor: 0.0546046659849574
      val_unobserved_precision: 0.9105865889212827
      val_unobserved_recall: 0.45908698586805957
      val_unobserved_iou: 0.439284388185654
  train_config:
    model: sconet_no_cca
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
    out_dir: /work/data/agrnav_runs_loop/sconet_no_cca
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 3240.0
    progress: false
    tensorboard: false
    resume: false
    init_from: null
