"""Scenarios as data: dataclasses loaded from YAML with ``pydrake.common.yaml.yaml_load_typed``
(as drake/examples/hardware_sim does). The defaults below are the paper's simulation study
(section V) and live here only; the built-in YAML files of ``builtin/`` override them.

This module is configuration only: it imports nothing that builds a Drake system, so loading
a scenario file never imports the plant, the controllers or ``pydrake.multibody``.
"""

import math
import re
from dataclasses import dataclass, field
from typing import Optional, Union

from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from .._validation import MAX_DELAY_SAMPLES, check_scalar
from ..errors import ConfigError
from ..plant.params import PlantConfig

# The longest run allowed, s: 2.8 h of simulated time, ~13 min of wall time and ~1.4 GB of
# logs at the 1 kHz controller rate. Longer is refused (1e300 would run for ever and fill
# the memory); MAX_SAMPLES bounds the log size when the period is shorter.
MAX_DURATION = 1.0e4
MAX_SAMPLES = 10_000_000
# Lists whose length multiplies work (metrics and their table columns, figures drawn).
MAX_WINDOWS = 32
MAX_FIGURES = 64

# The finest encoder: 360 / 1e-6 = 3.6e8 counts per revolution (RotaryEncoders counts in an
# int; 1e-12 deg would overflow it).
MIN_ENCODER_RESOLUTION_DEG = 1e-6

NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")


def default_simulator_config():
    """Fixed-step RK2 at 0.25 ms: within 1e-3 deg of a tight-tolerance run on this stiff cable
    in closed loop (benchmarks/speed.py measures it), and faster than RK3 with error control.
    Fixed-step RK3 at 0.5 ms or 1 ms is not: the TDE's double differentiation (8) amplifies
    its integration error."""
    return SimulatorConfig(
        integration_scheme="runge_kutta2",
        max_step_size=2.5e-4,
        accuracy=1e-6,
        use_error_control=False,
    )


def encoder_counts(resolution_deg: float, where="sensor.encoder_resolution_deg") -> int:
    """Counts per revolution of an encoder of ``resolution_deg``; ConfigError unless 360 /
    resolution is a whole number."""
    check_scalar(
        where,
        resolution_deg,
        low=MIN_ENCODER_RESOLUTION_DEG,
        high=360.0,
        low_open=False,
        high_open=False,
    )
    counts = 360.0 / resolution_deg
    if abs(counts - round(counts)) > 1e-6 * counts:
        raise ConfigError(
            f"{where} = {resolution_deg:g} is not allowed: "
            "360 / resolution must be a whole number of counts per revolution",
            path=where,
        )
    return int(round(counts))


@dataclass
class SensorConfig:
    """Encoder model (experiments): resolution in degrees (None: perfect q and q_d), and the
    optional low-pass cut-off of the velocity estimate in Hz (None: off)."""

    encoder_resolution_deg: Optional[float] = None
    velocity_cutoff_hz: Optional[float] = None
    # Zero-mean Gaussian noise on the measured angle at every sample, before quantisation,
    # standard deviation in degrees per joint (one value: every joint; empty: none), drawn
    # from the scenario's ``seed``.
    noise_std_deg: list[float] = field(default_factory=list)

    def check(self, where="sensor"):
        """ConfigError naming ``<where>.<field>`` for a value out of range."""
        if self.encoder_resolution_deg is not None:
            encoder_counts(self.encoder_resolution_deg, f"{where}.encoder_resolution_deg")
        if self.velocity_cutoff_hz is not None:
            check_scalar(f"{where}.velocity_cutoff_hz", self.velocity_cutoff_hz, low=0.0)
            if self.encoder_resolution_deg is None:
                raise ConfigError(
                    f"{where}.velocity_cutoff_hz = {self.velocity_cutoff_hz:g} needs "
                    f"{where}.encoder_resolution_deg: the low-pass filters the encoder's "
                    "velocity estimate, and without encoders the controller reads v exactly",
                    path=f"{where}.velocity_cutoff_hz",
                )
        _check_list(
            f"{where}.noise_std_deg", self.noise_std_deg, low=0.0, low_open=False, empty=True
        )


