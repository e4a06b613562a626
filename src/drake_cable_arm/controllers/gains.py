"""Gains as data: a preset name, a YAML file or a mapping of gain fields, for any controller.

    load_gains("cnftsm_sta", "paper-experiment")           # a preset
    load_gains("cnftsm_sta", "tuned.yaml")                  # a file: {k1: [1.2, 1.2], L: 0.002}
    load_gains("cnftsm_sta", {"preset": "paper-experiment", "k4": [6.0]})
    load_gains("cnftsm_sta", {"preset": "paper-experiment", "joints": [1, 1, 2]})  # 3 joints
    gains_to_mapping(gains)                                 # back to {field: list | float}

A mapping (inline or in a file) lists gain fields over a base: the gains dataclass's defaults
(for the built-ins, the paper's simulation set), or the preset named by the optional key
``preset``. Unknown fields are refused by name, and every value is checked against the
controller's limits (``validated_gains``) when it is loaded.

The optional key ``joints`` takes the base's per-joint gains to an arm with another joint
count: entry i (from 1) names the base's joint whose gains joint i takes, e.g. ``[1, 1, 2]``
gives a 3-joint arm the paper's joint-1 gains on its first two joints and joint-2 gains on
its third. Fields the mapping lists are laid over the mapped base; ``check_joint_map`` checks
its length against the arm.
"""

import copy
import dataclasses
import os
import typing
from collections.abc import Mapping

import numpy as np

from ..errors import ConfigError
from .law import validated_gains
from .registry import controller_name, controller_spec

PRESET_KEY = "preset"
JOINTS_KEY = "joints"
GAINS_FILE_SUFFIXES = (".yaml", ".yml")


def gains_fields(gains_type):
    """{field name: True if per-joint list} of a gains dataclass."""
    hints = typing.get_type_hints(gains_type)
    return {
        f.name: typing.get_origin(hints[f.name]) is list or hints[f.name] is list
        for f in dataclasses.fields(gains_type)
    }


def validate(controller, gains, num_joints):
    """``gains`` validated for ``num_joints`` (its ``validated`` method, or ``validated_gains``
    with its class's ``LIMITS``)."""
    if hasattr(gains, "validated"):
        return gains.validated(num_joints)
    limits = getattr(type(gains), "LIMITS", {})
    return validated_gains(
        gains,
        controller_name(controller),
        num_joints,
        {f.name: limits.get(f.name, {}) for f in dataclasses.fields(gains)},
    )


def joint_count(gains):
    """The longest per-joint list of ``gains`` (1 when every list has one value)."""
    return max(
        [np.size(getattr(gains, f.name)) for f in dataclasses.fields(gains) if f.name != "L"] + [1]
    )


def _number(where, value):
    if not isinstance(value, bool) and isinstance(value, (int, float, str)):
        try:
            return float(value)  # YAML 1.1 reads 2e-3 as a string
        except ValueError:
            pass
    raise ConfigError(f"{where} = {value!r} must be a number", path=where)


def _key(where, key):
    return f"{where}.{key}" if where else key


