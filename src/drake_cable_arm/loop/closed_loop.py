"""Wiring: the arm station (``loop.station``: plant, disturbance, sensor, actuation) + a
controller + the reference (+ loggers) in one Diagram.

``MakeClosedLoop(run)`` builds a resolved run's loop from ``MakeArmStation(run)`` and
``MakeController(run)``; ``BuildClosedLoop`` builds one from its arguments (a controller name
or any System with Drake's controller ports). Swapping the controller is one argument::

    loop = BuildClosedLoop("sm_sta", gains="paper-simulation", reference=table1)

::

    reference ─desired_state, desired_acceleration─► controller ─control─► station actuation
    station state_estimated ─► controller estimated_state
    station tau_limited ─► controller tau_applied (TDE, eq. 7; with a torque limit)
"""

from collections.abc import Callable
from dataclasses import dataclass, field

from pydrake.systems.framework import DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, Multiplexer

from .._validation import check_scalar
from ..controllers import CONTROLLERS, make_controller
from ..plant.params import PlantConfig
from ..scenario.run_spec import RunSpec, as_run
from ..scenario.schema import SensorConfig
from ..scenario.sources import reference_factory
from .signals import measured_signal_ports
from .station import ArmStation, MakeArmStation


@dataclass
class ClosedLoop:
    """The built diagram and handles to its parts: ``station`` (``loop.station.ArmStation``,
    whose ``arm``, ``sensor``, ``actuation``, ``period`` and ``sensor_config`` it also
    gives), ``controller``, ``reference``.

    ``loggers`` maps a signal name (reference, q, theta, tau_m, tau_applied, s, H_hat, and
    q_meas, v_hat, v, qdd of ``loop.signals``) to the VectorLogSink that samples it every
    controller period (see ``loop.simulate.aligned_logs``; tau_applied only with an
    actuation: the loop's delay and torque limit, None when tau_m reaches the plant as
    computed).
    """

    diagram: object
    station: ArmStation
    controller: object
    reference: object
    loggers: dict[str, object] = field(default_factory=dict)

    arm = property(lambda self: self.station.arm)
    sensor = property(lambda self: self.station.sensor)
    actuation = property(lambda self: self.station.actuation)
    period = property(lambda self: self.station.period)
    sensor_config = property(lambda self: self.station.sensor_config)

    def CreateDefaultContext(self, seed: int = 0):
        """A root context holding the plant's initial state (the PlantConfig's), the sensor
        noise, if any, seeded from ``seed``, and the velocity estimate, if any, at rest on the
        first measured angle."""
        context = self.diagram.CreateDefaultContext()
        self.station.SetInitialState(context, seed)
        return context


def BuildClosedLoop(
    controller="cnftsm_sta",
    gains="paper-simulation",
    *,
    reference: Callable,
    plant_config: PlantConfig | None = None,
    disturbance: Callable | None = None,
    sensor: SensorConfig | None = None,
    period: float = 1e-3,
    delay_samples: int = 0,
    applied_torque_feedback: bool = True,
    log: bool = True,
    **controller_kwargs,
) -> "ClosedLoop":
    """Builds the closed loop and returns a ClosedLoop.

    Args:
        controller: a controller name (see ``controllers.CONTROLLERS``) or a built system with
            Drake's controller ports (inputs estimated_state, desired_state, optionally
            desired_acceleration; output control), e.g. a Drake PidController.
        gains: preset name or gains object, when ``controller`` is a name.
        reference: ``f(builder, n) -> system`` adding a source whose output port 0 is
            [q_r; q_r_d; q_r_dd] (3n).
        plant_config: the plant (model card defaults).
        disturbance: ``f(builder, n) -> output port`` for tau_d, or None for zero.
        sensor: the SensorConfig (noise, encoders, velocity filter), or None for perfect
            measurements.
        period: controller sample period h, s.
        delay_samples: whole samples between computing tau_m and applying it (>= 0).
        applied_torque_feedback: with a torque limit (``plant_config.tau_max``), give a
            named controller a ``tau_applied`` input fed with the clamped command
            (``tau_limited``, what the motor applies, before the loop delay: a controller
            knows its limits, not its delay), so that its TDE (7) uses it; False keeps the
            commanded history (the wind-up the applied torque avoids).
        log: add VectorLogSinks at the controller rate.
        controller_kwargs: passed to ``make_controller`` (warmup, divergence_limit,
            qdd_cutoff_hz).

    Raises:
        TypeError: an argument of the wrong kind (named); ValueError: a value out of range.
    """
    _check_arguments(controller, reference, plant_config, disturbance, sensor, period)
    station = ArmStation(plant_config, disturbance, sensor, period, delay_samples)
    if isinstance(controller, str):
        tau_max = plant_config.tau_max if plant_config is not None else []
        if len(tau_max) > 0 and applied_torque_feedback:
            controller_kwargs = dict(controller_kwargs, tau_applied_input=True)
        n = station.num_joints
        controller = make_controller(controller, gains, n, period, **controller_kwargs)
    else:
        _check_controller_ports(controller)
    return _assemble(station, controller, reference, log)


