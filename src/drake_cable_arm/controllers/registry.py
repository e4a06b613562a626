"""Finding a controller from a reference string: a built-in name, an installed plug-in's name
(entry-point group ``drake_cable_arm.controllers``), ``package.module:NAME`` or
``path/to/file.py:NAME`` (NAME a ``ControllerSpec``).

Resolution is a pure function of the string: a spawned worker given the same reference finds
the same controller (a file path resolves from the current directory, which spawned workers
share; ``canonical_reference`` makes it absolute before it travels further). Nothing is
registered by side effect.
"""

import functools
import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import re
import sys

from ..errors import ConfigError
from ..files import check_regular
from ..yaml_files import excerpt, one_line
from . import cnftsm_sta, nftsm_fast, sm_sta
from .spec import ControllerSpec

ENTRY_POINT_GROUP = "drake_cable_arm.controllers"

BUILTIN = {
    "cnftsm_sta": ControllerSpec(
        cnftsm_sta.LAW,
        cnftsm_sta.CnftsmStaGains,
        cnftsm_sta.PRESETS,
        "Proposed (TDE + CNFTSM + modified STA)",
        "tab:red",
    ),
    "sm_sta": ControllerSpec(
        sm_sta.LAW, sm_sta.SmStaGains, sm_sta.PRESETS, "Controller 2 (TDE + SM + STA)", "tab:blue"
    ),
    "nftsm_fast": ControllerSpec(
        nftsm_fast.LAW,
        nftsm_fast.NftsmFastGains,
        nftsm_fast.PRESETS,
        "Controller 3 (TDE + NFTSM + fast TSM)",
        "tab:green",
        sliding_unit="rad",
    ),
}

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
FORMS = "a built-in name, an installed plug-in, package.module:NAME or path/to/file.py:NAME"


def _entry_points():
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def installed():
    """{name: ControllerSpec} of the installed plug-ins (entry-point group
    ``drake_cable_arm.controllers``), in name order; a plug-in that fails to load is a
    ValueError naming it."""
    return {name: controller_spec(name) for name in sorted(_entry_points()) if name not in BUILTIN}


def registered():
    """{name: ControllerSpec} of the built-ins, then the installed plug-ins."""
    return {**BUILTIN, **installed()}


def _as_spec(obj, ref):
    if isinstance(obj, ControllerSpec):
        spec = obj
    else:
        missing = [a for a in ("law", "gains_type", "presets", "title") if not hasattr(obj, a)]
        if missing:
            raise ConfigError(
                f"controller = {ref!r} is a {type(obj).__name__}, not a ControllerSpec "
                f"(it has no {', '.join(missing)})",
                path="controller",
            )
        try:
            spec = ControllerSpec(
                obj.law,
                obj.gains_type,
                dict(obj.presets),
                obj.title,
                getattr(obj, "color", None),
                getattr(obj, "name", None),
                getattr(obj, "sliding_unit", "rad/s"),
            )
        except Exception as err:  # noqa: BLE001 - a duck-typed object is named, not a traceback
            raise ConfigError(
                f"controller = {ref!r}: its {type(obj).__name__} is not a ControllerSpec "
                f"and cannot be read as one ({_error(err)})",
                path="controller",
            ) from None
    _check_spec(spec, ref)
    return spec


def _check_spec(spec, ref):
    """What every later step relies on, checked once, named by the reference."""
    problems = []
    if not isinstance(spec.gains_type, type):
        problems.append(f"gains_type {excerpt(spec.gains_type)} is not a class")
    if not isinstance(spec.presets, dict) or not spec.presets:
        problems.append(
            f"presets = {excerpt(spec.presets)} must be a non-empty mapping {{name: gains object}}"
        )
    elif isinstance(spec.gains_type, type):
        for name, preset in spec.presets.items():
            if not isinstance(name, str) or not isinstance(preset, spec.gains_type):
                problems.append(
                    f"presets[{excerpt(name)}] must be a {spec.gains_type.__name__} under a name"
                )
                break
    if not isinstance(spec.title, str):
        problems.append(f"title = {excerpt(spec.title)} must be a string")
    law_name = getattr(spec.law, "name", None)
    if spec.name is None and not isinstance(law_name, str):
        problems.append("its law has no name and the spec gives none")
    if problems:
        raise ConfigError(f"controller = {ref!r}: {'; '.join(problems)}", path="controller")


def _error(err):
    """An exception as one line: its type and message, and where in the file it was raised."""
    where = ""
    if not isinstance(err, SyntaxError):  # its message names the file and line already
        tb = err.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        if tb is not None:
            name = os.path.basename(tb.tb_frame.f_code.co_filename)
            where = f" (line {tb.tb_lineno} of {name})"
    if isinstance(err, SystemExit):
        return f"it calls sys.exit({err.code!r}) at import{where}"
    message = one_line(err, 200)
    return f"{type(err).__name__}{': ' + message if message else ''}{where}"


def _contained(what, ref, run):
    """``run()``; any exception it raises (SyntaxError, SystemExit and KeyboardInterrupt too,
    but not a real SIGINT/SIGTERM, which stops the job) becomes one ConfigError naming
    ``what``."""
    try:
        return run()
    except ValueError:
        raise
    except BaseException as err:  # noqa: BLE001 - a broken plug-in is named, not a traceback
        if isinstance(err, KeyboardInterrupt) and hasattr(err, "signum"):
            raise  # the Interrupted of a real SIGINT/SIGTERM (studies.execution)
        raise ConfigError(
            f"controller = {ref!r}: {what} fails to load: {_error(err)}", path="controller"
        ) from None


