# How many samples of loop delay each controller holds, with the paper's simulation and
# experiment gains, and how that moves with Mbar (docs/margin.md has the finding).
name: delay-margin
description: >-
  Loop-delay margin (whole samples between computing tau_m and applying it) of each controller
  on the simulation study, with the paper's simulation and experiment gains, at Mbar x 0.5, 1, 2.
scenario: paper-simulation
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
parameter: delay_samples
range: [0, 40]
grid:
  gains: [paper-simulation, paper-experiment]
  gains_scale.Mbar: [0.5, 1.0, 2.0]