@dataclass
class QuinticReference:
    """Table 1: a quintic per segment through the waypoints, at rest at each waypoint."""

    times: list[float] = field(default_factory=lambda: [0.0, 3.0, 7.0, 11.0, 15.0])
    waypoints_deg: list[list[float]] = field(
        default_factory=lambda: [[0.0, 30.0, -30.0, 30.0, 0.0], [0.0, 30.0, -30.0, 30.0, 0.0]]
    )

    def check(self, where="reference"):
        _check_list(f"{where}.times", self.times)
        if len(self.times) < 2 or not all(a < b for a, b in zip(self.times, self.times[1:])):
            raise ConfigError(
                f"{where}.times = {self.times} must hold at least two "
                "strictly increasing break times",
                path=f"{where}.times",
            )
        if not self.waypoints_deg:
            raise ConfigError(
                f"{where}.waypoints_deg = [] must hold one row per joint",
                path=f"{where}.waypoints_deg",
            )
        for i, row in enumerate(self.waypoints_deg):
            _check_list(f"{where}.waypoints_deg[{i}]", row)
            if len(row) != len(self.times):
                raise ConfigError(
                    f"{where}.waypoints_deg[{i}] has {len(row)} values but "
                    f"{where}.times has {len(self.times)}",
                    path=f"{where}.waypoints_deg[{i}]",
                )


@dataclass
class SinusoidReference:
    """q_r(t) = sum_j amplitudes_deg[j] sin(2 pi frequencies_hz[j] t), on every joint."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [20.0, 10.0])
    frequencies_hz: list[float] = field(default_factory=lambda: [0.1, 0.25])

    def check(self, where="reference"):
        if len(self.amplitudes_deg) != len(self.frequencies_hz) or not self.amplitudes_deg:
            raise ConfigError(
                f"{where}.amplitudes_deg ({len(self.amplitudes_deg)} values) and "
                f"{where}.frequencies_hz ({len(self.frequencies_hz)} values) must be "
                "non-empty and of the same length",
                path=f"{where}.amplitudes_deg",
            )
        _check_list(f"{where}.amplitudes_deg", self.amplitudes_deg)
        _check_list(f"{where}.frequencies_hz", self.frequencies_hz, low=0.0, low_open=False)


@dataclass
class JointSinusoidReference:
    """Per joint i: q_r,i(t) = amplitudes_deg[i] sin(2 pi frequencies_hz[i] t + phases_deg[i])
    (each list one value per joint, or one value for every joint)."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [20.0, 10.0])
    frequencies_hz: list[float] = field(default_factory=lambda: [0.1, 0.25])
    phases_deg: list[float] = field(default_factory=lambda: [0.0])

    def check(self, where="reference"):
        _check_list(f"{where}.amplitudes_deg", self.amplitudes_deg)
        _check_list(f"{where}.frequencies_hz", self.frequencies_hz, low=0.0, low_open=False)
        _check_list(f"{where}.phases_deg", self.phases_deg)


@dataclass
class StepReference:
    """A smoothed step per joint: q_r,i rests at initial_deg[i] until start_s[i], then follows
    the rest-to-rest quintic to final_deg[i] in rise_time_s (lists per joint, or one value for
    every joint). Settling time and overshoot are reported for it."""

    initial_deg: list[float] = field(default_factory=lambda: [0.0])
    final_deg: list[float] = field(default_factory=lambda: [30.0])
    start_s: list[float] = field(default_factory=lambda: [0.5])
    rise_time_s: float = 0.5

    def check(self, where="reference"):
        _check_list(f"{where}.initial_deg", self.initial_deg)
        _check_list(f"{where}.final_deg", self.final_deg)
        _check_list(f"{where}.start_s", self.start_s, low=0.0, low_open=False)
        check_scalar(f"{where}.rise_time_s", self.rise_time_s, low=0.0)


