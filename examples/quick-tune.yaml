# A small gain tuning: CMA-ES over two gains of Controller 2 (sm_sta) on the first 3 s of the
# simulation study, 13 simulations (the start, then 2 generations of 6 candidates):
#
#   drake-cable-arm tune examples/quick-tune.yaml --out runs/tuned
#   drake-cable-arm simulate --scenario paper-simulation --controller sm_sta --gains runs/tuned/best_gains.yaml
#
# The built-in study `fair-comparison` tunes all three controllers the same way, robustly.
scenario: paper-simulation
set:
  duration: 3.0
  metrics.windows: [[0.5, 3.0], [1.0, 3.0]]
controller: sm_sta
start: paper-simulation
search:
  eta1: [0.5, 20.0]
  k1: [0.1, 10.0]
objective: {rmse: 1.0}
budget: 13
popsize: 6
seed: 1
