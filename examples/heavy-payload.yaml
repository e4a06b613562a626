# A scenario of your own: the simulation study with a 1 kg tip payload (twice the experiments'
# 0.5 kg). It lists only what it changes; everything else is paper-simulation's:
#
#   drake-cable-arm simulate --scenario examples/heavy-payload.yaml --controller cnftsm_sta
#
# It changes the paper's arm, so it is not one of the paper's runs (paper_table: null).
base: paper-simulation
name: heavy-payload
description: "The simulation study with a 1 kg tip payload"
plant:
  payload_mass: 1.0
paper_table: null
