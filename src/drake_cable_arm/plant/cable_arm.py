"""The cable-driven arm as one Drake Diagram: link model (2), motor-cable (1), (3), friction."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, Multiplexer

from ..errors import ConfigError
from .arm_model import AddArmModel
from .cable_drive import MakeCableDrive
from .params import PlantConfig
from .planar_2r import MakeClosedFormArm, identify_planar_2r


class CableArmPlant(Diagram):
    """The whole plant, every equation evaluated in C++ (no Python in the integrator loop).

    ::

                   ┌──────────────────────┐
    actuation ────►│                      ├──► state      ([q; v], as MultibodyPlant's)
        tau_d ────►│    CableArmPlant     ├──► q
                   │                      ├──► v
                   │                      ├──► theta
                   │                      ├──► theta_dot
                   │                      ├──► tau_s
                   │                      ├──► qdd          (multibody: the link acceleration)
                   │                      ├──► drive_input  (closed form: [tau_m; tau_d])
                   └──────────────────────┘

    ``actuation`` is the motor torque tau_m (n, N m), named as Drake's MultibodyPlant names
    its actuation input, and ``state`` is the link state [q; v] (2n) that Drake's controllers
    (PidController, InverseDynamicsController) read as ``estimated_state``.

    Inside, with ``config.link_model = "multibody"``: ``cable_drive``
    (SymbolicVectorSystem: eqs. 1 and 3, and tau_s - Fr - tau_d) drives the MultibodyPlant
    ``links`` through its ``applied_generalized_force`` input, which URDF effort limits do not
    clamp. With ``"closed_form"``: one SymbolicVectorSystem holds the same equations with the
    planar 2R link model identified from that MultibodyPlant (see planar_2r.py); same ports,
    same state order [q, v, theta, theta_dot]. ``"auto"`` (the default) takes ``"closed_form"``
    where the URDF is a planar 2R arm (the identification succeeds) and ``"multibody"``
    otherwise; ``link_model`` then names the one chosen.

    Both inputs must be connected or fixed; ``AddCableArmPlant`` connects tau_d to zero when
    no disturbance is given. A default context (this diagram's or any diagram's holding it)
    starts at the config's initial state (q0, v0, theta0, theta_dot0; zero by default: at
    rest, cable unstretched), except v0 with the ``multibody`` link model, which Drake's
    MultibodyPlant keeps at zero by default; ``SetInitialState`` writes any initial state
    (the config's by default) into a context. With a non-zero initial state the equations'
    own state is stored as its deviation from it (see ``cable_drive.offset_state``).

    Args:
        config: a PlantConfig (URDF, payload, gravity, motor, friction, initial state).

    Attributes:
        plant: the MultibodyPlant (in the diagram only for "multibody"); link_model: the link
        model in use ("multibody" or "closed_form"); joints: its actuated
        revolute joints; num_joints: n; config: the config; motor, friction: the validated
        parameter sets; cable_drive: the LeafSystem holding the motor-cable state.
    """

    def __init__(self, config: PlantConfig | None = None):
        Diagram.__init__(self)
        config = config if config is not None else PlantConfig()
        config.check("plant")
        plant, joints = AddArmModel(
            urdf=config.urdf, payload_mass=config.payload_mass, gravity=config.gravity
        )
        n = len(joints)
        self.config, self.joints, self.num_joints = config, joints, n
        self.motor = config.motor.validated(n)
        self.friction = config.friction.validated(n)
        self._initial_state = config.initial_state(n)
        plant.set_name("links")
        self.plant = plant
        self.link_model, self.link_parameters = _choose_link_model(config.link_model, plant)
        builder = DiagramBuilder()
        if self.link_model == "multibody":
            self._build_multibody(builder)
        else:
            self._build_closed_form(builder)
        builder.BuildInto(self)
        self.set_name("cable_arm")

    def _build_multibody(self, builder):
        n, plant = self.num_joints, self.plant
        builder.AddSystem(plant)
        q0, v0, theta0, theta_dot0 = self._initial_state
        plant.SetDefaultPositions(q0)  # the links' default state (MultibodyPlant has no
        # default velocities: v0 only through SetInitialState)
        drive_x0 = np.concatenate([theta0, theta_dot0])
        drive = builder.AddSystem(MakeCableDrive(self.motor, self.friction, n, drive_x0))
        drive_in = builder.AddNamedSystem("cable_drive_input", Multiplexer([n, 2 * n, n]))
        drive_out = builder.AddNamedSystem("cable_drive_output", Demultiplexer([n] * 4))
        link_out = builder.AddNamedSystem("link_state_split", Demultiplexer([n, n]))

        state = plant.get_state_output_port()
        builder.ExportInput(drive_in.get_input_port(0), "actuation")
        builder.Connect(state, drive_in.get_input_port(1))
        builder.ExportInput(drive_in.get_input_port(2), "tau_d")
        builder.Connect(drive_in.get_output_port(), drive.get_input_port())
        builder.Connect(drive.get_output_port(), drive_out.get_input_port())
        builder.Connect(
            drive_out.get_output_port(3), plant.get_applied_generalized_force_input_port()
        )
        builder.Connect(state, link_out.get_input_port())
        builder.ExportOutput(state, "state")
        builder.ExportOutput(link_out.get_output_port(0), "q")
        builder.ExportOutput(link_out.get_output_port(1), "v")
        builder.ExportOutput(drive_out.get_output_port(0), "theta")
        builder.ExportOutput(drive_out.get_output_port(1), "theta_dot")
        builder.ExportOutput(drive_out.get_output_port(2), "tau_s")
        builder.ExportOutput(plant.get_generalized_acceleration_output_port(), "qdd")
        self.cable_drive = drive
        # (system, start, stop, the offset its state is stored against)
        self._state_systems = [(plant, 0, 2 * n, 0.0), (drive, 2 * n, 4 * n, drive_x0)]

    def _build_closed_form(self, builder):
        n = self.num_joints
        x0 = np.concatenate(self._initial_state)
        arm = builder.AddSystem(
            MakeClosedFormArm(self.link_parameters, self.motor, self.friction, x0)
        )
        inputs = builder.AddNamedSystem("arm_input", Multiplexer([n, n]))
        split = builder.AddNamedSystem("arm_output_split", Demultiplexer([n] * 5))
        link_state = builder.AddNamedSystem("link_state_split", Demultiplexer([2 * n, 3 * n]))
        builder.ExportInput(inputs.get_input_port(0), "actuation")
        builder.ExportInput(inputs.get_input_port(1), "tau_d")
        builder.Connect(inputs.get_output_port(), arm.get_input_port())
        builder.Connect(arm.get_output_port(), split.get_input_port())
        builder.Connect(arm.get_output_port(), link_state.get_input_port())
        builder.ExportOutput(link_state.get_output_port(0), "state")
        for i, name in enumerate(("q", "v", "theta", "theta_dot", "tau_s")):
            builder.ExportOutput(split.get_output_port(i), name)
        # [tau_m; tau_d] as the arm receives them: with the state, what the link acceleration
        # of a run's log is computed from (loop.signals.closed_form_qdd).
        builder.ExportOutput(inputs.get_output_port(), "drive_input")
        self.cable_drive = arm
        self._state_systems = [(arm, 0, 4 * n, x0)]

    def SetInitialState(self, root_context, q=None, v=None, theta=None, theta_dot=None):
        """Writes the initial state into ``root_context`` (this diagram's or a parent's).

        Arguments left None take the config's values (zero by default: at rest, cable
        unstretched).
        """
        defaults = self._initial_state
        values = [
            d if x is None else np.asarray(x, dtype=float)
            for x, d in zip((q, v, theta, theta_dot), defaults, strict=True)
        ]
        for name, x in zip(("q", "v", "theta", "theta_dot"), values, strict=True):
            if x.shape != (self.num_joints,):
                raise ConfigError(
                    f"{name} has shape {x.shape}, expected ({self.num_joints},)", path=name
                )
        x = np.concatenate(values)  # [q, v, theta, theta_dot]
        for system, start, stop, offset in self._state_systems:
            system.GetMyMutableContextFromRoot(root_context).SetContinuousState(
                x[start:stop] - offset
            )


def _choose_link_model(link_model, plant):
    """(link model, Planar2R or None): ``auto`` becomes ``closed_form`` where the planar 2R
    identification succeeds and ``multibody`` where it does not; ``closed_form`` on an arm it
    does not fit raises that identification's ValueError."""
    if link_model == "multibody":
        return "multibody", None
    try:
        return "closed_form", identify_planar_2r(plant)
    except ValueError:
        if link_model == "closed_form":
            raise
        return "multibody", None


def AddCableArmPlant(
    builder: DiagramBuilder, config: PlantConfig | None = None, disturbance=None
) -> "CableArmPlant":
    """Adds a CableArmPlant to ``builder`` and returns it.

    Args:
        builder: a DiagramBuilder.
        config: the PlantConfig (defaults: the model card).
        disturbance: what drives tau_d: an output port of size n, a function
            ``f(builder, n) -> output port``, or None to connect zeros.
    """
    arm = builder.AddSystem(CableArmPlant(config))
    if callable(disturbance):
        disturbance = disturbance(builder, arm.num_joints)
    if disturbance is None:
        zero = builder.AddNamedSystem(
            "zero_disturbance", ConstantVectorSource(np.zeros(arm.num_joints))
        )
        disturbance = zero.get_output_port()
    builder.Connect(disturbance, arm.GetInputPort("tau_d"))
    return arm