def _assemble(station, controller, reference, log) -> ClosedLoop:
    """station + controller + the reference source (+ loggers) wired by Drake's port names,
    as the module docstring draws them."""
    builder = DiagramBuilder()
    builder.AddSystem(station)
    ctrl = builder.AddSystem(controller)
    n = station.num_joints
    ref = reference(builder, n)
    if not isinstance(ref, System):
        raise TypeError(
            f"reference(builder, n) returned {type(ref).__name__}: it must add "
            "and return a System (its output port 0 is [q_r; q_r_d; q_r_dd])"
            + (", not an output port" if isinstance(ref, OutputPort) else "")
        )
    desired = builder.AddNamedSystem("desired_split", Demultiplexer([2 * n, n]))
    builder.Connect(ref.get_output_port(0), desired.get_input_port())
    builder.Connect(desired.get_output_port(0), ctrl.GetInputPort("desired_state"))
    if ctrl.HasInputPort("desired_acceleration"):
        builder.Connect(desired.get_output_port(1), ctrl.GetInputPort("desired_acceleration"))
    builder.Connect(station.GetOutputPort("state_estimated"), ctrl.GetInputPort("estimated_state"))
    control = ctrl.GetOutputPort(next(n for n in CONTROL_OUTPUTS if ctrl.HasOutputPort(n)))
    builder.Connect(control, station.GetInputPort("actuation"))
    if ctrl.HasInputPort("tau_applied"):
        builder.Connect(station.GetOutputPort("tau_limited"), ctrl.GetInputPort("tau_applied"))

    loggers = {}
    if log:
        port = station.GetOutputPort
        ports = {"reference": ref.get_output_port(0), "q": port("q"), "theta": port("theta")}
        ports.update(measured_signal_ports(station))
        ports["tau_m"] = control
        for name in ("s", "H_hat"):
            if ctrl.HasOutputPort(name):
                ports[name] = ctrl.GetOutputPort(name)
        if station.actuation is not None:
            ports["tau_applied"] = port("tau_applied")
        loggers = add_signal_logs(builder, ports, station.period)
    diagram = builder.Build()
    diagram.set_name("closed_loop")
    return ClosedLoop(diagram, station, ctrl, ref, loggers)


class LoggedSignal:
    """One logged signal: its rows of the loop's one VectorLogSink (``FindLog(context)`` gives
    a log with ``sample_times()``, ``data()`` and ``num_samples()``, as a VectorLog does)."""

    def __init__(self, sink, rows: slice):
        self.sink = sink
        self.rows = rows

    def FindLog(self, context):
        return _Rows(self.sink.FindLog(context), self.rows)


class _Rows:
    def __init__(self, log, rows):
        self._log, self._rows = log, rows

    def sample_times(self):
        return self._log.sample_times()

    def num_samples(self):
        return self._log.num_samples()

    def data(self):
        return self._log.data()[self._rows]