def _from_mapping(controller, mapping, where, num_joints=None):
    """The gains of ``mapping`` over its base, validated for ``num_joints`` (None: checked for
    the joint count their lists give, returned as given); errors name fields as
    ``where.field`` (bare when ``where`` is empty)."""
    spec = controller_spec(controller)
    name = controller_name(controller)
    fields = gains_fields(spec.gains_type)
    values = dict(mapping)
    base_name = values.pop(PRESET_KEY, None)
    if base_name is None:
        try:
            base = spec.gains_type()
        except TypeError as err:
            raise ConfigError(
                f"{where or 'gains'}: {name}'s gains have no defaults ({err}): "
                f"name a '{PRESET_KEY}' or give every field",
                path=where or None,
            ) from None
    else:
        base = _preset(spec, name, base_name, _key(where, PRESET_KEY))
    if JOINTS_KEY in values:
        joints = _joint_map(values.pop(JOINTS_KEY), _key(where, JOINTS_KEY), base, base_name)
        base = dataclasses.replace(
            base, **{f: _mapped(getattr(base, f), joints) for f, per in fields.items() if per}
        )
    changes = {}
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(
                f"{_key(where, key)} is not a gain of {name}: its gains are "
                f"{', '.join(fields)} (and '{PRESET_KEY}', '{JOINTS_KEY}')",
                path=_key(where, key),
            )
        if fields[key]:
            items = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
            if len(items) == 0:
                raise ConfigError(
                    f"{_key(where, key)} = [] must hold one value or one per joint",
                    path=_key(where, key),
                )
            changes[key] = [_number(f"{_key(where, key)}[{i}]", v) for i, v in enumerate(items)]
        else:
            changes[key] = _number(_key(where, key), value)
    gains = dataclasses.replace(base, **changes)
    lengths = {
        f: np.size(getattr(gains, f))
        for f, per_joint in fields.items()
        if per_joint and np.size(getattr(gains, f)) > 1
    }
    if len(set(lengths.values())) > 1:
        (a, na), (b, nb) = sorted(lengths.items(), key=lambda kv: kv[1])[:: len(lengths) - 1]
        raise ConfigError(
            f"{_key(where, b)} has {nb} values but {_key(where, a)} has {na}: "
            "give one value per joint (every list the same length) or one value",
            path=_key(where, b),
        )
    try:
        validated = validate(controller, gains, num_joints or joint_count(gains))
    except ValueError as err:
        field = getattr(err, "path", None)
        if field and field.startswith(f"{name}."):  # validated_gains names fields name.field
            raise err.renamed(_key(where, field[len(name) + 1 :])) from None
        field = _key(where, field) if field else where or None
        raise ConfigError(_key(where, str(err)), path=field) from None
    return gains if num_joints is None else validated


def _mapped(value, joints):
    """A per-joint gain taken to the joints of ``joints`` (the base's joint numbers, from 1; a
    gain of one value serves every joint)."""
    values = [float(v) for v in np.asarray(value, dtype=float).reshape(-1)]
    return [values[min(j, len(values)) - 1] for j in joints]


def _joint_map(value, where, base, base_name):
    """The ``joints`` entry as a list of whole numbers, each a joint of ``base`` (1 .. its
    joint count; a base holding one value per field serves any joint count)."""
    if not isinstance(value, (list, tuple)) or not value:
        raise ConfigError(
            f"{where} = {value!r} must be a non-empty list of joint numbers (from 1), one per "
            "joint of the arm",
            path=where,
        )
    m = joint_count(base)
    what = f"preset {base_name}" if base_name else "the defaults"
    out = []
    for i, j in enumerate(value):
        whole = not isinstance(j, bool) and isinstance(j, (int, float)) and float(j) == int(j)
        if not whole:
            raise ConfigError(
                f"{where}[{i}] = {j!r} must be a whole joint number (from 1)", path=f"{where}[{i}]"
            )
        if m > 1 and not 1 <= int(j) <= m:
            raise ConfigError(
                f"{where}[{i}] = {j!r} is outside the allowed range [1, {m}]: {what} has "
                f"gains for {m} joints",
                path=f"{where}[{i}]",
            )
        if m == 1 and int(j) < 1:
            raise ConfigError(
                f"{where}[{i}] = {j!r} is outside the allowed range [1, inf)", path=f"{where}[{i}]"
            )
        out.append(int(j) if m > 1 else 1)
    return out


def check_joint_map(source, num_joints, where="gains"):
    """ConfigError naming ``where.joints`` when a gains mapping ``source`` maps another number
    of joints than the arm's ``num_joints`` (anything else passes: its lists are checked
    against the arm when the gains are validated)."""
    if not isinstance(source, Mapping) or JOINTS_KEY not in source:
        return
    joints = source[JOINTS_KEY]
    if isinstance(joints, (list, tuple)) and len(joints) != num_joints:
        raise ConfigError(
            f"{_key(where, JOINTS_KEY)} = {list(joints)} has {len(joints)} entries but the arm "
            f"has {num_joints} joints: give one source joint per joint of the arm",
            path=_key(where, JOINTS_KEY),
        )


def _preset(spec, name, preset, where):
    if not isinstance(preset, str) or preset not in spec.presets:
        raise ConfigError(
            f"{where} = {preset!r} is not a preset of {name}: choose one of "
            f"{', '.join(spec.presets)}",
            path=where,
        )
    return copy.deepcopy(spec.presets[preset])  # a caller's edits never reach the preset


