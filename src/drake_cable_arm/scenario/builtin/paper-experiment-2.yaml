# Experiment two of the paper (section VI), emulated: experiment one with a 0.5 kg tip payload
# (everything not listed here is paper-experiment-1's).
base: paper-experiment-1
name: paper-experiment-2
description: "Experiment two (section VI), emulated: experiment one with a 0.5 kg tip payload"
plant:
  payload_mass: 0.5
figure_prefix: exp2
figures:
  - {kind: errors, number: 12}
  - {kind: inputs, number: 13}
  - {kind: errors_peak, number: 14}
  - {kind: sliding}
  - {kind: tde_estimate}
  - {kind: tde_error}
paper_table: table3
