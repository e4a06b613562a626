# A small campaign: the simulation study, shortened to 5 s, on 4 tip payloads drawn uniformly
# in 0-1 kg, for two controllers (8 runs, under a minute on 2 cores):
#
#   drake-cable-arm campaign examples/payload-campaign.yaml --out runs/payload
#
# The built-in campaigns (`robustness`, `sensing`) are larger versions of the same file.
name: payload-campaign
description: "The simulation study, 5 s, tip payload uniform in 0-1 kg"
scenario: paper-simulation
set:
  duration: 5.0
  metrics.windows: [[0.0, 5.0], [1.0, 5.0]]
controllers: [cnftsm_sta, sm_sta]
samples: 4
seed: 3
vary:
  plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
