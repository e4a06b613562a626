"""Margin files as data: for each controller, where one parameter of a scenario stops being
stable; the format is in docs/margin.md ("drake-cable-arm margin").

The file's keys and defaults are ``MarginFile``, read as a campaign file is (``specs``: the
one strict loader, then ``yaml_load_typed``), every error naming its key by its YAML path.
"""

import math
import os
import sys
from dataclasses import dataclass, field
from typing import Optional

from ...controllers import CONTROLLERS, controller_name, gains_to_mapping
from ...controllers.gains import scenario_gains
from ...errors import ConfigError
from ...scenario.schema import MAX_DURATION
from ...yaml_files import excerpt
from .. import specs
from ..campaign import paths
from ..identity import input_digests, input_files
from .builtin import NAMES

BUILTIN = NAMES  # builtin/NAME.yaml
# What can make a run unstable: its verdicts (reporting.stability) and the RMSE ceiling.
FAIL_ON = ("diverged", "growing", "limit_cycle", "saturated", "rmse_ceiling")
DEFAULT_FAIL_ON = ("diverged", "growing")
MAX_REPLICATES = 100
SCALE_PREFIX = "gains_scale."
MAX_LEVELS = 40  # a float range is bisected on at most 2^40 positions


@dataclass
class MarginFile:
    """The keys of a margin file, with their defaults (``name``: the file's stem; ``range``
    must be given). A bare ``list``/``dict`` is checked here, not by its type."""

    name: str = ""
    description: str = ""
    scenario: str = "paper-simulation"
    set: dict = field(default_factory=dict)
    controllers: list = field(default_factory=lambda: list(CONTROLLERS))
    parameter: str = "delay_samples"
    range: list = None
    tolerance: Optional[float] = specs.own()  # its range depends on the parameter's
    rmse_ceiling_deg: Optional[float] = specs.own()
    fail_on: list = None
    replicates: int = specs.own(0)
    confirm_duration: Optional[float] = specs.own()  # longer than the scenario's duration
    grid: dict = field(default_factory=dict)


KEYS = tuple(MarginFile.__dataclass_fields__)


@dataclass
class MarginSpec(MarginFile, specs.GridStudy):
    """One margin study (see the module docstring). ``scenario`` is the base scenario after
    ``set``; ``low`` and ``high`` the range; ``integer`` whether the parameter is a whole
    number; ``levels`` the dyadic grid of a float parameter (2^levels positions over it)."""

    scenario: object = None
    fail_on: tuple = DEFAULT_FAIL_ON
    scenario_ref: str = MarginFile.scenario
    low: float = 0
    high: float = 0
    integer: bool = True
    levels: int = 0
    inputs: dict = field(default_factory=dict)  # {file: SHA-256}: every file it reads

    @property
    def top(self):
        """The last position of a search (positions 0 .. top)."""
        return int(self.high - self.low) if self.integer else 2**self.levels

    def value(self, position):
        """The parameter's value at ``position``."""
        if self.integer:
            return int(self.low) + int(position)
        return self.low + (self.high - self.low) * position / 2**self.levels

    @property
    def trials(self):
        """The runs of each decisive point: 0 the search's, 1 .. replicates with the seed
        that much higher, then one over ``confirm_duration`` (if set)."""
        return 1 + self.replicates + (self.confirm_duration is not None)

    def trial_values(self, trial):
        """{path: value} a trial sets on the scenario over the search's (trial 0: none)."""
        if trial == 0:
            return {}
        if trial <= self.replicates:
            return {"seed": self.scenario.seed + trial}
        return {"duration": self.confirm_duration}

    def trial_label(self, trial):
        """A trial in words: "with seed 3", "over 30 s"."""
        values = self.trial_values(trial)
        if "seed" in values:
            return f"with seed {values['seed']}"
        if "duration" in values:
            return f"over {values['duration']:g} s"
        return f"with seed {self.scenario.seed} over {self.scenario.duration:g} s"

    def task(self, point, controller, position, trial=0):
        """(values set on the scenario, gains mapping or None) of one run."""
        values = {k: v for k, v in point.items() if not k.startswith(SCALE_PREFIX)}
        values[self.parameter] = self.value(position)
        values.update(self.trial_values(trial))
        scales = {k[len(SCALE_PREFIX) :]: v for k, v in point.items() if k.startswith(SCALE_PREFIX)}
        if not scales:
            return values, None
        probe = paths.with_values(self.scenario, values, "grid")
        mapping = gains_to_mapping(scenario_gains(probe.gains, controller))
        for f, scale in scales.items():
            x = mapping[f]
            mapping[f] = [scale * v for v in x] if isinstance(x, list) else scale * x
        return values, mapping

    def decides(self):
        """What decides the rows besides scenario, controllers, grid and inputs; what only
        judges them (``fail_on``, ``rmse_ceiling_deg``) is not in it: a study re-judged into
        its folder re-uses its runs. The confirmation runs enter only when asked for."""
        data = {"parameter": self.parameter, "range": [self.low, self.high]}
        data["levels"] = self.levels
        if self.replicates:
            data["replicates"] = self.replicates
        if self.confirm_duration is not None:
            data["confirm_duration"] = self.confirm_duration
        return data


