"""The first run on a new arm or new simulator settings checks its integrator, once.

A scenario whose plant (its URDF's content, its motors, cables, friction, ...) or simulator
block no built-in scenario uses may be one the default integrator does not handle (a stiffer
cable, a lighter link). ``first_run_check`` then runs ``check_integrator`` over its first
``FIRST_RUN_S`` and prints the deviation; the result is cached by the content of those blocks
in ``cache_dir()`` so that the check is not repeated (a cached warning is printed again, the
check is not re-run). A cache that cannot be read or written, or an entry that is not what this
module writes (``cached_check``: a FIFO, a list, a mistyped field, a shorter check), only means
the check runs again.
"""

import contextlib
import copy
import hashlib
import json
import math
import os
import stat

from pydrake.common.yaml import yaml_dump_typed

from ..errors import ConfigError
from ..files import atomic_write, file_kind, read_regular
from ..plant.arm_model import default_urdf_path
from ..yaml_files import printable

FIRST_RUN_S = 1.0
MAX_CACHE_BYTES = 100_000  # an entry is a few hundred bytes
MAX_REPORT_CHARS = 2_000
CACHE_ENV = "DRAKE_CABLE_ARM_CACHE"


def cache_dir() -> str:
    """$DRAKE_CABLE_ARM_CACHE, else $XDG_CACHE_HOME/drake-cable-arm, else
    ~/.cache/drake-cable-arm."""
    if os.environ.get(CACHE_ENV):
        return os.environ[CACHE_ENV]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "drake-cable-arm")


def settings_key(scenario) -> str:
    """A digest of the scenario's plant (its URDF by content) and simulator blocks."""
    plant = copy.deepcopy(scenario.plant)
    path = plant.urdf or default_urdf_path()
    try:
        plant.urdf = hashlib.sha256(read_regular(path, "urdf")).hexdigest()
    except (OSError, ValueError):
        plant.urdf = path
    text = yaml_dump_typed(plant) + "\n" + yaml_dump_typed(scenario.simulator)
    return hashlib.sha256(text.encode()).hexdigest()


def _builtin_keys():
    from ..scenario import BUILTIN, load_scenario

    return {settings_key(load_scenario(name)) for name in BUILTIN}


def _cache_path(key):
    return os.path.join(cache_dir(), "integrator-checks", f"{key[:32]}.json")


def cached_check(path, span):
    """The cache entry at ``path`` as data: {"trusted", "report", "max_dev_deg", "duration"}
    when it is a regular file holding a JSON mapping whose fields have their types (a bool, a
    str, a finite number >= 0, a span >= ``span`` s) and agree (``trusted`` is the deviation
    within WARN_DEG); else None, and the check is run again. An entry written by a check over
    less than ``span`` (a shorter run's) does not stand in for it. An entry that is a FIFO, a
    device or a folder (planted: the package writes files) is refused (ConfigError, one line)
    without being opened."""
    from .integrator_check import WARN_DEG

    try:
        mode = os.stat(path).st_mode  # (a stat never blocks, not even on a FIFO)
    except OSError:
        return None
    if not stat.S_ISREG(mode):
        raise ConfigError(
            f"the integrator cache entry {path!r} is {file_kind(mode)}, not a regular file: "
            f"remove it, or set {CACHE_ENV} to another folder",
            path=CACHE_ENV,
        )
    try:
        data = json.loads(read_regular(path, "integrator cache entry", MAX_CACHE_BYTES))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict):
        return None
    trusted, report = data.get("trusted"), data.get("report")
    dev, covered = data.get("max_dev_deg"), data.get("duration")
    numbers = all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x >= 0
        for x in (dev, covered)
    )
    if not (isinstance(trusted, bool) and isinstance(report, str) and numbers):
        return None
    if trusted != (dev <= WARN_DEG) or covered < span - 1e-9 or len(report) > MAX_REPORT_CHARS:
        return None
    return data


def first_run_check(run, log=print):
    """Runs and prints the integrator check over the first FIRST_RUN_S (at most the run's
    duration) of the resolved ``run`` (a RunSpec) when its plant or simulator block is new
    (see the module docstring); returns the IntegratorCheck, the cached report (a str), or
    None when there was nothing to check. A run that fails within that time raises its
    verified cause (the run itself would fail the same way: the same settings, the same
    seed). The cache is data (``cached_check``); its report is printed with its control
    characters escaped (``printable``)."""
    from .integrator_check import check_integrator

    scenario = run.scenario
    key = settings_key(scenario)
    if key in _builtin_keys():
        return None
    path = _cache_path(key)
    span = min(FIRST_RUN_S, run.duration)
    cached = cached_check(path, span)
    if cached is not None:
        report = printable(cached["report"])
        if not cached["trusted"]:
            log(f"first run on these settings, checked before (cached): {report}")
        return report
    check = check_integrator(run, span)
    report = check.report()
    log(f"first run on this arm / simulator setting: {report}", flush=True)
    record = {
        "trusted": check.trusted,
        "report": report,
        "max_dev_deg": check.max_dev_deg,
        "duration": check.duration,
    }
    with contextlib.suppress(OSError):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        atomic_write(path, lambda f: json.dump(record, f, indent=1))
    return check
