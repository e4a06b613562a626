# Experiment one with a 20 Hz first-order low-pass on the encoder velocity (the paper mentions
# low-pass filtering; the model card, and so the built-in paper-experiment-1, leave the backward
# difference unfiltered). Everything not listed is the simulation study's default, so this file
# repeats what it changes of paper-experiment-1:
#
#   drake-cable-arm simulate --scenario examples/experiment-1-lowpass.yaml --controller cnftsm_sta
#
# Measured here (RMSE over 20-40 s, joint 1 / 2): 0.39 / 0.13 deg (proposed), 0.84 / 0.26
# (Controller 2), 0.18 / 0.07 (Controller 3), against 1.08 / 0.64, 2.05 / 1.27 and
# 1.21 / 1.01 unfiltered: paper-sized errors, but Controller 3 leads.
name: experiment-1-lowpass
description: "Experiment one (section VI), emulated, with a 20 Hz low-pass on the velocity"
duration: 40.0
reference: !SinusoidReference
  amplitudes_deg: [20.0, 10.0]
  frequencies_hz: [0.1, 0.25]
disturbance:
  amplitude: 0.0
sensor:
  encoder_resolution_deg: 0.045
  velocity_cutoff_hz: 20.0
gains: paper-experiment
metrics:
  windows: [[20.0, 40.0]]
  convergence_threshold_deg: 2.0
  convergence_hold_s: 2.0
  initial_phase: [0.0, 2.0]
  peak_phase: [24.0, 28.0]
  steady_phase: [30.0, 40.0]
figure_prefix: exp1-lowpass
figures:
  - {kind: tracking, number: 8}
  - {kind: errors, number: 9}
  - {kind: inputs, number: 10}
  - {kind: errors_peak, number: 11}
