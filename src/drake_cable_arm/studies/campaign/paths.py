"""Dotted paths into a scenario: ``plant.motor.Ks``, ``plant.motor.Ks[1]``,
``metrics.windows[0]``, ``sensor.velocity_cutoff_hz`` (the names errors already use).

A path walks dataclass fields, pydrake struct fields (``simulator.max_step_size``), mapping keys
and ``[i]`` list indices. ``get_path`` reads one; ``set_path`` writes one in place after
checking that the value fits the field's type (a number for a float, ``null`` only where the
field is optional, a list of the right length); every error is a ValueError that names the
path as written in the campaign file (``where.path``).
"""

import copy
import dataclasses
import math
import re
import typing
from typing import Union

import numpy as np

from ...errors import ConfigError
from ...scenario.loading import _schema_fields  # the one reader of a schema's fields
from ...yaml_files import excerpt

_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def parse_path(path, where="path"):
    """The steps of ``path``: field names (str) and list indices (int)."""
    if not isinstance(path, str) or not path:
        raise ConfigError(
            f"{where}: {excerpt(path)} is not a dotted path such as plant.motor.Ks[0]", path=where
        )
    steps = []
    for part in path.split("."):
        found = _STEP.match(part)
        if not found:
            raise ConfigError(
                f"{where}.{excerpt(path)}: {excerpt(part)} is not a field name with "
                "optional [index] suffixes",
                path=f"{where}.{path}",
            )
        steps.append(found.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", found.group(2)))
    return steps


def _fields(obj):
    """{name: type} of a dataclass instance or a pydrake struct, else None."""
    return _schema_fields(type(obj))


def _walk(obj, steps, path, where):
    """(parent, last step, the last step's type or None) of ``steps`` from ``obj``."""
    hint, name = None, f"{where}.{path}"
    for depth, step in enumerate(steps):
        so_far = _join(steps[: depth + 1])
        if isinstance(step, int):
            if not isinstance(obj, list):
                problem = f"{_join(steps[:depth])} is not a list, so [{step}] does not apply"
            elif step >= len(obj):
                problem = (
                    f"index [{step}] is outside {_join(steps[:depth])}, which has {len(obj)} values"
                )
            else:
                problem, hint = None, _item_type(hint)
        elif isinstance(obj, dict):
            known = ", ".join(map(str, obj)) or "none: it is empty"
            problem = None if step in obj else f"{so_far} is not a key (use {known})"
            hint = _item_type(hint, dict)
        else:
            names = _fields(obj)
            known = f" (use {', '.join(names)})" if names else ""
            found = names is not None and step in names
            problem = None if found else f"{so_far} is not a scenario field{known}"
            hint = names[step] if found else None
        if problem:
            raise ConfigError(f"{name}: {problem}", path=name)
        if depth == len(steps) - 1:
            return obj, step, hint
        obj = _get(obj, step)


def _get(parent, step):
    return (
        parent[step] if isinstance(step, int) or isinstance(parent, dict) else getattr(parent, step)
    )


def _join(steps):
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def _item_type(hint, origin=list):
    """The item type of a list type (of the list option of a Union: a gain's ``[i]``); with
    ``origin=dict``, the value type of a mapping type (of the mapping option of a Union)."""
    hint = strip_optional(hint)
    if typing.get_origin(hint) is Union:
        hint = next((a for a in typing.get_args(hint) if typing.get_origin(a) is origin), None)
    args = typing.get_args(hint) if hint is not None else ()
    if origin is dict:
        return args[1] if len(args) == 2 else None
    return args[0] if args else None


def strip_optional(hint):
    if typing.get_origin(hint) is Union:
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(options) == 1:
            return options[0]
    return hint


def get_path(obj, path, where="path"):
    """The value at ``path`` in ``obj``."""
    parent, step, _ = _walk(obj, parse_path(path, where), path, where)
    return _get(parent, step)


def set_path(obj, path, value, where="path", name=None):
    """Sets ``path`` in ``obj`` (in place) to ``value`` checked against the field's type;
    errors name ``where.path`` (a wrong value: ``name`` if given)."""
    parent, step, hint = _walk(obj, parse_path(path, where), path, where)
    value = coerce(value, hint, _get(parent, step), name or f"{where}.{path}")
    if isinstance(step, int) or isinstance(parent, dict):
        parent[step] = value
    else:
        setattr(parent, step, value)


def with_values(scenario, values, where="set"):
    """A deep copy of ``scenario`` with {path: value} set in order."""
    out = copy.deepcopy(scenario)
    for path, value in values.items():
        set_path(out, path, value, where)
    return out


# What a scalar field takes: its message for a value of another type, and the test.
_SCALARS = {
    float: ("must be a number", lambda v: isinstance(v, (int, float))),
    int: (
        "must be a whole number",
        lambda v: isinstance(v, int) or isinstance(v, float) and v.is_integer(),
    ),
    bool: ("must be true or false", lambda v: isinstance(v, bool)),
    str: ("must be a string", lambda v: isinstance(v, str)),
}


def coerce(value, hint, current, name):
    """``value`` as the type ``hint`` (the field's annotation; ``current`` its present value
    when there is no annotation), or ValueError naming ``name``."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    optional = False
    if typing.get_origin(hint) is Union:
        args = typing.get_args(hint)
        optional = type(None) in args
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:
            hint = options[0]
        elif any(dataclasses.is_dataclass(a) for a in options):
            if type(value) in options:
                return value
            raise ConfigError(
                f"{name}: a variant field is set whole in the scenario file, "
                "not by a campaign path; set one of its fields instead",
                path=name,
            )
        else:  # e.g. a gain: a list or a number, as it is now
            kind = list if isinstance(current, list) else type(current)
            hint = next((a for a in options if (typing.get_origin(a) or a) is kind), None)
    if value is None:
        if optional:
            return None
        raise ConfigError(f"{name} = null is not allowed: the field needs a value", path=name)
    if hint is None:
        hint = type(current) if current is not None else None
    if hint in _SCALARS:
        problem, fits = _SCALARS[hint]
        if (isinstance(value, bool) and hint is not bool) or not fits(value):
            raise ConfigError(f"{name} = {excerpt(value)} {problem}", path=name)
        if hint is float and not math.isfinite(value):
            raise ConfigError(f"{name} = {value} is not finite", path=name)
        return hint(value)
    if typing.get_origin(hint) is list or hint is list:
        item = _item_type(hint)
        if not isinstance(value, (list, tuple)):
            numbers = isinstance(current, list) and current and all(map(_is_number, current))
            if item in (float, int) or (item is None and numbers):
                value = [value]  # a scalar is a one-value list: every joint, as in a file
            else:
                raise ConfigError(f"{name} = {excerpt(value)} must be a list", path=name)
        # Any length the same list in a scenario file may have: the scenario's own checks
        # (one value or one per joint) decide, as they do for the file.
        return [
            coerce(
                v,
                item,
                current[i] if isinstance(current, list) and i < len(current) else None,
                f"{name}[{i}]",
            )
            for i, v in enumerate(value)
        ]
    if dataclasses.is_dataclass(hint) and isinstance(value, hint):
        return value
    if _fields(current) is not None:
        raise ConfigError(
            f"{name} is a group of fields: set its fields one by one "
            f"({', '.join(_fields(current))})",
            path=name,
        )
    return value


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)