def _is_file(where):  # the module part of a where:NAME reference is a file path
    return where.endswith(".py") or "/" in where or os.sep in where


def _import(where, ref):
    try:
        return importlib.import_module(where)
    except ImportError as err:
        raise ConfigError(
            f"controller = {ref!r}: cannot import {where!r} ({err})", path="controller"
        ) from None


def _file_module(path, ref):
    path = os.path.abspath(path)
    check_regular(path, f"controller = {ref!r}: file", field="controller")
    stem = re.sub(r"\W", "_", os.path.splitext(os.path.basename(path))[0])
    name = f"_drake_cable_arm_plugin_{stem}_{hashlib.sha1(path.encode()).hexdigest()[:10]}"
    if name in sys.modules:
        return sys.modules[name]
    module_spec = importlib.util.spec_from_file_location(name, path)
    if module_spec is None or module_spec.loader is None:
        raise ConfigError(
            f"controller = {ref!r}: {path!r} is not a Python module", path="controller"
        )
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module  # dataclasses and pickling look classes up here
    try:
        _contained(f"the plug-in file {path!r}", ref, lambda: _run_file(module_spec, module))
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def _run_file(module_spec, module):
    """Runs a plug-in file's module without writing its bytecode beside it: a command writes
    only inside the folder the user named, and ``__pycache__/`` next to the user's file would
    be a stray output (``sys.dont_write_bytecode`` is restored after)."""
    previous, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        module_spec.loader.exec_module(module)
    finally:
        sys.dont_write_bytecode = previous


def _load(ref):
    """(key, spec) of a reference; see the module docstring."""
    if ref in BUILTIN:
        return ref, BUILTIN[ref]
    if ":" in ref:
        where, _, attr = ref.rpartition(":")
        if _is_file(where):
            module = _file_module(where, ref)
        else:
            module = _contained(f"the module {where!r}", ref, lambda: _import(where, ref))
        if not hasattr(module, attr):
            raise ConfigError(f"controller = {ref!r}: {where} has no {attr!r}", path="controller")
        spec = _contained(f"{attr} of {where!r}", ref, lambda: _as_spec(getattr(module, attr), ref))
        key = spec.key
    else:
        eps = _entry_points()
        if ref not in eps:
            names = list(BUILTIN) + [n for n in sorted(eps) if n not in BUILTIN]
            raise ConfigError(
                f"controller = {ref!r} is unknown: choose one of {', '.join(names)} (or {FORMS})",
                path="controller",
            )
        spec = _contained(
            f"the installed plug-in {eps[ref].value!r}",
            ref,
            lambda: _as_spec(eps[ref].load(), ref),
        )
        key = ref
    if not _NAME.match(key):
        raise ConfigError(
            f"controller = {ref!r}: its name {key!r} must be a plain file name "
            "(letters, digits, '_', '-', '.')",
            path="controller",
        )
    if key in BUILTIN and spec is not BUILTIN[key]:
        raise ConfigError(
            f"controller = {ref!r}: its name {key!r} is a built-in controller's; "
            "give the ControllerSpec another name",
            path="controller",
        )
    return key, spec


_RESOLVED = {}  # name -> spec of every reference resolved in this process


@functools.cache
def _resolve(ref):
    key, spec = _load(ref)
    _RESOLVED[key] = spec
    return key, spec


def find_spec(name):
    """The ControllerSpec filed under ``name`` (a built-in, an installed plug-in, or a
    reference this process has resolved), or None; for reports keyed by name."""
    if name in BUILTIN or name in _RESOLVED:
        return BUILTIN.get(name) or _RESOLVED[name]
    try:
        return controller_spec(name)
    except ValueError:
        return None


def controller_title(name) -> str:
    """The controller's name for a reader (every legend, table and summary): the ``title`` of
    the ControllerSpec filed under, or referenced by, ``name``; ``name`` itself when none is
    found or its title is empty."""
    return getattr(find_spec(name), "title", None) or name


def _checked(ref):
    if not isinstance(ref, str):
        raise ConfigError(
            f"controller = {ref!r} must be a name or reference string ({FORMS})", path="controller"
        )
    return _resolve(ref)


def controller_spec(ref) -> ControllerSpec:
    """The ControllerSpec of the reference ``ref``; ValueError naming it otherwise."""
    return _checked(ref)[1]


def controller_name(ref) -> str:
    """The name ``ref``'s outputs are filed under (``cnftsm_sta``, a plug-in's law name...)."""
    return _checked(ref)[0]


def canonical_reference(ref) -> str:
    """``ref`` with a file path made absolute (relative to the current directory), so it
    resolves the same from any working directory."""
    where, sep, attr = ref.rpartition(":")
    if sep and _is_file(where):
        return f"{os.path.abspath(where)}:{attr}"
    return ref


def source_file(ref):
    """The file of the plug-in module ``ref`` resolves to (None: a built-in controller), so
    that a study's identity holds its content."""
    if not isinstance(ref, str) or ref in BUILTIN:
        return None
    where, sep, _ = ref.rpartition(":")
    if sep and _is_file(where):
        return os.path.abspath(where)
    spec = controller_spec(ref)
    module = sys.modules.get(getattr(spec.law, "__module__", "") or "")
    if module is None:
        module = sys.modules.get(type(spec.law).__module__)
    path = getattr(module, "__file__", None)
    return os.path.abspath(path) if path else None


def presets(ref):
    """The gain preset names of controller ``ref``."""
    return list(controller_spec(ref).presets)
