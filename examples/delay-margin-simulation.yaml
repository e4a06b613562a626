# The loop-delay margin of the simulation study's gains: whole samples of delay between
# computing tau_m and applying it, for all three controllers (docs/margin.md).
#   drake-cable-arm margin examples/delay-margin-simulation.yaml --out margin-sim
name: delay-margin-simulation
scenario: paper-simulation
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
parameter: delay_samples
range: [0, 6]
