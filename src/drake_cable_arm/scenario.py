"""Scenarios as data: a dataclass loaded from YAML with ``pydrake.common.yaml.yaml_load_typed``
(as drake/examples/hardware_sim does). The defaults below are the paper's simulation study
(section V) and live here only; the built-in YAML files of ``scenarios/`` override them.
"""

import dataclasses
import math
import os
import typing
from dataclasses import dataclass, field
from importlib import resources
from typing import Optional, Union

from pydrake.common.yaml import yaml_load, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from ._validation import check_scalar
from .closed_loop import SensorConfig
from .params import PlantConfig
from .sensors import encoder_counts


def default_simulator_config():
    """Fixed-step RK2 at 0.25 ms: within 1e-3 deg of a tight-tolerance run on this stiff cable
    in closed loop (benchmarks/speed.py measures it), and faster than RK3 with error control.
    Fixed-step RK3 at 0.5 ms or 1 ms is not: the TDE's double differentiation (8) amplifies
    its integration error."""
    return SimulatorConfig(integration_scheme="runge_kutta2", max_step_size=2.5e-4,
                           accuracy=1e-6, use_error_control=False)


@dataclass
class QuinticReference:
    """Table 1: a quintic per segment through the waypoints, at rest at each waypoint."""

    times: list[float] = field(default_factory=lambda: [0.0, 3.0, 7.0, 11.0, 15.0])
    waypoints_deg: list[list[float]] = field(default_factory=lambda: [
        [0.0, 30.0, -30.0, 30.0, 0.0], [0.0, 30.0, -30.0, 30.0, 0.0]])


