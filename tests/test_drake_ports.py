"""Drake's port conventions: the plant takes ``actuation`` and gives ``state`` [q; v]; every
controller takes ``estimated_state``, ``desired_state`` and, where it uses one,
``desired_acceleration``, and gives ``control``.

Guards that Drake's own PidController and InverseDynamicsController swap in for a TDE controller
by port names alone, in a user's own diagram and in ``BuildClosedLoop``, and that the TDE
controller and the plant keep those names (closed loops that track, not just diagrams that
build).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController, PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_cable_arm import AddCableArmPlant, BuildClosedLoop, make_controller
from drake_cable_arm.plant.arm_model import AddArmModel
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.sources import disturbance_factory, reference_factory

PERIOD = 1e-3


def _trajectory():
    """A rest-to-rest move of both joints, 0 -> (0.2, -0.1) rad over [0, 1] s, then rest."""
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        [0.0, 1.0, 2.0],
        np.array([[0.0, 0.2, 0.2], [0.0, -0.1, -0.1]]),
        np.zeros(2),
        np.zeros(2),
    )


def _simulate(diagram, arm, duration):
    context = diagram.CreateDefaultContext()
    arm.SetInitialState(context)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(duration)
    return arm.GetOutputPort("q").Eval(arm.GetMyContextFromRoot(context))


def test_the_tde_controller_and_a_drake_pid_wire_by_the_same_names_in_a_users_diagram():
    """A user's diagram, wired by port name only: the same three connections for either."""
    traj = _trajectory()
    finals = {}
    for kind in ("pid", "tde"):
        builder = DiagramBuilder()
        arm = AddCableArmPlant(builder)
        if kind == "pid":
            controller = builder.AddSystem(PidController([400.0] * 2, [0.0] * 2, [40.0] * 2))
        else:
            controller = builder.AddSystem(
                make_controller("cnftsm_sta", "paper-simulation", arm=arm)
            )
            acceleration = builder.AddSystem(TrajectorySource(traj.derivative(2)))
            builder.Connect(
                acceleration.get_output_port(), controller.GetInputPort("desired_acceleration")
            )
        desired = builder.AddSystem(TrajectorySource(traj, output_derivative_order=1))
        builder.Connect(arm.GetOutputPort("state"), controller.GetInputPort("estimated_state"))
        builder.Connect(desired.get_output_port(), controller.GetInputPort("desired_state"))
        builder.Connect(controller.GetOutputPort("control"), arm.GetInputPort("actuation"))
        finals[kind] = _simulate(builder.Build(), arm, 2.0)
    # Both hold the arm near the final waypoint (PD against gravity leaves a steady offset:
    # measured 0.0095 rad; the TDE controller cancels it: measured below 1e-3 rad).
    assert_allclose(finals["pid"], [0.2, -0.1], atol=0.03)
    assert_allclose(finals["tde"], [0.2, -0.1], atol=2e-3)
    assert np.abs(finals["tde"] - [0.2, -0.1]).max() < np.abs(finals["pid"] - [0.2, -0.1]).max()


@pytest.mark.parametrize("kind", ["pid", "inverse_dynamics"])
def test_drake_controllers_plug_into_the_closed_loop_builder(kind):
    """BuildClosedLoop takes a Drake controller system in place of a name: it connects
    estimated_state, desired_state, desired_acceleration (when declared) and control (or an
    InverseDynamicsController's actuation) by name, and the loop tracks the paper's reference."""
    scenario = load_scenario("paper-simulation")
    if kind == "pid":
        controller = PidController([900.0] * 2, [0.0] * 2, [60.0] * 2)
    else:
        links, _ = AddArmModel(urdf=scenario.plant.urdf)
        controller = InverseDynamicsController(links, [900.0] * 2, [0.0] * 2, [60.0] * 2, True)
    loop = BuildClosedLoop(
        controller,
        reference=reference_factory(scenario.reference),
        plant_config=scenario.plant,
        disturbance=disturbance_factory(scenario.disturbance),
        period=PERIOD,
    )
    assert loop.controller is controller
    context = loop.CreateDefaultContext()
    simulator = Simulator(loop.diagram, context)
    simulator.AdvanceTo(2.0)
    log = loop.loggers["q"].FindLog(context)
    ref = loop.loggers["reference"].FindLog(context)
    error = np.abs(ref.data()[:2] - log.data())
    assert np.all(np.isfinite(error))
    # The Table 1 move (30 deg in 3 s) under the sin(pi t) disturbance, over the first 2 s:
    # PD on the motor side of the cables, or computed torque from the rigid link model (no
    # cable, friction or disturbance in its model), tracks it within a few degrees (measured
    # max |e|: PID 0.66 deg, inverse dynamics 5.85 deg; bounds at 1.5x).
    bound = {"pid": 1.0, "inverse_dynamics": 9.0}[kind]
    assert error.max() < np.radians(bound)
    assert error.max() > 1e-5  # a real loop, not a copy of the reference


