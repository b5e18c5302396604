# The network methods under the paper's rule: predictions are obstacles like observations, no plan on
# the observed map alone when they close every way (EpisodeConfig.prediction_fallback: false).
#   agrnav bench --config benchmarks/no_fallback.yaml --trials 100 --seed 0 --workers 2 --out runs/bench100_no_fallback
methods: [opnet, agrnav]
episode:
  prediction_fallback: false
