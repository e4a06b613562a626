"""Loading scenarios: the built-in ones by name, or a YAML file of the user's, with every
unknown key, wrong type, duplicate key and syntax error refused in one line that names the
file and the key path (or the line and column).

A file can build on another with ``base:``, a built-in name or a YAML file relative to the
file that names it; its keys then override the base's, as drake/examples/hardware_sim
chains ``yaml_load_typed(defaults=...)`` (a cycle is refused)::

    base: paper-experiment-1
    name: experiment-1-lowpass
    sensor: {encoder_resolution_deg: 0.045, velocity_cutoff_hz: 20.0}

Nested mappings merge key by key; lists and tagged variants (``reference: !SinusoidReference``)
are replaced whole. ``name`` and ``figure_prefix`` are never inherited, since they name the
outputs: a user file without them is named after the file (its stem). A relative
``plant.urdf`` is resolved against the folder of the file that sets it.
"""

import copy
import dataclasses
import os
import typing
from importlib import resources
from typing import Union

import yaml
from pydrake.common.yaml import yaml_load_typed

from ..errors import ConfigError
from ..files import check_regular
from ..yaml_files import Tagged, excerpt, one_line, parse_text, read_text
from .schema import Scenario

# The paper's study (what ``reproduce`` runs by default), then the other built-in scenarios.
PAPER_SCENARIOS = ("paper-simulation", "paper-experiment-1", "paper-experiment-2")
BUILTIN = PAPER_SCENARIOS + ("three-joint-demo",)
SUFFIXES = (".yaml", ".yml")
# Keys whose change makes a scenario another study than its base (the arm, the reference, the
# disturbance, the sensor, the gains or the loop): it inherits no paper_table.
CHANGES_THE_STUDY = {
    "plant",
    "reference",
    "disturbance",
    "sensor",
    "gains",
    "period",
    "delay_samples",
    "tde_qdd_cutoff_hz",
}
MAX_BASE_DEPTH = 16


def builtin_path(name):
    return str(resources.files("drake_cable_arm.scenario.builtin").joinpath(f"{name}.yaml"))


def load_scenario(name_or_path) -> Scenario:
    """A built-in scenario by name, or a YAML file (``base:`` chains, unknown keys, wrong types
    and duplicate keys refused); ValueError in one line naming the file and the key."""
    ref = os.fspath(name_or_path)
    scenario = load_unchecked(ref)
    try:
        return scenario.validate()
    except ConfigError as err:
        if ref in BUILTIN:
            raise
        raise err.within(f"scenario file {ref!r}: ", file=ref) from None


def load_unchecked(name_or_path) -> Scenario:
    """``load_scenario`` without the range checks of ``Scenario.validate`` (the file's syntax,
    keys, types and ``base:`` chain are checked): for reporting every error of a file."""
    return _load(os.fspath(name_or_path), chain=())


def scenario_files(name_or_path):
    """The files the scenario ``name_or_path`` is read from: itself, then each ``base:`` in
    turn (absolute paths; a study's identity holds their content)."""
    return [path for path, _, _ in _chain(os.fspath(name_or_path))]


def _chain(ref):
    """(absolute path, is_builtin, text) of the scenario file ``ref`` and of each ``base:`` in
    turn, to the first without one (or a repeated file, or MAX_BASE_DEPTH + 1 files)."""
    seen, relative_to = [], None
    while len(seen) <= MAX_BASE_DEPTH:
        path, is_builtin = _resolve(ref, relative_to)
        path = os.path.abspath(path)
        if path in seen:
            return
        seen.append(path)
        text = read_text(path, "scenario")
        yield path, is_builtin, text
        ref, relative_to = _parse(text, path).get("base"), path
        if not isinstance(ref, str):
            return


