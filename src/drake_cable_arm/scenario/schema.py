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

from .._validation import check_scalar
from ..plant.params import PlantConfig

# The longest run allowed, s: 2.8 h of simulated time, ~13 min of wall time and ~1.4 GB of
# logs at the 1 kHz controller rate. Longer is refused (1e300 would run for ever and fill
# the memory); MAX_SAMPLES bounds the log size when the period is shorter.
MAX_DURATION = 1.0e4
MAX_SAMPLES = 10_000_000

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


def encoder_counts(resolution_deg: float) -> int:
    """Counts per revolution of an encoder of ``resolution_deg``; ValueError unless 360 /
    resolution is a whole number."""
    check_scalar(
        "sensor.encoder_resolution_deg",
        resolution_deg,
        low=MIN_ENCODER_RESOLUTION_DEG,
        high=360.0,
        low_open=False,
        high_open=False,
    )
    counts = 360.0 / resolution_deg
    if abs(counts - round(counts)) > 1e-6 * counts:
        raise ValueError(
            f"sensor.encoder_resolution_deg = {resolution_deg:g} is not allowed: "
            "360 / resolution must be a whole number of counts per revolution"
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


@dataclass
class QuinticReference:
    """Table 1: a quintic per segment through the waypoints, at rest at each waypoint."""

    times: list[float] = field(default_factory=lambda: [0.0, 3.0, 7.0, 11.0, 15.0])
    waypoints_deg: list[list[float]] = field(
        default_factory=lambda: [[0.0, 30.0, -30.0, 30.0, 0.0], [0.0, 30.0, -30.0, 30.0, 0.0]]
    )


@dataclass
class SinusoidReference:
    """q_r(t) = sum_j amplitudes_deg[j] sin(2 pi frequencies_hz[j] t), on every joint."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [20.0, 10.0])
    frequencies_hz: list[float] = field(default_factory=lambda: [0.1, 0.25])


@dataclass
class JointSinusoidReference:
    """Per joint i: q_r,i(t) = amplitudes_deg[i] sin(2 pi frequencies_hz[i] t + phases_deg[i])
    (each list one value per joint, or one value for every joint)."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [20.0, 10.0])
    frequencies_hz: list[float] = field(default_factory=lambda: [0.1, 0.25])
    phases_deg: list[float] = field(default_factory=lambda: [0.0])


@dataclass
class StepReference:
    """A smoothed step per joint: q_r,i rests at initial_deg[i] until start_s[i], then follows
    the rest-to-rest quintic to final_deg[i] in rise_time_s (lists per joint, or one value for
    every joint). Settling time and overshoot are reported for it."""

    initial_deg: list[float] = field(default_factory=lambda: [0.0])
    final_deg: list[float] = field(default_factory=lambda: [30.0])
    start_s: list[float] = field(default_factory=lambda: [0.5])
    rise_time_s: float = 0.5


@dataclass
class ChirpReference:
    """A linear chirp per joint: q_r,i(t) = amplitudes_deg[i] sin(phi(t)), the frequency
    phi'(t) / 2 pi sweeping from start_hz to end_hz over [0, sweep_s], then staying at end_hz."""

    amplitudes_deg: list[float] = field(default_factory=lambda: [10.0])
    start_hz: float = 0.1
    end_hz: float = 2.0
    sweep_s: float = 10.0


REFERENCES = Union[
    QuinticReference, SinusoidReference, JointSinusoidReference, StepReference, ChirpReference
]


@dataclass
class Disturbance:
    """tau_d = amplitude sin(2 pi frequency_hz t) N m on every joint (paper: sin(pi t))."""

    amplitude: float = 1.0
    frequency_hz: float = 0.5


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

    def validate(self):
        """Raises ValueError naming the first field that is out of range, by its YAML path."""
        check_name(self.name)
        check_scalar("period", self.period, low=0.0)
        check_scalar("duration", self.duration, low=0.0, high=MAX_DURATION, high_open=False)
        if self.duration < self.period:
            raise ValueError(
                f"duration = {self.duration:g} s is shorter than one controller "
                f"period (period = {self.period:g} s)"
            )
        if self.duration / self.period > MAX_SAMPLES:
            raise ValueError(
                f"duration / period = {self.duration / self.period:.3g} samples "
                f"is too many: at most {MAX_SAMPLES:.0e} (the logs hold every "
                "sample in memory)"
            )
        check_simulator(self.simulator)
        self.plant.check("plant")
        for i, w in enumerate(self.metrics.windows):
            if len(w) != 2 or not all(map(math.isfinite, w)) or not w[0] < w[1]:
                raise ValueError(
                    f"metrics.windows[{i}] = {w} must be [start, end] with start < end"
                )
        for phase in ("initial_phase", "peak_phase", "steady_phase"):
            w = getattr(self.metrics, phase)
            if len(w) != 2 or not all(map(math.isfinite, w)) or not w[0] < w[1]:
                raise ValueError(
                    f"metrics.{phase} = {w} must be [start, end] with start < end, both finite"
                )
        for i, fig in enumerate(self.figures):
            if fig.number < 0:
                raise ValueError(f"figures[{i}].number = {fig.number} must be >= 0")
        check_scalar(
            "metrics.convergence_threshold_deg", self.metrics.convergence_threshold_deg, low=0.0
        )
        if self.metrics.convergence_hold_s is not None:
            check_scalar("metrics.convergence_hold_s", self.metrics.convergence_hold_s, low=0.0)
        check_scalar("disturbance.amplitude", self.disturbance.amplitude)
        for i, fig in enumerate(self.figures):
            if fig.kind not in FIGURE_KINDS:
                raise ValueError(
                    f"figures[{i}].kind = {fig.kind!r} is unknown: choose one of "
                    f"{', '.join(FIGURE_KINDS)}"
                )
        if self.sensor.encoder_resolution_deg is not None:
            encoder_counts(self.sensor.encoder_resolution_deg)
        if self.sensor.velocity_cutoff_hz is not None:
            check_scalar("sensor.velocity_cutoff_hz", self.sensor.velocity_cutoff_hz, low=0.0)
            if self.sensor.encoder_resolution_deg is None:
                raise ValueError(
                    f"sensor.velocity_cutoff_hz = {self.sensor.velocity_cutoff_hz:g} needs "
                    "sensor.encoder_resolution_deg: the low-pass filters the encoder's "
                    "velocity estimate, and without encoders the controller reads v exactly"
                )
        ref = self.reference
        if isinstance(ref, SinusoidReference):
            if len(ref.amplitudes_deg) != len(ref.frequencies_hz) or not ref.amplitudes_deg:
                raise ValueError(
                    f"reference.amplitudes_deg ({len(ref.amplitudes_deg)} values) and "
                    f"reference.frequencies_hz ({len(ref.frequencies_hz)} values) must be "
                    "non-empty and of the same length"
                )
            _check_list("reference.amplitudes_deg", ref.amplitudes_deg)
            _check_list("reference.frequencies_hz", ref.frequencies_hz, low=0.0, low_open=False)
        elif isinstance(ref, QuinticReference):
            _check_list("reference.times", ref.times)
            if len(ref.times) < 2 or not all(a < b for a, b in zip(ref.times, ref.times[1:])):
                raise ValueError(
                    f"reference.times = {ref.times} must hold at least two "
                    "strictly increasing break times"
                )
            for i, row in enumerate(ref.waypoints_deg):
                _check_list(f"reference.waypoints_deg[{i}]", row)
            for i, row in enumerate(ref.waypoints_deg):
                if len(row) != len(ref.times):
                    raise ValueError(
                        f"reference.waypoints_deg[{i}] has {len(row)} values but "
                        f"reference.times has {len(ref.times)}"
                    )
        if self.paper_table not in PAPER_TABLES:
            raise ValueError(
                f"paper_table = {self.paper_table!r} is unknown: choose one of "
                f"{', '.join(str(t) for t in PAPER_TABLES)}"
            )
        check_scalar(
            "disturbance.frequency_hz", self.disturbance.frequency_hz, low=0.0, low_open=False
        )
        _check_list(
            "sensor.noise_std_deg", self.sensor.noise_std_deg, low=0.0, low_open=False, empty=True
        )
        _check_list("plant.tau_max", self.plant.tau_max, low=0.0, empty=True)
        if self.delay_samples < 0:
            raise ValueError(
                f"delay_samples = {self.delay_samples} is outside the allowed "
                "range [0, inf): a whole number of samples"
            )
        if not 0 <= self.seed < 2**32:
            raise ValueError(f"seed = {self.seed} is outside the allowed range [0, 2^32)")
        if self.tde_qdd_cutoff_hz is not None:
            check_scalar("tde_qdd_cutoff_hz", self.tde_qdd_cutoff_hz, low=0.0)
        check_scalar(
            "metrics.convergence_start_s", self.metrics.convergence_start_s, low=0.0, low_open=False
        )
        check_scalar(
            "metrics.settling_band_pct", self.metrics.settling_band_pct, low=0.0, high=100.0
        )
        if isinstance(ref, JointSinusoidReference):
            _check_list("reference.amplitudes_deg", ref.amplitudes_deg)
            _check_list("reference.frequencies_hz", ref.frequencies_hz, low=0.0, low_open=False)
            _check_list("reference.phases_deg", ref.phases_deg)
        elif isinstance(ref, StepReference):
            _check_list("reference.initial_deg", ref.initial_deg)
            _check_list("reference.final_deg", ref.final_deg)
            _check_list("reference.start_s", ref.start_s, low=0.0, low_open=False)
            check_scalar("reference.rise_time_s", ref.rise_time_s, low=0.0)
        elif isinstance(ref, ChirpReference):
            _check_list("reference.amplitudes_deg", ref.amplitudes_deg)
            check_scalar("reference.start_hz", ref.start_hz, low=0.0, low_open=False)
            check_scalar("reference.end_hz", ref.end_hz, low=0.0, low_open=False)
            check_scalar("reference.sweep_s", ref.sweep_s, low=0.0)
        return self


def _check_list(name, values, empty=False, **limits):
    """Every entry of a per-joint list in range (keyword arguments of check_scalar); ValueError
    naming ``name[i]``, or ``name`` when it is empty and ``empty`` is False."""
    if not values and not empty:
        raise ValueError(f"{name} = [] must hold one value per joint or one for every joint")
    for i, x in enumerate(values):
        check_scalar(f"{name}[{i}]", x, **limits)


def check_name(name):
    """A scenario's name names its output folder: a plain file name (letters, digits, ``-``,
    ``_``, ``.``, not starting with ``.`` or ``-``, at most 64 characters), never a path."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ValueError(
            f"name = {name!r} is not allowed: it names the output folder, so it "
            "must be 1-64 letters, digits, '-', '_' or '.', not starting with "
            "'.' or '-' (no '/')"
        )
    return name


def check_simulator(config: SimulatorConfig, where="simulator"):
    """Refuses what Drake's Simulator would fail on late, or inside C++."""
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise ValueError(
            f"{where}.integration_scheme = {config.integration_scheme!r} is "
            f"unknown: choose one of {', '.join(schemes)}"
        )
    if config.integration_scheme == "runge_kutta5" and not config.use_error_control:
        raise ValueError(
            f"{where}.integration_scheme = 'runge_kutta5' needs "
            f"{where}.use_error_control: true (Drake's fixed-step RK5 crashes)"
        )
    check_scalar(f"{where}.max_step_size", config.max_step_size, low=0.0)
    check_scalar(f"{where}.accuracy", config.accuracy, low=0.0)
    check_scalar(
        f"{where}.target_realtime_rate", config.target_realtime_rate, low=0.0, low_open=False
    )
    if config.start_time != 0.0:
        raise ValueError(
            f"{where}.start_time = {config.start_time!r} is not supported: runs "
            "start at t = 0 (leave it out, or set 0)"
        )
