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
  base: /work/main/benchmarks/checkpoints_r2/sconet
  base_model: sconet
  train_frames: 2775
  valid_frames: 202
  fine_voxel_m: 0.1
  metrics:
    head:
      precision: 0.9005892815939645
      recall: 0.6169003030811298
      iou: 0.5775701054719123
      tp: 3953822
      fp: 436439
      fn: 2455353
    block:
      precision: 0.864543728501524
      recall: 0.6225060167650283
      iou: 0.5671861270374666
      tp: 3989750
      fp: 625112
      fn: 2419425
  step: 4250