def load_margin(name_or_path) -> MarginSpec:
    """A built-in margin study by name, or a YAML file; ValueError naming the first bad key."""
    return specs.load_spec(
        name_or_path, BUILTIN, f"{__package__}.builtin", "margin", margin_from_data
    )


def margin_from_data(raw, path="<margin>") -> MarginSpec:
    """The MarginSpec of ``raw`` (a mapping, as ``yaml_files.load_file`` returns it) read
    from ``path``; ConfigError naming the first bad key by its YAML path."""
    specs.check_keys(raw, KEYS, "margin")
    f = specs.typed(MarginFile, raw)
    m = MarginSpec(**{k: getattr(f, k) for k in KEYS if k not in ("scenario", "fail_on")})
    m.name = m.name or os.path.splitext(os.path.basename(path))[0]
    folder = os.path.dirname(os.path.abspath(path))
    m.scenario_ref = ref = specs.relative(f.scenario, folder)
    m.controllers = specs.controller_list(m.controllers)
    m.set = specs.dotted_mapping("set", m.set, folder)
    m.grid = specs.dotted_mapping("grid", m.grid, folder)
    paths.parse_path(m.parameter, "parameter")
    for key, value in m.set.items():
        if specs.overlaps(key, m.parameter):
            raise ConfigError(
                f"set.{key} = {excerpt(value)} sets the parameter searched ({m.parameter}), "
                f"which the search would override: drop it from set (the search spans range)",
                path=f"set.{key}",
            )
    if m.parameter.startswith("gains."):
        owner = m.parameter.split(".")[1].split("[")[0]
        if [controller_name(c) for c in m.controllers] != [owner]:
            raise ConfigError(
                f"parameter = {m.parameter} is a gain of {owner}: list only that controller "
                f"(controllers: [{owner}])",
                path="parameter",
            )
    scenario, named = specs.study_scenario(
        ref, m.set, m.controllers, [m.parameter, *m.set, *m.grid], per_joint=True
    )
    m.scenario = scenario
    current = paths.get_path(scenario, m.parameter, "parameter")
    if isinstance(current, bool) or not isinstance(current, (int, float)):
        raise ConfigError(
            f"parameter = {m.parameter} holds {current!r}: a margin needs a number field "
            "(index a list, e.g. plant.motor.Ks[0])",
            path="parameter",
        )
    m.integer = isinstance(current, int)
    _range(m, f.range, f.tolerance)
    m.rmse_ceiling_deg = _positive_or_none(f.rmse_ceiling_deg, "rmse_ceiling_deg")
    m.fail_on = _fail_on(f.fail_on, m.rmse_ceiling_deg)
    _trials(m, f.replicates, f.confirm_duration)
    for i, value in enumerate((m.low, m.high)):
        try:
            paths.with_values(scenario, {m.parameter: value}, "parameter").validate()
        except ValueError as err:
            raise ConfigError(f"range[{i}] = {value:g}: {err}", path=f"range[{i}]") from None

    def special(key, values):
        if key == m.parameter:
            raise ConfigError(
                f"grid.{key} is the parameter searched: it cannot be gridded too",
                path=f"grid.{key}",
            )
        if key.startswith(SCALE_PREFIX):
            _check_scale(key, values, scenario, m.controllers)
        return key.startswith(SCALE_PREFIX)

    m.grid, _ = specs.check_grid(scenario, m.grid, special)
    for point in m.grid_points:  # every grid point's gains must load before anything runs
        for c in m.controllers:
            try:
                values, _ = m.task(point, c, 0)
                scenario_gains(paths.with_values(scenario, values, "grid").gains, c)
            except ValueError as err:
                where = ", ".join(f"{k} = {v}" for k, v in point.items())
                raise ConfigError(f"grid point {where}: {err}", path="grid") from None
    m.inputs = input_digests(input_files(ref, scenario, m.controllers, [named, m.grid, m.set]))
    return m