def _resolve(ref, relative_to=None):
    """(path, is_builtin) of a built-in name or a YAML file (relative to ``relative_to``)."""
    if ref in BUILTIN:
        return builtin_path(ref), True
    if not isinstance(ref, str) or not ref.lower().endswith(SUFFIXES):
        where = f"base = {ref!r} in {relative_to!r}" if relative_to else f"scenario = {ref!r}"
        raise ConfigError(
            f"{where} is unknown: choose one of {', '.join(BUILTIN)} or give a .yaml file",
            path="base" if relative_to else "scenario",
        )
    path = ref
    if relative_to is not None and not os.path.isabs(path):
        path = os.path.join(os.path.dirname(relative_to), path)
    what = (
        f"base = {ref!r} in {relative_to!r}: file" if relative_to is not None else "scenario file"
    )
    check_regular(
        path, what, field="base" if relative_to else "scenario"
    )  # a folder, FIFO or device is named as such; nothing blocks
    return path, False


# The built-in scenarios as loaded (Drake's typed load over the strict parse: ~15 ms each),
# by name, with the texts of the files each was read from: studies, reports and the first-run
# check load the same few again and again. Each load reads the files again and hands out a
# copy; a changed text loads anew.
_BUILTIN_LOADED = {}


def _builtin_texts(name):
    """The texts of the built-in ``name`` and of its bases in turn, or None when a base is not
    a built-in (then nothing is kept)."""
    chain = list(_chain(name))
    return tuple(text for _, _, text in chain) if all(b for _, b, _ in chain) else None


def _load(ref, chain, relative_to=None):
    if ref in BUILTIN:
        texts = _builtin_texts(ref)
        kept = _BUILTIN_LOADED.get(ref)
        if texts is None or kept is None or kept[0] != texts:
            kept = (texts, _load_file(ref, chain, relative_to))
            if texts is not None:
                _BUILTIN_LOADED[ref] = kept
        return copy.deepcopy(kept[1])
    return _load_file(ref, chain, relative_to)


def _load_file(ref, chain, relative_to=None):
    path, is_builtin = _resolve(ref, relative_to)
    key = os.path.realpath(path)
    if key in chain:
        names = " -> ".join(os.path.basename(p) for p in (*chain, key))
        raise ConfigError(
            f"scenario file {path!r}: base: forms a cycle ({names})", path="base", file=path
        )
    if len(chain) >= MAX_BASE_DEPTH:
        raise ConfigError(
            f"scenario file {path!r}: base: chains more than {MAX_BASE_DEPTH} files",
            path="base",
            file=path,
        )
    data = _parse(read_text(path, "scenario"), path)
    base_ref = None
    if "base" in data:
        base_ref = data.pop("base")
        if not isinstance(base_ref, str):
            raise ConfigError(
                f"scenario file {path!r}: base = {base_ref!r} must be a built-in "
                "scenario name or a .yaml file",
                path="base",
                file=path,
            )
        defaults = _load(base_ref, (*chain, key), relative_to=path)
    else:
        defaults = Scenario()
    label = f"scenario file {path!r}: "
    scenario = (
        load_typed(Scenario, data, defaults, label, file=path) if data else copy.deepcopy(defaults)
    )
    if not is_builtin:  # never a base's name (or figure files): they name the outputs
        if "name" not in data:
            scenario.name = _stem(path)
        if "figure_prefix" not in data:
            scenario.figure_prefix = scenario.name
        changed = sorted(CHANGES_THE_STUDY & set(data))
        if base_ref is not None and changed:
            # No longer the paper's scenario: no paper table or figure numbers unless set here.
            if "paper_table" not in data:
                scenario.paper_table = None
            if "description" not in data:
                scenario.description = (
                    f"{scenario.description.split(';')[0]}; based on {base_ref}, with its "
                    f"{', '.join(changed)} changed"
                )
    plant = data.get("plant") or {}
    urdf = plant.get("urdf") if isinstance(plant, dict) else None
    if isinstance(urdf, str) and urdf and not os.path.isabs(urdf) and "://" not in urdf:
        scenario.plant.urdf = os.path.normpath(
            os.path.join(os.path.dirname(os.path.abspath(path)), urdf)
        )
    if "gains" in data:
        _resolve_gains_files(scenario, path)
    return scenario


