"""What the study files (campaign, margin, tune) share: reading one with the strict loader,
its keys, ranges, controller lists, files relative to the file, the scenario a study starts
from, grids and ``vary`` distributions. Every ConfigError names the field by its YAML path
(``path=``: ``samples``, ``grid.seed[2]``, ``robust.vary.x.min``).

A spec's fields are a dataclass whose defaults are the file's; ``whole(low, high)`` and
``number(low, high)`` in a field's metadata state its range (``check_ranges`` checks a file's
values against them, before ``scenario.loading.load_typed`` loads the file's types).
"""

import copy
import dataclasses
import hashlib
import json
import math
import os
import typing
from importlib import resources
from typing import Union

from pydrake.common import schema
from pydrake.common.yaml import yaml_dump_typed

from .._validation import check_scalar
from ..controllers import CONTROLLERS, controller_spec
from ..errors import ConfigError
from ..files import builtin_or_file
from ..plant.arm_model import count_joints
from ..scenario import load_scenario
from ..scenario.loading import load_typed
from ..yaml_files import excerpt, name_excerpt, position, read_mapping
from .campaign import paths

MAX_GRID_POINTS = 10_000  # combinations of a grid's values
MAX_CONTROLLERS = 32
MAX_SEED = 2**32 - 1
YAML = (".yaml", ".yml")


def whole(low, high):
    """Field metadata: a whole number in [low, high]."""
    return {"range": ("whole", low, high, False)}


def number(low=None, high=None, low_open=True):
    """Field metadata: a finite number in (low, high] ([low, high] when not ``low_open``)."""
    return {"range": ("number", low, high, low_open)}


def own(default=None):
    """A field checked by the spec's own code (its message or its type depends on other
    fields), given as it is in the file: not loaded by type."""
    return dataclasses.field(default=default, metadata={"own": True})


class GridStudy:
    """What the campaign and margin specs share: the points of their ``grid`` and their hash,
    of everything that decides the rows (``decides()`` adds a kind's own)."""

    @property
    def grid_points(self):
        """Every combination of the grid's values, [{path: value}], the last path fastest."""
        points = [{}]
        for key, values in self.grid.items():
            points = [dict(p, **{key: v}) for p in points for v in values]
        return points

    def canonical(self):
        """Everything that decides the rows, as text (its hash keys the output folder)."""
        data = {"scenario": yaml_dump_typed(self.scenario), "controllers": self.controllers}
        data.update(grid=self.grid, inputs=self.inputs, **self.decides())
        return json.dumps(data, sort_keys=True, default=str)

    def hash(self):
        return hashlib.sha256(self.canonical().encode()).hexdigest()[:16]


def load_spec(ref, builtin, package, what, from_data):
    """``from_data(data, path)`` of a built-in study by name (``package``'s NAME.yaml) or a
    YAML file, read by the one strict loader (duplicate keys, number spellings, aliases,
    size); every error starts with
    ``{what} file '<path>': ``, then the line and column of its field where the file holds
    it, and keeps its field path."""
    path = builtin_or_file(
        ref, builtin, lambda name: str(resources.files(package).joinpath(f"{name}.yaml")), what
    )
    path = os.path.abspath(path)
    data, root = read_mapping(path, what)
    try:
        return from_data(data, path)
    except ValueError as err:
        if getattr(err, "file", None) == path:  # this file's own refusal, named already
            raise
        field = getattr(err, "path", None)
        where = position(root, field) if field else None
        where = f"{where}: " if where else ""
        raise ConfigError(f"{what} file {path!r}: {where}{err}", path=field, file=path) from None


def check_keys(data, allowed, what, prefix=""):
    """Refuses a key of ``data`` not in ``allowed``."""
    for key in data:
        if key not in allowed:
            raise ConfigError(
                f"{prefix}{name_excerpt(key)} is not a {what} key: use {', '.join(allowed)}",
                path=f"{prefix}{key}",
            )


def check_ranges(spec_type, data, prefix=""):
    """A copy of ``data`` whose fields with a stated range (``whole``/``number`` metadata) are
    checked and normalised (``1e3`` is the whole number 1000), nested dataclass fields too."""
    out = dict(data)
    hints = typing.get_type_hints(spec_type)
    for f in dataclasses.fields(spec_type):
        value, name = out.get(f.name), f"{prefix}{f.name}"
        nested = paths.strip_optional(hints[f.name])
        if value is not None and "range" in f.metadata:
            out[f.name] = in_range(name, value, *f.metadata["range"])
        elif value is not None and dataclasses.is_dataclass(nested) and isinstance(value, dict):
            out[f.name] = check_ranges(nested, value, f"{name}.")
    return out