def add_signal_logs(builder, ports, period):
    """Every port of ``ports`` ({name: output port}) into one Multiplexer and one VectorLogSink
    sampled every ``period`` (one publish event per sample, not one per signal: each sink's
    event costs about as much as a small system's update); returns {name: LoggedSignal}."""
    sizes = [port.size() for port in ports.values()]
    mux = builder.AddNamedSystem("log_mux", Multiplexer(sizes))
    for i, port in enumerate(ports.values()):
        builder.Connect(port, mux.get_input_port(i))
    sink = LogVectorOutput(mux.get_output_port(), builder, period)
    sink.set_name("log")
    out, start = {}, 0
    for name, size in zip(ports, sizes):
        out[name] = LoggedSignal(sink, slice(start, start + size))
        start += size
    return out


# The output a controller's motor torque comes from: ``control`` (a TDE controller, Drake's
# PidController), else ``actuation`` (Drake's InverseDynamicsController).
CONTROL_OUTPUTS = ("control", "actuation")


def _check_controller_ports(controller: System) -> System:
    """``controller`` if it has Drake's controller ports (inputs estimated_state and
    desired_state, optionally desired_acceleration; output control or actuation), else a
    TypeError naming what is missing."""
    need = (
        "inputs estimated_state [q; v], desired_state [q_r; v_r] (desired_acceleration "
        "optional) and output control"
    )
    for port in ("estimated_state", "desired_state"):
        if not controller.HasInputPort(port):
            raise TypeError(
                f"controller {controller.get_name()!r} has no input port {port!r}: it needs {need}"
            )
    if not any(controller.HasOutputPort(name) for name in CONTROL_OUTPUTS):
        raise TypeError(
            f"controller {controller.get_name()!r} has no output port 'control': it needs {need}"
        )
    return controller


def _check_arguments(controller, reference, plant_config, disturbance, sensor, period):
    """TypeError naming the argument of BuildClosedLoop that has the wrong kind."""
    if not isinstance(controller, (str, System)):
        raise TypeError(
            f"controller = {controller!r} must be a controller name (one of "
            f"{', '.join(CONTROLLERS)}) or a System"
        )
    if not callable(reference):
        raise TypeError(
            f"reference = {reference!r} must be a function f(builder, n) that adds "
            "the reference source and returns it"
        )
    if plant_config is not None and not isinstance(plant_config, PlantConfig):
        raise TypeError(
            f"plant_config = {type(plant_config).__name__} must be a PlantConfig "
            "(or None for the model card's arm)"
        )
    if disturbance is not None and not callable(disturbance):
        raise TypeError(
            f"disturbance = {disturbance!r} must be a function f(builder, n) "
            "returning an output port, or None"
        )
    if sensor is not None and not isinstance(sensor, SensorConfig):
        raise TypeError(
            f"sensor = {sensor!r} must be a SensorConfig (or None for perfect measurements)"
        )
    check_scalar("period", period, low=0.0)


def MakeController(run: RunSpec):
    """The TdeController of a resolved run (``scenario.resolve_run``), exactly as the scenario
    asks: its law and validated gains, the period, the TDE low-pass (``tde_qdd_cutoff_hz``)
    and, when the plant has a torque limit, the ``tau_applied`` input through which eq. (7)
    uses the clamped torque. The one construction of the run's controller: ``MakeClosedLoop``
    wires it into the simulated loop, the ``controller`` command answers a robot with it
    (``bridge.controller_node.TdeStep`` runs its parameters)."""
    from ..controllers import TdeController, controller_spec

    scenario = as_run(run).scenario
    return TdeController(
        controller_spec(run.controller).law,
        run.gains,
        run.num_joints,
        period=scenario.period,
        qdd_cutoff_hz=scenario.tde_qdd_cutoff_hz,
        tau_applied_input=len(scenario.plant.tau_max) > 0,
    )


def MakeClosedLoop(run: RunSpec, log: bool = True) -> ClosedLoop:
    """The ClosedLoop of a resolved run (``scenario.resolve_run``), as Drake's
    ``MakeHardwareStation(scenario)`` builds a station: its plant, reference, disturbance,
    sensor, period, loop delay and torque limit, and its controller (``MakeController``) with
    the run's validated gains (none of these re-read from a raw scenario).

    Args:
        run: the RunSpec.
        log: add VectorLogSinks at the controller rate.
    """
    station = MakeArmStation(run)
    reference = reference_factory(run.scenario.reference)
    return _assemble(station, MakeController(run), reference, log)
