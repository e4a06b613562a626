# The spatial 3-joint arm (models/cable_arm_3dof.urdf: base yaw, shoulder and elbow pitch, after
# the first axes of Polaris-I) through a quintic like Table 1's, with the simulation study's
# disturbance tau_d = sin(pi t) on every joint. Not a scenario of the paper (no paper_table):
# docs/model.md, "The 3-joint arm", gives the numbers and why.
name: three-joint-demo
description: "Spatial 3-joint arm (yaw, shoulder, elbow): quintic reference, tau_d = sin(pi t)"
duration: 10.0
reference: !QuinticReference
  times: [0.0, 2.5, 5.0, 7.5, 10.0]
  waypoints_deg:
    - [0.0, 45.0, -45.0, 45.0, 0.0]    # base yaw
    - [0.0, 30.0, -15.0, 30.0, 0.0]    # shoulder pitch
    - [0.0, -30.0, 30.0, -30.0, 0.0]   # elbow pitch
plant:
  urdf: ../../models/cable_arm_3dof.urdf   # relative to this file's folder
  # Yaw and shoulder motors and cables are the planar arm's joint-1 drive, the elbow its joint-2
  # drive; one value in a list would mean the same on every joint.
  motor:
    J: [0.5, 0.5, 0.2]
    Dm: [0.1, 0.1, 0.02]
    Ks: [2.0e4, 2.0e4, 1.0e4]
    Ds: [50.0, 50.0, 40.0]
  friction:
    Fv: [0.5, 0.5, 0.3]
    Fc: [0.3, 0.3, 0.2]
gains: paper-simulation
metrics:
  windows: [[0.0, 10.0], [1.0, 10.0]]
  initial_phase: [0.0, 1.0]
  peak_phase: [4.0, 6.0]
  steady_phase: [8.0, 10.0]
figure_prefix: three
figures:
  - {kind: tracking}
  - {kind: errors}
  - {kind: inputs}
  - {kind: errors_initial}
  - {kind: sliding}
  - {kind: tde_estimate}
  - {kind: tde_error}
# Fixed-step RK3 at 0.25 ms: within 2e-4 deg of an error-controlled RK5 run at accuracy 1e-9
# on this arm (benchmarks/integrator_accuracy.py); the default RK2 at 0.25 ms comes within
# 8e-4 deg, too close to the 1e-3 deg goal.
simulator:
  integration_scheme: runge_kutta3
  max_step_size: 2.5e-4
  use_error_control: false