def in_range(name, value, kind, low=None, high=None, low_open=True):
    """``value`` as a whole number in [low, high] (``kind`` "whole"), or as a finite float in
    (low, high] ([low, ...] when not ``low_open``)."""
    if kind == "whole":
        if isinstance(value, float) and value.is_integer() and abs(value) < 2**63:
            value = int(value)  # 1e3 is a whole number
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ConfigError(
                f"{name} = {excerpt(value)} must be a whole number in [{low}, {high}]", path=name
            )
        return value
    if isinstance(value, bool):
        raise ConfigError(f"{name} = {value!r} is not a number", path=name)
    return check_scalar(name, value, low=low, high=high, low_open=low_open, high_open=False)


def typed(spec_type, data, prefix="", defaults=None):
    """``data`` checked by ``check_ranges`` and loaded into the dataclass ``spec_type`` (over
    ``defaults``) by ``load_typed``; a group of fields given as null keeps its defaults. A
    field annotated a bare ``dict`` or ``list`` (a scenario path's value, a gains mapping, a
    controller reference) or made by ``own`` is given as it is in the file: the spec's own
    code checks it."""
    data = check_ranges(spec_type, data, prefix)
    hints = typing.get_type_hints(spec_type)
    for key in [k for k, v in data.items() if v is None and dataclasses.is_dataclass(hints.get(k))]:
        del data[key]  # ``objective:`` with nothing after it: the defaults
    own_fields = {f.name for f in dataclasses.fields(spec_type) if f.metadata.get("own")}
    free = {k: data.pop(k) for k in list(data) if hints.get(k) in (dict, list) or k in own_fields}
    spec = load_typed(spec_type, data, defaults, prefix=prefix)
    for key, value in free.items():
        setattr(spec, key, value)
    return spec


def text(name, value):
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{name} = {excerpt(value)} must be a non-empty string", path=name)
    return value


def dotted_mapping(name, value, folder=None):
    """``value`` (None: empty) as {dotted path: value}; with ``folder``, each gains file at a
    ``gains`` path relative to it, as a scenario file's relative gains file is to its own (a
    list: each of a grid's values)."""
    value = value or {}
    if not isinstance(value, dict):
        raise ConfigError(
            f"{name} = {excerpt(value)} must be a mapping of dotted paths to values", path=name
        )
    for p in value:
        if not isinstance(p, str):
            raise ConfigError(f"{name}: key {excerpt(p)} must be a dotted path", path=name)

    def resolved(v):
        if isinstance(v, list):
            return [resolved(x) for x in v]
        if isinstance(v, dict):
            return {k: resolved(x) for k, x in v.items()}
        found = relative(v, folder)
        return os.path.normpath(found) if found is not v else v

    if folder is None:
        return dict(value)
    return {
        p: resolved(v) if p == "gains" or p.startswith("gains.") else v for p, v in value.items()
    }


def controller_list(value, name="controllers"):
    """At least one and at most MAX_CONTROLLERS controllers (names or plug-ins), none twice."""
    if not isinstance(value, list) or not value:
        raise ConfigError(
            f"{name} = {excerpt(value)} must be a non-empty list of {', '.join(CONTROLLERS)}",
            path=name,
        )
    if len(value) > MAX_CONTROLLERS:
        raise ConfigError(
            f"{name} lists {len(value)} controllers: at most {MAX_CONTROLLERS}", path=name
        )
    for i, controller in enumerate(value):
        try:
            controller_spec(controller)
        except ValueError as err:
            raise ConfigError(f"{name}[{i}]: {err}", path=f"{name}[{i}]") from None
    if len({str(x) for x in value}) != len(value):
        raise ConfigError(f"{name} = {excerpt(value)} lists a controller twice", path=name)
    return list(value)


def relative(value, folder):
    """A .yaml/.yml file named relative to ``folder`` (the study file's), else ``value``."""
    if isinstance(value, str) and value.endswith(YAML) and not os.path.isabs(value):
        return os.path.join(folder, value)
    return value