def load_typed(schema, data, defaults=None, label="", prefix="", file=None):
    """``data`` (a mapping as the strict loader of ``yaml_files`` read it) loaded into the
    dataclass ``schema`` over ``defaults`` (``schema()`` when None) by Drake's
    ``yaml_load_typed``: the one place where parsed YAML meets Drake, for scenarios and study
    files alike. An unknown key or a wrong type is a ConfigError naming its YAML path
    (``prefix`` before it), after ``label`` (e.g. ``scenario file 'x.yaml': ``), from
    ``file`` (where known). A number where a list of numbers goes is a one-value list (every
    joint's). ``data`` is not changed.

    Drake 1.51 reads YAML text only, so the data is written back as YAML once, here, with
    every number as parsed (the strict loader reads ``1e3`` as a number; Drake would not)."""
    data = copy.deepcopy(data)
    scalars = []
    wrong = _find_wrong_type(schema, data, prefix, scalars=scalars)
    if wrong:
        raise wrong.within(label, file=file)
    for keys in scalars:
        owner = data
        for key in keys[:-1]:
            owner = owner[key]
        owner[keys[-1]] = [owner[keys[-1]]]
    text = yaml.dump(data, Dumper=_TaggedDumper, sort_keys=False)
    try:
        return yaml_load_typed(
            schema=schema, data=text, defaults=schema() if defaults is None else defaults
        )
    except Exception as err:  # noqa: BLE001 - Drake's message, in one line
        raise ConfigError(f"{label}{one_line(err)}", path=None, file=file) from None


def _stem(path):
    stem = os.path.basename(path)
    for suffix in SUFFIXES:
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
    return stem


def _parse(text, path):
    """The top-level mapping; ValueError naming the file, line and column of a syntax error or
    duplicate key, and the line of a ``base:`` entry that shares its lines with another key."""
    data, root = parse_text(text, f"scenario file {path!r}", file=path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"scenario file {path!r}: the file holds {type(data).__name__} "
            f"{excerpt(data)}, not a mapping of scenario keys",
            path=None,
            file=path,
        )
    if isinstance(root, yaml.MappingNode):
        for key_node, value_node in root.value:
            if key_node.value == "base":
                first, last = key_node.start_mark.line, value_node.end_mark.line
                if value_node.end_mark.column == 0 and last > first:
                    last -= 1
                base_lines = list(range(first, last + 1))
                if root.flow_style or any(
                    _other_key_on(root, line, key_node) for line in base_lines
                ):
                    raise ConfigError(
                        f"scenario file {path!r}: line {first + 1}: put base: on a line of its own",
                        path="base",
                        file=path,
                    )
    return data


def _other_key_on(root, line, base_key):
    return any(
        k is not base_key
        and (k.start_mark.line == line or v.end_mark.line == line and v.end_mark.column > 0)
        for k, v in root.value
    )


class _TaggedDumper(yaml.SafeDumper):
    """Writes parsed data back as YAML, tagged mappings with their tags."""


_TaggedDumper.add_representer(
    Tagged, lambda dumper, data: dumper.represent_mapping(f"!{data.tag}", dict(data))
)


def _resolve_gains_files(scenario, path):
    """A relative gains file (a ``gains`` string ending in .yaml/.yml, for every controller or
    for one) names a file relative to the scenario file's folder, as ``plant.urdf`` does."""
    folder = os.path.dirname(os.path.abspath(path))

    def resolved(value):
        if (
            isinstance(value, str)
            and value.endswith((".yaml", ".yml"))
            and not os.path.isabs(value)
        ):
            return os.path.normpath(os.path.join(folder, value))
        return value

    if isinstance(scenario.gains, dict):
        scenario.gains = {c: resolved(v) for c, v in scenario.gains.items()}
    else:
        scenario.gains = resolved(scenario.gains)


