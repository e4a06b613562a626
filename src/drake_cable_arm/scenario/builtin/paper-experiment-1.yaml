# Experiment one of the paper (section VI), emulated: 40 s combined sinusoid, experiment gains,
# 0.045 deg encoders with backward-difference velocity, no disturbance, metrics over 20-40 s.
# The paper does not print its signal; the model card fixes 20 sin(0.2 pi t) + 10 sin(0.5 pi t)
# degrees.
name: paper-experiment-1
description: "Experiment one (section VI), emulated: combined sinusoid, 0.045 deg encoders"
duration: 40.0
reference: !SinusoidReference
  amplitudes_deg: [20.0, 10.0]
  frequencies_hz: [0.1, 0.25]
disturbance:
  amplitude: 0.0
sensor:
  encoder_resolution_deg: 0.045
gains: paper-experiment
metrics:
  windows: [[20.0, 40.0]]
  # The friction peaks keep the error oscillating by a few degrees, so "below to the end"
  # would time those peaks: this times the initial transient instead.
  convergence_threshold_deg: 2.0
  convergence_hold_s: 2.0
  initial_phase: [0.0, 2.0]
  peak_phase: [24.0, 28.0]
  steady_phase: [30.0, 40.0]
figure_prefix: exp1
figures:
  - {kind: tracking, number: 8}
  - {kind: errors, number: 9}
  - {kind: inputs, number: 10}
  - {kind: errors_peak, number: 11}
  - {kind: sliding}
  - {kind: tde_estimate}
  - {kind: tde_error}
paper_table: table2