def _range(m, value, tolerance):
    """Sets ``m.low``, ``m.high`` and, for a float parameter, ``m.tolerance`` (default: a
    thousandth of the range) and ``m.levels``."""
    if not (isinstance(value, list) and len(value) == 2 and all(map(specs.is_finite, value))):
        raise ConfigError(f"range = {value!r} must be [low, high], two numbers", path="range")
    if not value[0] < value[1]:
        raise ConfigError(f"range = {value} must have low < high", path="range")
    if m.integer:
        for i, x in enumerate(value):
            if float(x) != int(x):
                raise ConfigError(
                    f"range[{i}] = {x!r} must be a whole number: the parameter is",
                    path=f"range[{i}]",
                )
        if tolerance is not None:
            raise ConfigError(
                f"tolerance = {tolerance!r}: {m.parameter} is a whole number, searched exactly; "
                "drop tolerance",
                path="tolerance",
            )
        m.low, m.high = int(value[0]), int(value[1])
        return
    m.low, m.high = float(value[0]), float(value[1])
    width = m.high - m.low
    if not math.isfinite(width):
        raise ConfigError(
            f"range = [{m.low:g}, {m.high:g}] is too wide: its width high - low must be a "
            f"finite number (at most {sys.float_info.max:.3g})",
            path="range",
        )
    tol = _positive_or_none(tolerance, "tolerance")
    tol = width / 1000 if tol is None else tol  # the default: always below the width
    if tol >= width:
        raise ConfigError(
            f"tolerance = {tol:g} is not allowed: it must be in (0, {width:g}) (below the "
            f"width of range [{m.low:g}, {m.high:g}])",
            path="tolerance",
        )
    m.levels = min(MAX_LEVELS, max(1, math.ceil(math.log2(width / tol))))
    if width / 2**m.levels > tol * (1 + 1e-12):
        raise ConfigError(
            f"tolerance = {tol:g} is too fine for the range's width {width:g}: at least "
            f"{width / 2**MAX_LEVELS:.3g}",
            path="tolerance",
        )
    m.tolerance = tol


def _positive_or_none(value, key):
    if value is None:
        return None
    if not specs.is_finite(value) or value <= 0:
        raise ConfigError(f"{key} = {value!r} must be a number > 0", path=key)
    return float(value)


def _fail_on(value, ceiling):
    """The criteria of ``fail_on`` (a tuple in FAIL_ON's order); the default is
    DEFAULT_FAIL_ON, with ``rmse_ceiling`` when a ceiling is set."""
    if value is None:
        return DEFAULT_FAIL_ON + (("rmse_ceiling",) if ceiling is not None else ())
    if not isinstance(value, list) or not value:
        raise ConfigError(
            f"fail_on = {value!r} must be a non-empty list of {', '.join(FAIL_ON)}", path="fail_on"
        )
    for i, name in enumerate(value):
        if name not in FAIL_ON:
            raise ConfigError(
                f"fail_on[{i}] = {name!r} is unknown: choose from {', '.join(FAIL_ON)}",
                path=f"fail_on[{i}]",
            )
    if len(set(value)) != len(value):
        problem = "lists a criterion twice"
    elif "diverged" not in value:
        problem = "must list diverged: a failed run has no other verdict"
    elif "rmse_ceiling" in value and ceiling is None:
        problem = "lists rmse_ceiling but rmse_ceiling_deg is not set: set it"
    elif "rmse_ceiling" not in value and ceiling is not None:
        problem = (
            f"does not list rmse_ceiling but rmse_ceiling_deg = {ceiling:g} is set: list it "
            "or drop rmse_ceiling_deg"
        )
    else:
        return tuple(c for c in FAIL_ON if c in value)
    raise ConfigError(f"fail_on = {value} {problem}", path="fail_on")


def _trials(m, replicates, confirm):
    """Sets ``m.replicates`` and ``m.confirm_duration``: the runs that test a boundary."""
    seed, duration = m.scenario.seed, m.scenario.duration
    whole = isinstance(replicates, int) and not isinstance(replicates, bool)
    if not whole or not 0 <= replicates <= MAX_REPLICATES:
        problem = (
            f" is outside the allowed range [0, {MAX_REPLICATES}]: a whole number of extra "
            "seeds per decisive point"
        )
    elif replicates and m.parameter == "seed":
        problem = ": they vary the seed, which is the parameter"
    elif replicates and seed + replicates >= 2**32:
        problem = f": the seeds {seed + 1} .. {seed + replicates} pass the allowed range [0, 2^32)"
    else:
        problem = None
    if problem:
        raise ConfigError(f"replicates = {replicates!r}{problem}", path="replicates")
    m.replicates = replicates
    if confirm is None:
        return
    if not specs.is_finite(confirm) or not duration < confirm <= MAX_DURATION:
        raise ConfigError(
            f"confirm_duration = {confirm!r} is outside the allowed range ({duration:g}, "
            f"{MAX_DURATION:g}] s: longer than the scenario's duration",
            path="confirm_duration",
        )
    if m.parameter == "duration":
        raise ConfigError(
            f"confirm_duration = {confirm:g}: the duration is the parameter searched",
            path="confirm_duration",
        )
    m.confirm_duration = float(confirm)


def _check_scale(key, values, scenario, controllers):
    f = key[len(SCALE_PREFIX) :]
    for c in controllers:
        mapping = gains_to_mapping(scenario_gains(scenario.gains, c))
        if f not in mapping or f == "L":
            raise ConfigError(
                f"grid.{key}: {f} is not a per-joint gain of {controller_name(c)} (it has "
                f"{', '.join(k for k in mapping if k != 'L')})",
                path=f"grid.{key}",
            )
    for i, v in enumerate(values):
        if not specs.is_finite(v) or v <= 0:
            raise ConfigError(
                f"grid.{key}[{i}] = {v!r} must be a number > 0", path=f"grid.{key}[{i}]"
            )
