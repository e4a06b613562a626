"""The arm station: a run but for its controller and reference, one Diagram with Drake's port
names, as Drake's ``MakeHardwareStation(scenario)`` builds one. ``MakeArmStation(run)`` (and
``AddArmStation(builder, run)``) build it from a resolved run; ``ArmStation`` takes the pieces
(``BuildClosedLoop`` passes its arguments). The one construction of the plant, disturbance,
sensor and actuation: ``MakeClosedLoop(run)`` and the ``hardware-sim`` driver both run it.

::

                ┌──────────────┐
    actuation ─►│              ├─► state_estimated     [q_meas; v_est]  (the sensor's)
     (tau_m)    │              ├─► position_measured   q_meas
                │  ArmStation  ├─► velocity_estimated  v_est
                │              ├─► tau_limited         sat(tau_m)
                │              ├─► tau_applied         sat(tau_m) delayed: the plant's input
                │              ├─► state, q, v, theta, theta_dot, tau_s, qdd | drive_input
                └──────────────┘

    inside: actuation ─► [torque limit ─► loop delay] ─► plant (+ tau_d) ─q─► [sensor]

``state_estimated`` = [q_meas; v_est] is what a controller's ``estimated_state`` reads: the
sensor's outputs (noise, encoders, velocity estimate), the plant's q and v without one (and the
plant's v where it gives no velocity). ``tau_limited`` = sat(tau_m), not delayed, is what a
TDE (7) is fed (a controller knows its motors' limit, not its loop's delay); ``tau_applied``
the torque at the plant (both tau_m without a limit and a delay). The rest is the plant's
truth, as ``CableArmPlant`` names it (qdd: multibody link model; drive_input: closed form).
"""

from collections.abc import Callable

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Multiplexer, PassThrough

from ..plant.cable_arm import AddCableArmPlant
from ..plant.params import PlantConfig
from ..scenario.run_spec import RunSpec, as_run
from ..scenario.schema import SensorConfig
from ..scenario.sensors import AddSensor
from ..scenario.sources import disturbance_factory
from .actuation import AddActuation

PLANT_OUTPUTS = ("state", "q", "v", "theta", "theta_dot", "tau_s", "qdd", "drive_input")


class ArmStation(Diagram):
    """The station of the module docstring.

    Args:
        plant_config: the PlantConfig (None: the model card's arm); its ``tau_max`` is the
            motor's torque limit.
        disturbance: ``f(builder, n) -> output port`` for tau_d, or None for zero.
        sensor: the SensorConfig, or None for perfect measurements.
        period: the controller sample period h, s (the sensor's and the delay's).
        delay_samples: whole samples between tau_m and the plant (>= 0).
        actuation: False leaves the limit and the delay out (``tau_limited`` and
            ``tau_applied`` are tau_m): for a driver that applies its own limit and whose
            bridge's delay stands in for the loop's.

    Attributes:
        arm: the CableArmPlant; sensor: the sensor system or None (``sensor_config`` the
        SensorConfig it was built from); actuation: the Actuation (its ``delay_samples`` and
        ``tau_max``) or None; num_joints: n; period: h.
    """

    def __init__(
        self,
        plant_config: PlantConfig | None = None,
        disturbance: Callable | None = None,
        sensor: SensorConfig | None = None,
        period: float = 1e-3,
        delay_samples: int = 0,
        actuation: bool = True,
    ):
        Diagram.__init__(self)
        builder = DiagramBuilder()
        arm = AddCableArmPlant(builder, plant_config, disturbance)
        n = arm.num_joints
        tau_max = plant_config.tau_max if plant_config is not None and actuation else []
        self.actuation = AddActuation(
            builder, n, period, tau_max, delay_samples if actuation else 0
        )
        if self.actuation is None:
            command = builder.AddNamedSystem("tau_m", PassThrough(n))
            builder.ExportInput(command.get_input_port(), "actuation")
            limited = applied = command.get_output_port()
        else:
            builder.ExportInput(self.actuation.GetInputPort("tau_m"), "actuation")
            limited = self.actuation.GetOutputPort("tau_limited")
            applied = self.actuation.GetOutputPort("tau_applied")
        builder.Connect(applied, arm.GetInputPort("actuation"))

        self.sensor = AddSensor(builder, sensor, n, period)
        q_meas, v_est = arm.GetOutputPort("q"), arm.GetOutputPort("v")
        estimated = arm.GetOutputPort("state")
        if self.sensor is not None:
            builder.Connect(arm.GetOutputPort("q"), self.sensor.GetInputPort("q"))
            q_meas = self.sensor.GetOutputPort("q_meas")
            if self.sensor.HasOutputPort("v_est"):
                v_est = self.sensor.GetOutputPort("v_est")
            mux = builder.AddNamedSystem("state_estimated_mux", Multiplexer([n, n]))
            builder.Connect(q_meas, mux.get_input_port(0))
            builder.Connect(v_est, mux.get_input_port(1))
            estimated = mux.get_output_port()
        builder.ExportOutput(estimated, "state_estimated")
        builder.ExportOutput(q_meas, "position_measured")
        builder.ExportOutput(v_est, "velocity_estimated")
        builder.ExportOutput(limited, "tau_limited")
        builder.ExportOutput(applied, "tau_applied")
        for name in PLANT_OUTPUTS:
            if arm.HasOutputPort(name):
                builder.ExportOutput(arm.GetOutputPort(name), name)
        builder.BuildInto(self)
        self.set_name("station")
        self.arm, self.num_joints, self.period, self.sensor_config = arm, n, period, sensor

    def SetInitialState(self, root_context, seed: int = 0):
        """Writes the plant's initial state (its PlantConfig's) into ``root_context`` (this
        diagram's or a parent's), seeds the sensor noise, if any, from ``seed`` and starts the
        velocity estimate, if any, at rest on the first measured angle."""
        self.arm.SetInitialState(root_context)
        if self.sensor is not None:
            if hasattr(self.sensor, "SetSeed"):
                self.sensor.SetSeed(root_context, seed)
            self.sensor.SetInitialState(root_context)


def MakeArmStation(run: RunSpec, *, actuation: bool = True) -> ArmStation:
    """The ArmStation of a resolved run: its plant (the scenario's, per-joint lists broadcast
    to ``run.num_joints``), disturbance, sensor, period, loop delay and torque limit, taken
    from the RunSpec as resolved (nothing re-read from a raw scenario). ``actuation=False``:
    see ArmStation."""
    scenario = as_run(run).scenario
    return ArmStation(
        scenario.plant,
        disturbance_factory(scenario.disturbance),
        scenario.sensor,
        run.period,
        scenario.delay_samples,
        actuation,
    )


def AddArmStation(builder: DiagramBuilder, run: RunSpec, *, actuation: bool = True):
    """Adds ``MakeArmStation(run)`` to ``builder`` and returns it."""
    return builder.AddSystem(MakeArmStation(run, actuation=actuation))