def load_gains(controller, source=None, *, where="gains", num_joints=None):
    """The gains object of ``controller`` (a reference, see ``controllers.registry``);
    with ``num_joints``, validated for an arm of that many joints (its per-joint lists
    arrays of that length: the one check ``resolve_run`` makes).

    Args:
        source: None (the gains dataclass's defaults), a preset name, a path to a YAML gains
            file (``.yaml``/``.yml``), a mapping of gain fields (optionally with ``preset``), or
            a gains object of the controller's type (returned as is).
        where: how errors name the source (``--gains``, ``gains.cnftsm_sta``, ...).
        num_joints: n to validate the gains for; None: the gains as given (a mapping's
            checked for the joint count its own lists give).

    Raises ValueError naming the source and the field: an unknown preset or field, a value
    that is not a number, one outside the controller's limits, lists of different lengths.
    """
    spec = controller_spec(controller)
    name = controller_name(controller)
    if isinstance(source, (str, os.PathLike)) and str(source).endswith(GAINS_FILE_SUFFIXES):
        from ..yaml_files import load_mapping

        path = str(source)
        data = load_mapping(path, "gains", ["gain fields"])
        try:
            return _from_mapping(controller, data, "", num_joints)
        except ConfigError as err:
            raise err.within(f"gains file {path!r}: ", file=path) from None
    if source is None:
        return _from_mapping(controller, {}, where, num_joints)
    if isinstance(source, Mapping):
        return _from_mapping(controller, source, where, num_joints)
    if isinstance(source, spec.gains_type):
        gains = source
    elif isinstance(source, str):
        gains = _preset(spec, name, source, where)  # presets are checked by the tests
    else:
        gains = None
    if gains is not None:
        return gains if num_joints is None else validate(controller, gains, num_joints)
    raise ConfigError(
        f"{where} for {name} must be a preset name, a .yaml gains file, a "
        f"mapping of gain fields or a {spec.gains_type.__name__}, not "
        f"{type(source).__name__}",
        path=where,
    )


def trusted_gains(controller, mapping):
    """The validated gains ``gains_to_mapping`` gave as ``mapping``, rebuilt without a check
    (they were validated where their RunSpec was resolved: ``RunSpec.__reduce__``)."""
    spec = controller_spec(controller)
    fields = {f.name for f in dataclasses.fields(spec.gains_type) if f.init}
    return spec.gains_type(
        **{
            k: np.asarray(v, dtype=float) if isinstance(v, list) else v
            for k, v in mapping.items()
            if k in fields
        }
    )


def gains_to_mapping(gains) -> dict:
    """A gains object as plain data {field: list of floats | float}, which ``load_gains``
    reads back to an equal object (validated gains give their per-joint lists)."""
    out = {}
    for f in dataclasses.fields(gains):
        value = getattr(gains, f.name)
        if np.ndim(value) or isinstance(value, (list, tuple)):
            out[f.name] = [float(v) for v in np.asarray(value, dtype=float).reshape(-1)]
        else:
            out[f.name] = float(value)
    return out


def scenario_gains_source(scenario_gains, controller):
    """What a scenario's ``gains`` gives ``controller``: a preset name for every controller,
    or per controller (by name or reference) a preset name or a mapping of gain fields;
    None (the gains dataclass's defaults) for a controller the mapping does not list."""
    if isinstance(scenario_gains, str) or scenario_gains is None:
        return scenario_gains
    for key in (controller, controller_name(controller)):
        if key in scenario_gains:
            return scenario_gains[key]
    return None


def gains_where(scenario_gains, controller):
    """How errors name a scenario's ``gains`` for ``controller``: ``gains`` when it is one
    source for every controller, else ``gains.<controller>``."""
    if isinstance(scenario_gains, str):
        return "gains"
    return f"gains.{controller_name(controller)}"


def scenario_gains(scenario_gains, controller):
    """The gains object a scenario's ``gains`` gives ``controller`` (errors name the YAML path,
    e.g. ``gains.cnftsm_sta.k4[0]``)."""
    source = scenario_gains_source(scenario_gains, controller)
    where = gains_where(scenario_gains, controller)
    return load_gains(controller, source, where=where)


def describe_source(source):
    """A short label of a gains source, for logs and tables."""
    if source is None:
        return "defaults"
    if isinstance(source, (str, os.PathLike)):
        return str(source)
    if isinstance(source, Mapping):
        base = source.get(PRESET_KEY)
        changed = [k for k in source if k != PRESET_KEY]
        over = f"preset {base}" if base else "defaults"
        return f"{over} with {', '.join(changed)}" if changed else over
    return type(source).__name__
