# Robustness: experiment one (emulated, 0.045 deg encoders, experiment gains) on arms that are
# not the model card's: motor inertia, cable stiffness and damping, viscous and Coulomb
# friction each uniform within +-30 % of the model card's value, and a 0-1 kg tip payload.
# Shortened from 40 s to 20 s with the metric window 10-20 s (a full period of the combined
# sinusoid after the transient): the nominal arm keeps the 40 s ordering (docs/results.md).
name: robustness
description: "Experiment one on uncertain arms: J, Ks, Ds, Fv, Fc within +-30 %, payload 0-1 kg"
scenario: paper-experiment-1
set:
  duration: 20.0
  metrics.windows: [[10.0, 20.0]]
  metrics.peak_phase: [14.0, 18.0]
  metrics.steady_phase: [15.0, 20.0]
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
samples: 64
seed: 7
vary:
  plant.motor.J: !UniformVector {min: [0.35, 0.14], max: [0.65, 0.26]}
  plant.motor.Ks: !UniformVector {min: [1.4e4, 7.0e3], max: [2.6e4, 1.3e4]}
  plant.motor.Ds: !UniformVector {min: [35.0, 28.0], max: [65.0, 52.0]}
  plant.friction.Fv: !UniformVector {min: [0.35, 0.21], max: [0.65, 0.39]}
  plant.friction.Fc: !UniformVector {min: [0.21, 0.14], max: [0.39, 0.26]}
  plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
