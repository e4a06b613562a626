# The fair comparison: each controller tuned by CMA-ES with the same ceiling, stop rule,
# objective and samples on emulated experiment one, until its run converges (pycma's criteria or
# the plateau rule: the best improved by less than 1 % over 4 generations) or reaches the
# ceiling; then its paper gains and its tuned gains are compared, all six on the same 32
# held-out samples (another seed: common random numbers) with paired tests, and on the
# unmodified 40 s scenario.
#
# Shortened to 12 s with the metrics over 4-12 s (past the initial transient, two reversals of
# the 0.25 Hz component and one of the 0.1 Hz one, where friction shapes the error); the
# unmodified 40 s scenario checks that the ordering found there holds. To keep the whole study
# within about 20 minutes of wall time on a 2-core machine (18 min 38 s measured with
# --workers 2, every tune stopped by the plateau rule: docs/tuning.md), a candidate
# is run on 3 tuning samples (not 4) with 6 candidates per generation: the held-out samples,
# not the tuning objective, carry the comparison.
scenario: paper-experiment-1
set:
  duration: 12.0
  metrics.windows: [[4.0, 12.0]]
start: paper-experiment
objective: {rmse: 1.0, tau_total_variation: 1.0e-5}
robust:
  samples: 3
  worst_weight: 0.5
  vary:                           # the arm is not exactly the model card's
    plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
    plant.motor.J: !UniformVector {min: [0.35, 0.14], max: [0.65, 0.26]}
    plant.motor.Ks: !UniformVector {min: [1.4e4, 7.0e3], max: [2.6e4, 1.3e4]}
    plant.friction.Fv: !UniformVector {min: [0.35, 0.21], max: [0.65, 0.39]}
    plant.friction.Fc: !UniformVector {min: [0.21, 0.14], max: [0.39, 0.26]}
held_out: {samples: 32, seed: 1001}
compare_unmodified: true        # and the 40 s scenario as built in
popsize: 6
budget: 363                       # a ceiling: 3 start runs + 20 generations x 6 x 3 samples
stop: {plateau_generations: 4, plateau_tolerance: 0.01}
seed: 1
controllers:
  cnftsm_sta:
    search:
      eta1: [0.5, 20.0]
      eta2: [0.0, 10.0]
      k1: [0.1, 10.0]
      k2: [0.0, 5.0]
      k3: [0.0, 2.0]
      k4: [0.0, 20.0]
      Mbar: [[0.003, 0.1], [0.003, 0.1]]
    gain_condition: {delta1: 0.01, delta2: 0.01}
  sm_sta:
    search:
      eta1: [0.5, 20.0]
      k1: [0.1, 10.0]
      k3: [0.0, 2.0]
      Mbar: [[0.003, 0.1], [0.003, 0.1]]
  nftsm_fast:
    search:
      c1: [0.0, 10.0]
      c2: [0.05, 5.0]
      K1: [0.1, 20.0]
      K2: [0.0, 20.0]
      Mbar: [[0.003, 0.1], [0.003, 0.1]]
