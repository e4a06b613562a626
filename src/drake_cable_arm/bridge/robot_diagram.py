"""The simulated robot behind ``hardware-sim``: the scenario's plant and its sensor model as one
Diagram."""

from pydrake.systems.framework import DiagramBuilder

from ..plant.cable_arm import AddCableArmPlant
from ..scenario.schema import Scenario
from ..scenario.sensors import AddSensor
from ..scenario.sources import disturbance_factory


def BuildRobotDiagram(scenario: Scenario):
    """The plant of ``scenario`` (with its disturbance) and its sensor model (noise seeded from
    ``scenario.seed``, encoders, velocity estimate: ``scenario.sensors.AddSensor``), as a Diagram
    with input ``actuation`` (tau_m) and outputs q_meas, v_est (what the sensors give), q, v, theta,
    theta_dot, tau_s (the truth). Returns (diagram, arm, sensor or None)."""
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder, scenario.plant, disturbance_factory(scenario.disturbance))
    n = arm.num_joints
    builder.ExportInput(arm.GetInputPort("actuation"), "actuation")
    sensor = AddSensor(builder, scenario.sensor, n, scenario.period)
    if sensor is not None:
        builder.Connect(arm.GetOutputPort("q"), sensor.GetInputPort("q"))
    builder.ExportOutput(
        (sensor or arm).GetOutputPort("q" if sensor is None else "q_meas"), "q_meas"
    )
    has_v = sensor is not None and sensor.HasOutputPort("v_est")
    builder.ExportOutput(
        sensor.GetOutputPort("v_est") if has_v else arm.GetOutputPort("v"), "v_est"
    )
    for name in ("q", "v", "theta", "theta_dot", "tau_s"):
        builder.ExportOutput(arm.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("hardware_sim")
    return diagram, arm, sensor
