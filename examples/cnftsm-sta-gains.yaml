# A gains file for the proposed controller (cnftsm_sta): gain fields laid over the preset that
# `preset` names (without it, over the gains dataclass's defaults, the paper's simulation set).
# Per-joint lists; one value means every joint. L is the TDE delay in seconds.
#
#   drake-cable-arm simulate --scenario paper-experiment-1 --controller cnftsm_sta \
#       --gains examples/cnftsm-sta-gains.yaml
#   drake-cable-arm check-gains --gains examples/cnftsm-sta-gains.yaml --delta1 0.01 --delta2 0.01
preset: paper-experiment
k1: [1.2, 1.2]
Mbar: [0.011, 0.012]
L: 0.002
