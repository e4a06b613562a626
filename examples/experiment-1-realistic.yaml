# Experiment one (section VI), emulated, with what the paper's hardware adds: the motors' torque
# limit, encoder noise and a sample of loop delay. Everything not listed is the simulation
# study's default, so this file repeats what it keeps of paper-experiment-1:
#
#   drake-cable-arm simulate --scenario examples/experiment-1-realistic.yaml --controller cnftsm_sta
#
# The paper's robot has 1.27 N m rated motors behind a 1:33 reduction: 41.9 N m at the joint.
# Add `tde_qdd_cutoff_hz: 20.0` for the low-pass on the TDE's acceleration estimate
# (docs/results.md, "The realistic loop", has both tables).
name: experiment-1-realistic
description: "Experiment one, emulated, with a 41.9 N m torque limit, 0.01 deg noise, 1 ms delay"
duration: 40.0
reference: !SinusoidReference
  amplitudes_deg: [20.0, 10.0]
  frequencies_hz: [0.1, 0.25]
disturbance:
  amplitude: 0.0
plant:
  tau_max: [41.9]
sensor:
  encoder_resolution_deg: 0.045
  noise_std_deg: [0.01]
delay_samples: 1
seed: 0
gains: paper-experiment
metrics:
  windows: [[20.0, 40.0]]
  convergence_threshold_deg: 2.0
  convergence_hold_s: 2.0
  initial_phase: [0.0, 2.0]
  peak_phase: [24.0, 28.0]
  steady_phase: [30.0, 40.0]
figure_prefix: exp1-realistic
figures:
  - {kind: tracking, number: 8}
  - {kind: errors, number: 9}
  - {kind: inputs, number: 10}
  - {kind: errors_peak, number: 11}
