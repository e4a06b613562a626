# Gains of the example plug-in examples/tde_pd.py:TDE_PD (its dataclass defaults are Kp 100,
# Kd 20: critically damped at 10 rad/s; these are critically damped at 20 rad/s):
#
#   drake-cable-arm simulate --scenario paper-simulation --controller examples/tde_pd.py:TDE_PD \
#       --gains examples/tde-pd-gains.yaml
Kp: [400.0]
Kd: [40.0]