def study_scenario(ref, values, controllers, gain_paths, per_joint=False):
    """(the scenario ``ref`` with ``values`` set and checked, its ``gains`` as named): every
    gain written out when a path in ``gain_paths`` sets one (``explicit_gains``; once per
    joint of the arm with ``per_joint``)."""
    try:
        base = load_scenario(ref)
    except ValueError as err:
        raise ConfigError(f"scenario: {err}", path="scenario") from None
    named = base.gains  # its gains files stay in the identity once written out
    if any(p.startswith("gains.") for p in gain_paths):
        joints = count_joints(base.plant.urdf) if per_joint else None
        base.gains = explicit_gains(base.gains, controllers, joints)
    scenario = paths.with_values(base, values, "set")
    try:
        scenario.validate()
    except ValueError as err:
        raise ConfigError(f"set: {err}", path="set") from None
    return scenario, named


def explicit_gains(scenario_gains, controllers, joints=None):
    """A scenario's ``gains`` as {controller name: {field: value}} with every field of every
    controller written out, so that ``gains.<controller>.<field>`` paths can set or vary it (a
    plug-in by its name, e.g. ``gains.tde_pd.Kp`` for ``examples/tde_pd.py:TDE_PD``).
    ``joints``: a per-joint gain given by one value (every joint's) is written out once per
    joint, so that ``gains.<controller>.<field>[i]`` reaches every joint i of the arm."""
    from ..controllers import controller_name, gains_to_mapping
    from ..controllers.gains import scenario_gains as gains_of

    def written_out(value):
        return value * joints if joints and isinstance(value, list) and len(value) == 1 else value

    try:
        return {
            controller_name(c): {
                k: written_out(v) for k, v in gains_to_mapping(gains_of(scenario_gains, c)).items()
            }
            for c in controllers
        }
    except ValueError as err:
        raise ConfigError(f"scenario: {err}", path="scenario") from None


def check_grid(scenario, grid, special=None):
    """(grid with each value as its field holds it, number of points): every key a non-empty
    list, at most MAX_GRID_POINTS combinations. ``special(key, values)`` checks a key that is
    no scenario path and returns True (its values are kept as they are)."""
    out, points = {}, 1
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(
                f"grid.{key} = {excerpt(values)} must be a non-empty list of values",
                path=f"grid.{key}",
            )
        points *= len(values)
        if points > MAX_GRID_POINTS:
            raise ConfigError(
                f"grid has more than {MAX_GRID_POINTS} points (combinations of its values): "
                "grid fewer values",
                path="grid",
            )
        if special is not None and special(key, values):
            out[key] = list(values)
            continue
        out[key] = []  # each value must fit the field: coerced now, before a run
        for i, v in enumerate(values):
            probe = copy.deepcopy(scenario)
            paths.set_path(probe, key, v, "grid", f"grid.{key}[{i}]")
            out[key].append(paths.get_path(probe, key, "grid"))
    return out, points


def overlaps(a, b):
    """True when the dotted paths ``a`` and ``b`` name the same field or one holds the other
    (``plant.motor.Ks`` and ``plant.motor.Ks[0]``); a bad path overlaps nothing (its own check
    names it)."""
    try:
        a, b = paths.parse_path(a), paths.parse_path(b)
    except ValueError:
        return False
    n = min(len(a), len(b))
    return a[:n] == b[:n]


def check_overlaps(sections):
    """Refuses a field given in two places ({section: {path: ...}}, e.g. ``grid`` on
    ``plant.motor.Ks[0]`` and ``vary`` on ``plant.motor.Ks``): one would silently replace
    the other. ConfigError naming both paths."""
    seen = []
    for section, entries in sections.items():
        for p in entries:
            for other_section, other in seen:
                if overlaps(p, other):
                    raise ConfigError(
                        f"{section}.{p} overlaps {other_section}.{other}: both give the "
                        "same field, so one would silently replace the other; give each "
                        "field in one place",
                        path=f"{section}.{p}",
                    )
            seen.append((section, p))


# --- vary: {dotted path: distribution} --------------------------------------------------

Distribution = Union[
    schema.Deterministic,
    schema.Gaussian,
    schema.Uniform,
    schema.UniformDiscrete,
    schema.DeterministicVectorX,
    schema.GaussianVectorX,
    schema.UniformVectorX,
]
# The keys of each YAML tag (checked on the raw file: a missing ``max`` loads silently as 0).
TAGS = {
    "Deterministic": ("value",),
    "Gaussian": ("mean", "stddev"),
    "Uniform": ("min", "max"),
    "UniformDiscrete": ("values",),
    "DeterministicVector": ("value",),
    "GaussianVector": ("mean", "stddev"),
    "UniformVector": ("min", "max"),
}