@dataclass
class SinusoidReference:
    """q_r(t) = sum_j amplitudes_deg[j] sin(2 pi frequencies_hz[j] t), on every joint."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [20.0, 10.0])
    frequencies_hz: list[float] = field(default_factory=lambda: [0.1, 0.25])


@dataclass
class Disturbance:
    """tau_d = amplitude sin(2 pi frequency_hz t) N m on every joint (paper: sin(pi t))."""

    amplitude: float = 1.0
    frequency_hz: float = 0.5


@dataclass
class MetricsConfig:
    """Metric windows [start, end] in s, the convergence rule, and the figure phases.

    Convergence time: the first time from which |e| < convergence_threshold_deg holds for
    convergence_hold_s seconds (None: to the end of the run).
    """

    windows: list[list[float]] = field(default_factory=lambda: [[0.0, 15.0], [1.0, 15.0]])
    convergence_threshold_deg: float = 0.05
    convergence_hold_s: Optional[float] = None
    initial_phase: list[float] = field(default_factory=lambda: [0.0, 1.0])
    peak_phase: list[float] = field(default_factory=lambda: [6.0, 8.0])
    steady_phase: list[float] = field(default_factory=lambda: [12.0, 15.0])


FIGURE_KINDS = ("tracking", "errors", "inputs", "errors_initial", "errors_peak",
                "errors_steady")


@dataclass
class FigureSpec:
    """One figure: its kind (see FIGURE_KINDS) and the paper's figure number it reproduces
    (0: none)."""

    kind: str = "tracking"
    number: int = 0


def _paper_simulation_figures():
    return [FigureSpec(kind, number) for number, kind in enumerate(FIGURE_KINDS, start=1)]


@dataclass
class Scenario:
    """One study: what runs, for how long, and how it is judged."""

    name: str = "paper-simulation"
    description: str = "Simulation study, paper section V: Table 1 reference, tau_d = sin(pi t)"
    duration: float = 15.0
    reference: Union[QuinticReference, SinusoidReference] = field(
        default_factory=QuinticReference)
    disturbance: Disturbance = field(default_factory=Disturbance)
    # The study's arm is the planar 2R of the model card: its link model is identified from the
    # URDF's MultibodyPlant and checked against it (planar_2r.py), and runs ~1.4x faster.
    plant: PlantConfig = field(default_factory=lambda: PlantConfig(link_model="closed_form"))
    sensor: SensorConfig = field(default_factory=SensorConfig)
    gains: str = "paper-simulation"
    period: float = 1e-3
    simulator: SimulatorConfig = field(default_factory=default_simulator_config)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    figure_prefix: str = "sim"   # figure files: <prefix>_fig<number>_<kind>.png
    figures: list[FigureSpec] = field(default_factory=_paper_simulation_figures)
    paper_table: Optional[str] = None  # "table2" / "table3": the paper's numbers to print

    def validate(self):
        """Raises ValueError naming the first field that is out of range."""
        check_scalar("duration", self.duration, low=0.0)
        check_scalar("period", self.period, low=0.0, high=self.duration, high_open=False)
        for i, w in enumerate(self.metrics.windows):
            if len(w) != 2 or not w[0] < w[1]:
                raise ValueError(f"metrics.windows[{i}] = {w} must be [start, end] with "
                                 "start < end")
        check_scalar("metrics.convergence_threshold_deg",
                     self.metrics.convergence_threshold_deg, low=0.0)
        if self.metrics.convergence_hold_s is not None:
            check_scalar("metrics.convergence_hold_s", self.metrics.convergence_hold_s,
                         low=0.0)
        check_scalar("simulator.max_step_size", self.simulator.max_step_size, low=0.0)
        check_scalar("simulator.accuracy", self.simulator.accuracy, low=0.0)
        check_scalar("disturbance.amplitude", self.disturbance.amplitude)
        for i, fig in enumerate(self.figures):
            if fig.kind not in FIGURE_KINDS:
                raise ValueError(f"figures[{i}].kind = {fig.kind!r} is unknown: choose one of "
                                 f"{', '.join(FIGURE_KINDS)}")
        if self.sensor.encoder_resolution_deg is not None:
            encoder_counts(self.sensor.encoder_resolution_deg)
        if self.sensor.velocity_cutoff_hz is not None:
            check_scalar("sensor.velocity_cutoff_hz", self.sensor.velocity_cutoff_hz, low=0.0)
        ref = self.reference
        if isinstance(ref, SinusoidReference):
            if len(ref.amplitudes_deg) != len(ref.frequencies_hz) or not ref.amplitudes_deg:
                raise ValueError(
                    f"reference.amplitudes_deg ({len(ref.amplitudes_deg)} values) and "
                    f"reference.frequencies_hz ({len(ref.frequencies_hz)} values) must be "
                    "non-empty and of the same length")
        else:
            for i, row in enumerate(ref.waypoints_deg):
                if len(row) != len(ref.times):
                    raise ValueError(f"reference.waypoints_deg[{i}] has {len(row)} values but "
                                     f"reference.times has {len(ref.times)}")
        check_scalar("disturbance.frequency_hz", self.disturbance.frequency_hz, low=0.0,
                      low_open=False)
        return self


BUILTIN = ("paper-simulation", "paper-experiment-1", "paper-experiment-2")


def builtin_path(name):
    return str(resources.files("drake_cable_arm.scenarios").joinpath(f"{name}.yaml"))


def load_scenario(name_or_path) -> Scenario:
    """A built-in scenario by name, or a YAML file (unknown keys and wrong types refused)."""
    if name_or_path in BUILTIN:
        path = builtin_path(name_or_path)
    elif str(name_or_path).endswith((".yaml", ".yml")):
        path = str(name_or_path)
        if not os.path.isfile(path):
            raise ValueError(f"scenario file {path!r} does not exist")
    else:
        raise ValueError(f"scenario = {name_or_path!r} is unknown: choose one of "
                         f"{', '.join(BUILTIN)} or give a .yaml file")
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=path, defaults=Scenario())
    except (RuntimeError, ValueError, TypeError) as err:
        where = _find_wrong_type(Scenario, yaml_load(filename=path))
        raise ValueError(f"scenario file {path!r}: {where or err}") from None
    return scenario.validate()


def _find_wrong_type(schema, data, path=""):
    """The first ``key = value`` of ``data`` whose type the schema refuses, described; None
    when none is found (Drake's own message then stands)."""
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin is Union:
        if data is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:
            return _find_wrong_type(options[0], data, path)
        return None  # a tagged variant: Drake checks the tag
    if origin is list:
        if not isinstance(data, list):
            return f"{path} = {data!r} must be a list"
        for i, item in enumerate(data):
            found = _find_wrong_type(args[0], item, f"{path}[{i}]")
            if found:
                return found
        return None
    fields = _schema_fields(schema)
    if fields is not None:
        if not isinstance(data, dict):
            return f"{path or 'the file'} = {data!r} must be a mapping of {sorted(fields)}"
        for key, value in data.items():
            if key in fields:
                found = _find_wrong_type(fields[key], value, f"{path}.{key}" if path else key)
                if found:
                    return found
        return None
    if schema is float and (isinstance(data, bool) or not isinstance(data, (int, float))):
        return f"{path} = {data!r} must be a number"
    if schema is int and (isinstance(data, bool) or not isinstance(data, int)):
        return f"{path} = {data!r} must be a whole number"
    if schema is bool and not isinstance(data, bool):
        return f"{path} = {data!r} must be true or false"
    if schema is str and not isinstance(data, str):
        return f"{path} = {data!r} must be a string"
    return None


def _schema_fields(schema):
    """{name: type} of a dataclass or of a pydrake struct (its __fields__), else None."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    if hasattr(schema, "__fields__"):
        return {f.name: f.type for f in schema.__fields__}
    return None


def reference_factory(reference):
    """``f(builder, n)`` adding the source of a QuinticReference or SinusoidReference."""
    from .references import AddQuinticReference, AddSumOfSinesReference
    if isinstance(reference, QuinticReference):
        def add(builder, n):
            rows = reference.waypoints_deg
            if len(rows) == 1:
                rows = rows * n
            if len(rows) != n:
                raise ValueError(f"reference.waypoints_deg has {len(rows)} rows but the arm "
                                 f"has {n} joints")
            return AddQuinticReference(builder, reference.times,
                                       [[math.radians(x) for x in row] for row in rows])
        return add

    def add(builder, n):
        return AddSumOfSinesReference(
            builder, [math.radians(a) for a in reference.amplitudes_deg],
            [2.0 * math.pi * f for f in reference.frequencies_hz], n)
    return add


def disturbance_factory(disturbance: Disturbance):
    """``f(builder, n)`` adding tau_d = A sin(2 pi f t), or None when A = 0."""
    if disturbance.amplitude == 0.0:
        return None
    from pydrake.systems.primitives import Sine

    def add(builder, n):
        sine = builder.AddNamedSystem("disturbance", Sine(
            disturbance.amplitude, 2.0 * math.pi * disturbance.frequency_hz, 0.0, n))
        return sine.get_output_port(0)
    return add
