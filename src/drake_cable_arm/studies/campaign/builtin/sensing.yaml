# Sensing: the experiments' ordering depends on the velocity estimate. Experiment one over a
# grid of velocity low-pass cut-offs (null: the unfiltered backward difference) and encoder
# resolutions (360 / resolution must be a whole number of counts), each cell on the same 10
# arms of the robustness campaign's distributions (J, Ks, Ds, Fv, Fc within +-30 %, payload
# 0-1 kg; common random numbers: draw i is the same arm in every cell and for every
# controller), so that a cell's winner is decided by a paired test over arms, not by one run.
# 10 arms: the smallest two-sided signed-rank p is 2 / 2^10 = 0.002, which survives Holm over
# the 18 rows of paired.csv (6 cells x 3 pairs of the summed RMSE) only when all 10 arms agree.
# The grid keeps the cut-offs and resolutions that bracket the one-run map of 20 cells
# (docs/campaigns.md): 180 runs, about 6 CPU minutes on an idle machine.
# Shortened to 20 s with the metric window 10-20 s, as the robustness campaign.
name: sensing
description: "Experiment one over velocity cut-off x encoder resolution, 10 uncertain arms per cell"
scenario: paper-experiment-1
set:
  duration: 20.0
  metrics.windows: [[10.0, 20.0]]
  metrics.peak_phase: [14.0, 18.0]
  metrics.steady_phase: [15.0, 20.0]
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
samples: 10
seed: 7
vary:
  plant.motor.J: !UniformVector {min: [0.35, 0.14], max: [0.65, 0.26]}
  plant.motor.Ks: !UniformVector {min: [1.4e4, 7.0e3], max: [2.6e4, 1.3e4]}
  plant.motor.Ds: !UniformVector {min: [35.0, 28.0], max: [65.0, 52.0]}
  plant.friction.Fv: !UniformVector {min: [0.35, 0.21], max: [0.65, 0.39]}
  plant.friction.Fc: !UniformVector {min: [0.21, 0.14], max: [0.39, 0.26]}
  plant.payload_mass: !Uniform {min: 0.0, max: 1.0}
grid:
  sensor.velocity_cutoff_hz: [null, 50.0, 20.0]
  sensor.encoder_resolution_deg: [0.045, 0.18]
paired_metrics: [rmse_deg_w0_sum]
