format: agrnav-checkpoint
format_version: 1
model_name: fine_head
model_kwargs:
  coarse_z: 16
  factor: 2
  in_channels: 2
  hidden: 48
num_classes: 2
grid_shape:
- 128
- 128
- 32
voxel_m: 0.1
extra:
  base: /work/main/benchmarks/checkpoints_loop/sconet
  base_model: sconet
  train_frames: 2775
  valid_frames: 202
  fine_voxel_m: 0.1
  metrics:
    head:
      precision: 0.9107401463760909
      recall: 0.5989343402231957
      iou: 0.5657260092115478
      tp: 3838675
      fp: 376221
      fn: 2570500
    block:
      precision: 0.8831089438849452
      recall: 0.5970695136269488
      iou: 0.55333913077679
      tp: 3826723
      fp: 506517
      fn: 2582452
  step: 3250