def test_a_controller_without_drakes_ports_is_refused_by_name():
    from pydrake.systems.primitives import Gain

    scenario = load_scenario("paper-simulation")
    with pytest.raises(TypeError, match="estimated_state"):
        BuildClosedLoop(Gain(1.0, 2), reference=reference_factory(scenario.reference))


def test_make_controller_never_guesses_the_joint_count():
    with pytest.raises(TypeError, match="num_joints or arm"):
        make_controller("sm_sta", "paper-simulation")
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder)
    assert make_controller("sm_sta", "paper-simulation", arm=arm).num_joints == 2
    with pytest.raises(TypeError, match="num_joints = 3 but the arm has 2"):
        make_controller("sm_sta", "paper-simulation", 3, arm=arm)


def test_the_plant_ports_are_drakes():
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder)
    assert arm.get_input_port(0).get_name() == "actuation"
    assert arm.get_output_port(0).get_name() == "state"
    LogVectorOutput(arm.GetOutputPort("state"), builder)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    arm.SetInitialState(context, q=[0.1, 0.2], v=[0.3, 0.4])
    arm.GetInputPort("actuation").FixValue(arm.GetMyMutableContextFromRoot(context), [0.0, 0.0])
    state = arm.GetOutputPort("state").Eval(arm.GetMyContextFromRoot(context))
    assert_allclose(state, [0.1, 0.2, 0.3, 0.4], rtol=0, atol=0)


@pytest.mark.parametrize("link_model", ["closed_form", "multibody"])
def test_a_default_context_holds_the_plant_configs_initial_state(link_model):
    """PlantConfig(q0=..., theta0=...) is the state of any diagram's default context (v0 too
    with the closed form; MultibodyPlant has no default velocities), and it is the same state
    SetInitialState writes: equal derivatives, to the bit."""
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_cable_arm import PlantConfig

    v0 = [0.3, 0.4] if link_model == "closed_form" else []
    config = PlantConfig(
        q0=[0.1, -0.2], v0=v0, theta0=[0.12, -0.18], theta_dot0=[0.5, -0.5], link_model=link_model
    )
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder, config)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    builder.Connect(zero.get_output_port(), arm.GetInputPort("actuation"))
    diagram = builder.Build()
    default = diagram.CreateDefaultContext()
    arm_context = arm.GetMyContextFromRoot(default)
    assert_allclose(
        arm.GetOutputPort("state").Eval(arm_context), [0.1, -0.2] + (v0 or [0.0, 0.0]), atol=0
    )
    assert_allclose(arm.GetOutputPort("theta").Eval(arm_context), [0.12, -0.18], atol=0)
    assert_allclose(arm.GetOutputPort("theta_dot").Eval(arm_context), [0.5, -0.5], atol=0)
    written = diagram.CreateDefaultContext()
    arm.SetInitialState(written)
    assert_allclose(
        diagram.EvalTimeDerivatives(default).CopyToVector(),
        diagram.EvalTimeDerivatives(written).CopyToVector(),
        rtol=0,
        atol=0,
    )
    assert np.any(diagram.EvalTimeDerivatives(default).CopyToVector() != 0.0)  # a real state
