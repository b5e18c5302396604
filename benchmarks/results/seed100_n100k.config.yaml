envs:
- square_room
- corridor
methods:
- agrnav_nopred
- oracle_world
trials: 100
seed: 100
workers: 2
out_dir: /work/runs/seed100_n100k
resume: true
keep_errors: false
trial_time_limit_s: 300.0
backend: process
address: null
trace_trials: 1
figure_trials:
- 0
plots: false
confidence: 0.95
checkpoints_dir: null
perception_dtype: auto
episode:
  dt_s: 0.05
  timeout_s: 60.0
  stall_time_s: 10.0
  stall_dist_m: 0.5
  goal_tolerance_m: 0.5
  camera_period_s: 0.2
  camera_stride_px: 8
  evidence_rate_hz: 30.0
  camera_height_m: 0.3
  perception_period_s: 1.0
  perception_latency_s: 0.05
  first_prediction_before_plan: false
  perception_input: map
  latency_mode: configured
  replan_period_s: 1.0
  map_voxel_m: 0.1
  map_height_m: 3.0
  window_voxel_m: 0.2
  window_shape:
  - 64
  - 64
  - 16
  window_z_min_m: -0.2
  window_lead_m: 0.0
  inflation_m: 0.4
  body_clearance: capsule
  unseen_overhead_m: 0.5
  prediction_inflation_m: 0.3
  prediction_cost_per_s: null
  prediction_min_confidence: null
  prediction_resolution: window
  prediction_expiry_s: null
  esdf_max_distance_m: 1.0
  local_box_half_m: null
  max_plan_failures: 5
  plan_retry_s: 0.2
  observed_free_wins: true
  prediction_fallback: true
  fallback_keep_m: 0.0
  unknown_is_occupied: false
  occupancy:
    p_hit: 0.65
    p_miss: 0.35
    p_min: 0.12
    p_max: 0.9
    p_occupied: 0.8
    p_prior: null
    min_range_m: 0.2
    max_range_m: 5.0
    local_update_half_m:
    - 5.5
    - 5.5
    - 4.5
    ground_max_z_m: 0.1
    inflation_m: null
    unknown_is_free: true
  robot:
    radius_m: 0.3
    max_speed_mps: 2.5
    lag_time_constant_s: 0.0
  energy:
    fly_w: 987.61
    hover_w: 532.07
    ground_w: 197.52
    ground_z_m: 0.1
    hover_speed_mps: 0.2
planner: null
plugins: []
