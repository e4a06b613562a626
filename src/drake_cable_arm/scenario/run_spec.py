"""One resolved run: a scenario, a controller and its gains, resolved once.

``resolve_run(scenario, controller, gains=None, duration=None)`` is the one place where a
run's pieces are decided: the joint count is read from the arm's URDF, every per-joint field is
broadcast to it (one value, or a scalar in a file, means every joint), the gains are loaded
and validated for that arm, the duration is checked and the metric windows actually used are
fixed. Every command and study consumes the ``RunSpec`` it returns (``loop.MakeClosedLoop``
builds its diagram, ``loop.simulate.run_scenario`` runs it), as Drake's
``MakeHardwareStation(scenario)`` takes its scenario whole; nothing downstream re-reads the raw
scenario or re-validates gains.

::

    scenario file ─► load_scenario ─► Scenario ─┐
    controller (name, module:NAME, file.py:NAME) ┼─► resolve_run ─► RunSpec ─► MakeClosedLoop
    gains (preset, file, mapping, object, None) ─┘                        └──► run_scenario
"""

import copy
import dataclasses
import hashlib
import json
import math
import numbers
from dataclasses import dataclass

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from ..controllers.gains import (
    check_joint_map,
    describe_source,
    gains_to_mapping,
    gains_where,
    load_gains,
    scenario_gains_source,
    trusted_gains,
)
from ..controllers.law import delay_samples
from ..controllers.registry import (
    BUILTIN,
    canonical_reference,
    controller_name,
    controller_spec,
)
from ..errors import ConfigError
from ..files import read_regular
from ..plant.arm_model import count_joints, default_urdf_path
from .schema import (
    MAX_DURATION,
    ChirpReference,
    JointSinusoidReference,
    MetricsConfig,
    QuinticReference,
    Scenario,
    StepReference,
)

# Per-joint lists of a scenario, by YAML path; True: empty is allowed (it means none / zero).
PER_JOINT_FIELDS = {
    "plant.motor.J": False,
    "plant.motor.Dm": False,
    "plant.motor.Ks": False,
    "plant.motor.Ds": False,
    "plant.friction.Fv": False,
    "plant.friction.Fc": False,
    "plant.q0": True,
    "plant.v0": True,
    "plant.theta0": True,
    "plant.theta_dot0": True,
    "plant.tau_max": True,
    "sensor.noise_std_deg": True,
}
REFERENCE_PER_JOINT_FIELDS = {
    JointSinusoidReference: ("amplitudes_deg", "frequencies_hz", "phases_deg"),
    StepReference: ("initial_deg", "final_deg", "start_s"),
    ChirpReference: ("amplitudes_deg",),
}


@dataclass(frozen=True)
class RunSpec:
    """Everything one run is, resolved and checked (build it with ``resolve_run``).

    Attributes:
        scenario: the scenario with every per-joint list broadcast to ``num_joints`` (read it,
            do not change it).
        controller: the controller reference as given (a name, ``module:NAME`` or
            ``file.py:NAME``); ``reference`` its canonical form.
        name: the controller's name in file names and tables (its spec's ``key``).
        title: its name in legends and tables (its spec's ``title``).
        num_joints: n, from the arm's URDF.
        gains: the validated gains object (per-joint arrays).
        gains_source: where the gains came from, in words (a preset, a file, "defaults", ...).
        duration: the simulated time, s.
        windows: the metric windows actually used ([start, end] pairs within the run).
        notes: what the resolution decided that a user should be told (a gains fallback,
            windows cut by a shortened run), one line each.
        key: a digest of everything that decides the run's logs (resume keys on it).
    """

    scenario: Scenario
    controller: str
    reference: str
    name: str
    title: str
    num_joints: int
    gains: object
    gains_source: str
    duration: float
    windows: tuple
    notes: tuple
    key: str

    @property
    def period(self) -> float:
        return self.scenario.period

    @property
    def seed(self) -> int:
        return self.scenario.seed

    @property
    def metrics(self) -> MetricsConfig:
        """The scenario's metrics settings with ``windows`` the ones used."""
        return dataclasses.replace(self.scenario.metrics, windows=[list(w) for w in self.windows])

    def gains_mapping(self) -> dict:
        """The gains as plain data {field: list | float} (``load_gains`` reads it back)."""
        return gains_to_mapping(self.gains)

    def __reduce__(self):
        # A worker process may not have a file plug-in's module yet: the gains travel as
        # data, and the controller's reference finds the module before they are rebuilt.
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["gains"] = self.gains_mapping()
        fields["scenario"] = yaml_dump_typed(self.scenario)  # SimulatorConfig does not pickle
        return (_restore_run, (fields,))