def _find_wrong_type(schema, data, path="", scalars=None, keys=()):
    """The first ``key = value`` of ``data`` whose type the schema refuses, as a ConfigError; None
    when none is found (Drake's own message then stands). A number where the schema has a
    list of numbers is accepted, its keys appended to ``scalars`` (when given) so that the
    caller makes it a one-value list."""
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin is Union:
        if data is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:
            return _find_wrong_type(options[0], data, path, scalars, keys)
        if not any(_schema_fields(a) is not None for a in options):
            return _find_untagged_union(options, data, path)
        if not all(_schema_fields(a) is not None for a in options):
            return None  # a mixed union: Drake checks it
        names = {a.__name__: a for a in options}
        if not isinstance(data, dict):
            return ConfigError(
                f"{path} = {excerpt(data)} must be a mapping tagged with one of "
                f"{', '.join('!' + n for n in names)}",
                path=path,
            )
        tag = getattr(data, "tag", "")
        if tag:
            if tag not in names:
                return ConfigError(
                    f"{path}: tag !{tag} is unknown: choose one of "
                    f"{', '.join('!' + n for n in names)}",
                    path=path,
                )
            return _find_wrong_type(names[tag], data, path, scalars, keys)
        return _find_wrong_type(options[0], data, path, scalars, keys)
    if origin is list:
        is_number = isinstance(data, (int, float)) and not isinstance(data, bool)
        if is_number and args[0] is float and scalars is not None and keys:
            scalars.append(keys)
            return None
        if not isinstance(data, list):
            return ConfigError(f"{path} = {excerpt(data)} must be a list", path=path)
        for i, item in enumerate(data):
            found = _find_wrong_type(args[0], item, f"{path}[{i}]")
            if found:
                return found
        return None
    fields = _schema_fields(schema)
    if fields is not None:
        if not isinstance(data, dict):
            return ConfigError(
                f"{path or 'the file'} = {excerpt(data)} must be a mapping of "
                f"{', '.join(sorted(fields))}",
                path=path or None,
            )
        for key, value in data.items():
            if not isinstance(key, str):
                return ConfigError(
                    f"{path or 'the file'}: key {key!r} must be a name", path=path or None
                )
            if key in fields:
                found = _find_wrong_type(
                    fields[key], value, f"{path}.{key}" if path else key, scalars, (*keys, key)
                )
                if found:
                    return found
            else:
                name = f"{path}.{key}" if path else key
                return ConfigError(
                    f"{name} is not a known key: choose one of {', '.join(sorted(fields))}",
                    path=name,
                )
        return None
    if schema is float and (isinstance(data, bool) or not isinstance(data, (int, float))):
        return ConfigError(f"{path} = {excerpt(data)} must be a number", path=path)
    if schema is int and (isinstance(data, bool) or not isinstance(data, int)):
        return ConfigError(f"{path} = {excerpt(data)} must be a whole number", path=path)
    if schema is bool and not isinstance(data, bool):
        return ConfigError(f"{path} = {excerpt(data)} must be true or false", path=path)
    if schema is str and not isinstance(data, str):
        return ConfigError(f"{path} = {excerpt(data)} must be a string", path=path)
    return None


_KINDS = {
    dict: "a mapping",
    list: "a list",
    str: "a string",
    float: "a number",
    int: "a number",
    bool: "true or false",
}


def _find_untagged_union(options, data, path):
    """An untagged union (e.g. Scenario.gains: a string or a mapping): the data must have the
    shape of one option, and is then checked against the first such option."""
    for option in options:
        kind = typing.get_origin(option) or option
        if kind is float and isinstance(data, (int, float)) and not isinstance(data, bool):
            return _find_wrong_type(option, data, path)
        if isinstance(data, kind) and not (isinstance(data, bool) and kind is not bool):
            if kind is dict:
                value_type = typing.get_args(option)[1]
                for key, value in data.items():
                    found = _find_wrong_type(value_type, value, f"{path}.{key}")
                    if found:
                        return found
                return None
            return _find_wrong_type(option, data, path)
    kinds = [_KINDS.get(typing.get_origin(o) or o, str(o)) for o in options]
    return ConfigError(
        f"{path} = {excerpt(data)} must be {' or '.join(dict.fromkeys(kinds))}", path=path
    )


def _schema_fields(schema):
    """{name: type} of a dataclass or of a pydrake struct (its __fields__), else None."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    if hasattr(schema, "__fields__"):
        return {f.name: f.type for f in schema.__fields__}
    return None
