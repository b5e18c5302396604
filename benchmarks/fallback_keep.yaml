# The prediction fallback keeping the predictions within 1.5 m of the robot (EpisodeConfig.fallback_keep_m),
# against the default (0: the observed map alone). Measured in the README; worse, so not the default.
#   agrnav bench --config benchmarks/fallback_keep.yaml --trials 100 --seed 0 --workers 2 --out runs/corr_keep15
envs: [corridor]
methods: [opnet, agrnav]
episode:
  fallback_keep_m: 1.5