@dataclasses.dataclass
class Vary:
    """A ``vary`` mapping as ``yaml_load_typed`` loads it (a ``typing.Union`` of the concrete
    schema classes: a field typed ``schema.Distribution`` does not load in pydrake 1.51)."""

    vary: dict[str, Distribution] = dataclasses.field(default_factory=dict)


def load_vary(data, prefix="vary"):
    """{dotted path: distribution} of a file's ``vary`` mapping (as the strict loader read
    it), each tag's keys, parameters and ranges checked (min < max, stddev >= 0, sizes that
    match), loaded by ``load_typed``; ConfigError naming ``prefix.<path>``."""
    data = data or {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"{prefix} = {excerpt(data)} must be a mapping of dotted paths to "
            "distributions such as !Uniform {min: 0.0, max: 1.0}",
            path=prefix,
        )
    for p, node in data.items():
        name = f"{prefix}.{p}"
        tag = getattr(node, "tag", None)
        if tag not in TAGS:
            choices = ", ".join(f"!{t}" for t in TAGS)
            raise ConfigError(
                f"{name} = {excerpt(node)} must be a distribution: one of {choices}", path=name
            )
        keys = TAGS[tag]
        for k in node:
            if k not in keys:
                raise ConfigError(
                    f"{name}: !{tag} has no key {excerpt(k)} (it has {', '.join(keys)})", path=name
                )
        for k in keys:
            if k not in node:
                given = ", ".join(map(str, node)) or "no keys"
                raise ConfigError(
                    f"{name}: !{tag} needs {k!r} (it has {given}; a !{tag} takes "
                    f"{', '.join(keys)})",
                    path=name,
                )
            _check_parameter(f"{name}.{k}", tag, node[k])
        problem = _range_problem(tag, *(node[k] for k in keys))
        if problem:
            raise ConfigError(f"{name}: {problem}", path=name)
    return dict(load_typed(Vary, {"vary": data}, label=f"{prefix}: ").vary)


def is_finite(x):
    """True for a finite number (not a bool)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _check_parameter(name, tag, value):
    """A distribution's parameter has the type the tag takes (a number, or for a ...Vector and
    ``!UniformDiscrete`` a list of numbers): ConfigError naming it, before Drake converts it."""
    listed = tag.endswith("Vector") or tag == "UniformDiscrete"
    numbers = value if isinstance(value, list) else [value]
    if listed != isinstance(value, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in numbers
    ):
        kind = "a list of numbers here, such as [0.0, 1.0]" if listed else "a number here"
        raise ConfigError(
            f"{name} = {excerpt(value)} is not allowed: a !{tag} takes {kind}", path=name
        )
    bad = [v for v in numbers if not math.isfinite(v)]
    if bad:
        raise ConfigError(
            f"{name} = {excerpt(value)} is not allowed: {bad[0]} is not finite "
            "(a number in (-inf, inf))",
            path=name,
        )


def _range_problem(tag, a, b=None):
    """What a distribution's parameters ``a`` (min, mean, value, values) and ``b`` (max,
    stddev) break: min < max, stddev >= 0, a list not empty, vectors of one size."""
    if tag == "Uniform" and not a < b:
        return f"!Uniform min = {a:g} must be < max = {b:g}"
    if tag == "Gaussian" and not b >= 0:
        return f"!Gaussian stddev = {b:g} must be >= 0"
    if tag == "UniformDiscrete" and not a:
        return "!UniformDiscrete values must not be empty"
    if tag not in ("UniformVector", "GaussianVector"):
        return None
    x, y = TAGS[tag]
    if len(a) != len(b) or not a:
        return (
            f"!{tag} {x} has {len(a)} values and {y} {len(b)}: give the same number, at least one"
        )
    if tag == "GaussianVector":
        stddev = [float(v) for v in b]
        return None if min(stddev) >= 0 else f"!{tag} stddev = {stddev} must be >= 0"
    for i, (low, high) in enumerate(zip(a, b)):
        if not low < high:
            return f"!{tag} min[{i}] = {low:g} must be < max[{i}] = {high:g}"
    return None
