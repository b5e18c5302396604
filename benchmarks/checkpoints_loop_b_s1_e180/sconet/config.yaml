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
    epoch: 121
    global_step: 4840
    select_best_by: miou_above_floor
    value: 0.05766648195163335
    metrics:
      val_iou: 0.6613822281219144
      val_precision: 0.9626158262206961
      val_recall: 0.6788179786441519
      val_miou: 0.0873547504135848
      val_iou_above_floor: 0.5212287744614912
      val_precision_above_floor: 0.9348633589811621
      val_recall_above_floor: 0.5408714039285516
      val_miou_above_floor: 0.05766648195163335
      val_unobserved_precision: 0.9216883573689765
      val_unobserved_recall: 0.4622739814316058
      val_unobserved_iou: 0.4448033062564929
  train_config:
    model: sconet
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
    out_dir: /work/data/agrnav_runs_loop_b/sconet_s1_e180
    max_steps_per_epoch: 40
    max_valid_frames: 96
    max_time_s: 100000.0
    progress: false
    tensorboard: false
    resume: true
    init_from: null