@dataclass
class ChirpReference:
    """A linear chirp per joint: q_r,i(t) = amplitudes_deg[i] sin(phi(t)), the frequency
    phi'(t) / 2 pi sweeping from start_hz to end_hz over [0, sweep_s], then staying at end_hz."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [10.0])
    start_hz: float = 0.1
    end_hz: float = 2.0
    sweep_s: float = 10.0

    def check(self, where="reference"):
        _check_list(f"{where}.amplitudes_deg", self.amplitudes_deg)
        check_scalar(f"{where}.start_hz", self.start_hz, low=0.0, low_open=False)
        check_scalar(f"{where}.end_hz", self.end_hz, low=0.0, low_open=False)
        check_scalar(f"{where}.sweep_s", self.sweep_s, low=0.0)


REFERENCES = Union[
    QuinticReference, SinusoidReference, JointSinusoidReference, StepReference, ChirpReference
]


@dataclass
class Disturbance:
    """tau_d = amplitude sin(2 pi frequency_hz t) N m on every joint (paper: sin(pi t))."""

    amplitude: float = 1.0
    frequency_hz: float = 0.5

    def check(self, where="disturbance"):
        check_scalar(f"{where}.amplitude", self.amplitude)
        check_scalar(f"{where}.frequency_hz", self.frequency_hz, low=0.0, low_open=False)


@dataclass
class MetricsConfig:
    """Metric windows [start, end] in s, the convergence rule, and the figure phases.

    Convergence time: the first time t >= convergence_start_s from which
    |e| < convergence_threshold_deg holds for convergence_hold_s seconds (None: to the end of
    the run).
    """

    windows: list[list[float]] = field(default_factory=lambda: [[0.0, 15.0], [1.0, 15.0]])
    convergence_threshold_deg: float = 0.05
    convergence_hold_s: Optional[float] = None
    # Convergence (and a step's settling) is timed from this time on, s (e.g. a step's start).
    convergence_start_s: float = 0.0
    # A step reference settles when |q - final| stays within this % of the step size.
    settling_band_pct: float = 2.0
    initial_phase: list[float] = field(default_factory=lambda: [0.0, 1.0])
    peak_phase: list[float] = field(default_factory=lambda: [6.0, 8.0])
    steady_phase: list[float] = field(default_factory=lambda: [12.0, 15.0])

    def check(self, where="metrics"):
        if not self.windows:
            raise ConfigError(
                f"{where}.windows = [] must hold at least one [start, end]", path=f"{where}.windows"
            )
        if len(self.windows) > MAX_WINDOWS:
            raise ConfigError(
                f"{where}.windows holds {len(self.windows)} windows: at most {MAX_WINDOWS} "
                f"(1 to {MAX_WINDOWS} [start, end] pairs)",
                path=f"{where}.windows",
            )
        for i, w in enumerate(self.windows):
            if len(w) != 2 or not all(map(math.isfinite, w)) or not w[0] < w[1]:
                raise ConfigError(
                    f"{where}.windows[{i}] = {w} must be [start, end] with start < end",
                    path=f"{where}.windows[{i}]",
                )
        for phase in ("initial_phase", "peak_phase", "steady_phase"):
            w = getattr(self, phase)
            if len(w) != 2 or not all(map(math.isfinite, w)) or not w[0] < w[1]:
                raise ConfigError(
                    f"{where}.{phase} = {w} must be [start, end] with start < end, both finite",
                    path=f"{where}.{phase}",
                )
        check_scalar(f"{where}.convergence_threshold_deg", self.convergence_threshold_deg, low=0.0)
        if self.convergence_hold_s is not None:
            check_scalar(f"{where}.convergence_hold_s", self.convergence_hold_s, low=0.0)
        check_scalar(
            f"{where}.convergence_start_s", self.convergence_start_s, low=0.0, low_open=False
        )
        check_scalar(f"{where}.settling_band_pct", self.settling_band_pct, low=0.0, high=100.0)


PAPER_FIGURE_KINDS = (
    "tracking",
    "errors",
    "inputs",
    "errors_initial",
    "errors_peak",
    "errors_steady",
)  # the simulation study's Figs. 1-6, in order
# s, H_hat of eqs. 7-8, and the TDE error H_true - H_hat
FIGURE_KINDS = PAPER_FIGURE_KINDS + ("sliding", "tde_estimate", "tde_error")


@dataclass
class FigureSpec:
    """One figure: its kind (see FIGURE_KINDS) and the paper's figure number it reproduces
    (0: none)."""

    kind: str = "tracking"
    number: int = 0

    def check(self, where="figures[0]"):
        if self.kind not in FIGURE_KINDS:
            raise ConfigError(
                f"{where}.kind = {self.kind!r} is unknown: choose one of {', '.join(FIGURE_KINDS)}",
                path=f"{where}.kind",
            )
        if self.number < 0:
            raise ConfigError(
                f"{where}.number = {self.number} must be >= 0", path=f"{where}.number"
            )


def _paper_simulation_figures():
    return [FigureSpec(kind, number) for number, kind in enumerate(PAPER_FIGURE_KINDS, start=1)] + [
        FigureSpec("sliding"),
        FigureSpec("tde_estimate"),
        FigureSpec("tde_error"),
    ]


PAPER_TABLES = (None, "simulation", "table2", "table3")


# Gains as data (controllers.gains reads them): a preset name or a gains file (.yaml, relative to
# the scenario file's folder) for every controller, or per controller name one of those or a
# mapping of gain fields over the gains dataclass's defaults (or over the preset named by its
# key ``preset``), e.g.
#     gains: {cnftsm_sta: {preset: paper-experiment, k4: [6.0]}, sm_sta: paper-experiment}
# A controller the mapping does not list runs its gains dataclass's defaults. (The union lists
# the mapping first: pydrake's yaml then reads an untagged string and a mapping alike.)
GainValue = Union[list[float], float, int, str]
GainsMapping = dict[str, GainValue]
ScenarioGains = Union[dict[str, Union[GainsMapping, str]], str]


@dataclass
class Scenario:
    """One study: what runs, for how long, and how it is judged."""

    name: str = "paper-simulation"
    description: str = "Simulation study, paper section V: Table 1 reference, tau_d = sin(pi t)"
    duration: float = 15.0
    reference: REFERENCES = field(default_factory=QuinticReference)
    disturbance: Disturbance = field(default_factory=Disturbance)
    # link_model "auto": the planar 2R arm of the paper's study gets the closed form identified
    # from the URDF's MultibodyPlant (planar_2r.py, ~1.4x faster); any other arm the MultibodyPlant.
    plant: PlantConfig = field(default_factory=PlantConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    gains: ScenarioGains = "paper-simulation"
    period: float = 1e-3
    simulator: SimulatorConfig = field(default_factory=default_simulator_config)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    figure_prefix: str = "sim"  # figure files: <prefix>_fig<number>_<kind>.png
    figures: list[FigureSpec] = field(default_factory=_paper_simulation_figures)
    # The paper result this scenario reproduces, printed beside ours: "simulation" (section
    # V-B, in words), "table2" (experiment one) or "table3" (change against the table2 run).
    paper_table: Optional[str] = None
    # The realistic loop (all off by default): the seed of every random draw (sensor noise),
    # the loop delay in whole samples (tau_m computed at t_k is applied at t_k+d), and the
    # cut-off in Hz of a first-order low-pass on the TDE's acceleration estimate (8) (None:
    # off). The torque limit is plant.tau_max.
    seed: int = 0
    delay_samples: int = 0
    tde_qdd_cutoff_hz: Optional[float] = None

    def checks(self):
        """The independent checks of this scenario, one per part (name, figure_prefix, timing,
        simulator, plant, plant.tau_max, reference, disturbance, sensor, metrics, each figure,
        loop, figures): each raises a ConfigError naming the first field out of range in its
        part by its YAML path."""
        return (
            [
                lambda: check_name(self.name),
                lambda: check_name(self.figure_prefix, "figure_prefix", "the figure files"),
                self._check_timing,
                lambda: check_simulator(self.simulator),
                lambda: self.plant.check("plant"),
                lambda: _check_list("plant.tau_max", self.plant.tau_max, low=0.0, empty=True),
                lambda: self.reference.check("reference"),
                lambda: self.disturbance.check("disturbance"),
                lambda: self.sensor.check("sensor"),
                lambda: self.metrics.check("metrics"),
            ]
            + [
                lambda i=i, fig=fig: fig.check(f"figures[{i}]")
                for i, fig in enumerate(self.figures)
            ]
            + [self._check_loop, self._check_figures]
        )

    def errors(self) -> list:
        """Every ConfigError of this scenario, one per part (see ``checks``)."""
        found = []
        for check in self.checks():
            try:
                check()
            except ConfigError as err:
                found.append(err)
        return found

    def validate(self):
        """Returns self, or raises the first ConfigError of ``errors()``."""
        for check in self.checks():
            check()
        return self

    def _check_timing(self):
        check_scalar("period", self.period, low=0.0)
        check_scalar("duration", self.duration, low=0.0, high=MAX_DURATION, high_open=False)
        if self.duration < self.period:
            raise ConfigError(
                f"duration = {self.duration:g} s is shorter than one controller "
                f"period (period = {self.period:g} s)",
                path="duration",
            )
        if self.duration / self.period > MAX_SAMPLES:
            raise ConfigError(
                f"duration / period = {self.duration / self.period:.3g} samples "
                f"is too many: at most {MAX_SAMPLES:.0e} (the logs hold every "
                "sample in memory)",
                path="duration",
            )

    def _check_figures(self):
        if len(self.figures) > MAX_FIGURES:
            raise ConfigError(
                f"figures holds {len(self.figures)} figures: at most {MAX_FIGURES} "
                f"(0 to {MAX_FIGURES})",
                path="figures",
            )

    def _check_loop(self):
        if self.paper_table not in PAPER_TABLES:
            raise ConfigError(
                f"paper_table = {self.paper_table!r} is unknown: choose one of "
                f"{', '.join(str(t) for t in PAPER_TABLES)}",
                path="paper_table",
            )
        if not 0 <= self.delay_samples <= MAX_DELAY_SAMPLES:
            raise ConfigError(
                f"delay_samples = {self.delay_samples} is outside the allowed range "
                f"[0, {MAX_DELAY_SAMPLES}]: a whole number of samples (the loop holds each "
                "delayed torque in memory)",
                path="delay_samples",
            )
        if not 0 <= self.seed < 2**32:
            raise ConfigError(
                f"seed = {self.seed} is outside the allowed range [0, 2^32)", path="seed"
            )
        if self.tde_qdd_cutoff_hz is not None:
            check_scalar("tde_qdd_cutoff_hz", self.tde_qdd_cutoff_hz, low=0.0)


def _check_list(name, values, empty=False, **limits):
    """Every entry of a per-joint list in range (keyword arguments of check_scalar); ValueError
    naming ``name[i]``, or ``name`` when it is empty and ``empty`` is False."""
    if not values and not empty:
        raise ConfigError(
            f"{name} = [] must hold one value per joint or one for every joint", path=name
        )
    for i, x in enumerate(values):
        check_scalar(f"{name}[{i}]", x, **limits)


def check_name(name, field="name", names="the output folder"):
    """A scenario's name names its output folder (its ``figure_prefix`` its figure files): a
    plain file name (letters, digits, ``-``, ``_``, ``.``, not starting with ``.`` or ``-``, at
    most 64 characters), never a path."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        shown = repr(name) if not isinstance(name, str) or len(name) <= 70 else repr(name[:67])
        raise ConfigError(
            f"{field} = {shown} is not allowed: it names {names}, so it "
            "must be 1-64 letters, digits, '-', '_' or '.', not starting with "
            "'.' or '-' (no '/')",
            path=field,
        )
    return name


def check_simulator(config: SimulatorConfig, where="simulator"):
    """Refuses what Drake's Simulator would fail on late, or inside C++."""
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise ConfigError(
            f"{where}.integration_scheme = {config.integration_scheme!r} is "
            f"unknown: choose one of {', '.join(schemes)}",
            path=f"{where}.integration_scheme",
        )
    if config.integration_scheme == "runge_kutta5" and not config.use_error_control:
        raise ConfigError(
            f"{where}.integration_scheme = 'runge_kutta5' needs "
            f"{where}.use_error_control: true (Drake's fixed-step RK5 crashes)",
            path=f"{where}.integration_scheme",
        )
    check_scalar(f"{where}.max_step_size", config.max_step_size, low=0.0)
    check_scalar(f"{where}.accuracy", config.accuracy, low=0.0)
    check_scalar(
        f"{where}.target_realtime_rate", config.target_realtime_rate, low=0.0, low_open=False
    )
    if config.start_time != 0.0:
        raise ConfigError(
            f"{where}.start_time = {config.start_time!r} is not supported: runs "
            "start at t = 0 (leave it out, or set 0)",
            path=f"{where}.start_time",
        )
