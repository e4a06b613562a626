"""Deprecated: the single-run engine is ``studies.evaluate`` (and the Runner
``studies.driver``); these names still load from here, with a DeprecationWarning."""

import importlib
import warnings

MOVED = dict.fromkeys(
    ("RunTask", "evaluate", "evaluate_task", "metric_columns", "scenario_text")
    + ("load_task_scenario", "task_gains"),
    "evaluate",
) | {"Runner": "driver"}


def moved(name, where):
    """The object ``name`` now in ``studies.<MOVED[name]>``, with a DeprecationWarning naming
    both places."""
    module = f"drake_cable_arm.studies.{MOVED[name]}"
    warnings.warn(
        f"{where}.{name} is deprecated: import it from {module}", DeprecationWarning, stacklevel=3
    )
    return getattr(importlib.import_module(module), name)


def __getattr__(name):
    if name in MOVED:
        return moved(name, __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
