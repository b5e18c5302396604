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
    epoch: 154
    global_step: 6160
    select_best_by: miou_above_floor
    value: 0.06158317249480796
    metrics:
      val_iou: 0.6990326411968786
      val_precision: 0.9591355732616671
      val_recall: 0.720490741548601
      val_miou: 0.0908988702724109
      val_iou_above_floor: 0.5752020116611645
      val_precision_above_floor: 0.9318959484209116
      val_recall_above_floor: 0.6004424753290263
      val_miou_above_floor: 0.06158317249480796
      val_unobserved_precision: 0.9209907064800023
      val_unobserved_recall: 0.5275174005188988
      val_unobserved_iou: 0.5046785336543871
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
    epochs: 180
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
    out_dir: /work/data/agrnav_runs_loop_b/lmscnet_ss_s1_e180
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 100000.0
    progress: false
    tensorboard: false
    resume: true
    init_from: null