def as_run(run) -> RunSpec:
    """``run`` if it is a RunSpec (what every builder of a run takes), else a TypeError."""
    if not isinstance(run, RunSpec):
        raise TypeError(f"run = {type(run).__name__} must be a RunSpec (scenario.resolve_run)")
    return run


def _restore_run(fields: dict) -> RunSpec:
    """A RunSpec from ``RunSpec.__reduce__``'s data (the gains rebuilt for its controller)."""
    reference = fields["reference"]
    gains = trusted_gains(reference, fields["gains"])
    scenario = yaml_load_typed(schema=Scenario, data=fields["scenario"], defaults=Scenario())
    return RunSpec(**dict(fields, gains=gains, scenario=scenario))


def resolve_run(
    scenario: Scenario,
    controller: str,
    gains=None,
    duration: float | None = None,
    gains_field: str = "--gains",
) -> RunSpec:
    """The RunSpec of ``controller`` on ``scenario``.

    Args:
        scenario: a Scenario (``load_scenario``); it is copied, never changed.
        controller: a built-in name or a plug-in reference.
        gains: what to run instead of the scenario's gains for this controller (a preset
            name, a .yaml file, a mapping of gain fields or a gains object); None: the
            scenario's.
        duration: simulated time in s instead of the scenario's.
        gains_field: what errors in ``gains`` are named after (the option or field it came
            from).

    Raises:
        ConfigError: a value out of range, a list of the wrong length for the arm, an unknown
            controller or preset, a duration outside [period, MAX_DURATION].
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario = {type(scenario).__name__} must be a Scenario")
    scenario = copy.deepcopy(scenario).validate()
    spec = controller_spec(controller)
    n = count_joints(scenario.plant.urdf)
    broadcast_per_joint(scenario, n)
    notes = []
    given = gains
    if gains is None:
        gains = scenario_gains_source(scenario.gains, controller)
        # A preset named for every controller (``gains: paper-experiment``) that a plug-in
        # lacks: the plug-in runs its defaults, said in a note (a built-in lacking it is a typo).
        if (
            isinstance(scenario.gains, str)
            and not gains.lower().endswith((".yaml", ".yml"))
            and gains not in spec.presets
            and controller not in BUILTIN
        ):
            notes.append(
                f"{controller_name(controller)} has no gain preset {gains!r} (the scenario's "
                f"gains): it runs its default gains ({spec.gains_type.__name__})"
            )
            gains = None
        where = gains_where(scenario.gains, controller)
    else:
        where = gains_field
    check_joint_map(gains, n, where)
    validated = load_gains(controller, gains, where=where, num_joints=n)  # the one check
    # A TDE delay L that is not a whole number m >= 1 of periods, or more than
    # MAX_DELAY_SAMPLES of them, is refused here (not when a worker builds the controller,
    # nor by a MemoryError: the TDE holds 2 L of samples).
    if isinstance(getattr(validated, "L", None), numbers.Real):
        delay_samples(validated.L, scenario.period, name=f"{where}.L")
    duration = check_duration(
        "duration", scenario.duration if duration is None else duration, scenario.period
    )
    windows, cut = used_windows(scenario.metrics.windows, duration)
    if cut:
        notes.append(cut)
    gains_source = describe_source(given if given is not None else gains)
    key = run_key(scenario, canonical_reference(controller), validated, duration)
    return RunSpec(
        scenario=scenario,
        controller=controller,
        reference=canonical_reference(controller),
        name=controller_name(controller),
        title=spec.title,
        num_joints=n,
        gains=validated,
        gains_source=gains_source,
        duration=duration,
        windows=windows,
        notes=tuple(notes),
        key=key,
    )


def broadcast_per_joint(scenario: Scenario, num_joints: int) -> Scenario:
    """Every per-joint list of ``scenario`` (PER_JOINT_FIELDS, the reference's lists, the
    quintic's waypoint rows) made ``num_joints`` long, in place: one value (or row) means every
    joint; an empty list stays empty where it means none. ConfigError naming the field, its
    values and the arm's joint count for any other length."""
    for path, empty_ok in PER_JOINT_FIELDS.items():
        owner, name = _owner(scenario, path)
        setattr(owner, name, _broadcast(path, getattr(owner, name), num_joints, empty_ok))
    ref = scenario.reference
    for name in REFERENCE_PER_JOINT_FIELDS.get(type(ref), ()):
        path = f"reference.{name}"
        setattr(ref, name, _broadcast(path, getattr(ref, name), num_joints, False))
    if isinstance(ref, QuinticReference):
        ref.waypoints_deg = _broadcast("reference.waypoints_deg", ref.waypoints_deg, num_joints)
    return scenario


def _owner(scenario, path):
    parts = path.split(".")
    owner = scenario
    for part in parts[:-1]:
        owner = getattr(owner, part)
    return owner, parts[-1]


def _broadcast(path, values, n, empty_ok=False):
    values = list(values)
    if not values and empty_ok:
        return []
    if len(values) == 1:
        return [copy.deepcopy(values[0]) for _ in range(n)]
    if len(values) != n:
        shown = json.dumps(values) if len(json.dumps(values)) <= 60 else f"({len(values)} values)"
        raise ConfigError(
            f"{path} has {len(values)} values {shown} but the arm has {n} joints: give one "
            "value per joint or one value for every joint",
            path=path,
        )
    return values


def check_duration(name: str, duration, period: float) -> float:
    """``duration`` as a float, or ConfigError naming ``name`` unless it is a finite number of
    seconds in [period, MAX_DURATION]."""
    if isinstance(duration, bool) or not isinstance(duration, numbers.Real):
        raise ConfigError(f"{name} = {duration!r} is not a number", path=name)
    x = float(duration)
    if not math.isfinite(x) or not period <= x <= MAX_DURATION:
        raise ConfigError(
            f"{name} = {x:g} s is outside the allowed range [{period:g}, "
            f"{MAX_DURATION:g}] s (at least one controller period, at most "
            f"{MAX_DURATION / 3600:g} h of simulated time)",
            path=name,
        )
    return x


def used_windows(windows, duration: float):
    """(the metric windows a run of ``duration`` s is judged on, a note or ""): windows cut to
    the run, those that start after it ends dropped, and [0, duration] standing in when none
    is left; the note says which windows were used instead of the scenario's."""
    scenario_windows = [[float(a), float(b)] for a, b in windows]
    kept = [[a, min(b, duration)] for a, b in scenario_windows if a < duration] or [[0.0, duration]]
    if kept == scenario_windows:
        return tuple(tuple(w) for w in kept), ""
    fmt = ", ".join
    note = (
        f"metrics over {fmt(f'{a:g}-{b:g} s' for a, b in kept)} instead of the scenario's "
        f"{fmt(f'{a:g}-{b:g} s' for a, b in scenario_windows)}: this run is {duration:g} s long"
    )
    return tuple(tuple(w) for w in kept), note


def run_key(scenario: Scenario, reference: str, gains, duration: float) -> str:
    """A digest of everything that decides a run's logs: the (broadcast) scenario's plant,
    sensor, reference, disturbance, period, delay, filter, seed and simulator, the content of
    its URDF, the controller, its validated gains' values and the duration."""
    what = dataclasses.replace(
        scenario,
        name="",
        description="",
        metrics=MetricsConfig(),
        figure_prefix="",
        figures=[],
        paper_table=None,
        duration=float(duration),
        gains=json.dumps(gains_to_mapping(gains)),
    )
    urdf = scenario.plant.urdf or default_urdf_path()
    urdf_digest = hashlib.sha256(read_regular(urdf, "urdf")).hexdigest()
    text = f"{yaml_dump_typed(what)}\ncontroller: {reference}\nurdf: {urdf_digest}\n"
    return hashlib.sha256(text.encode()).hexdigest()
