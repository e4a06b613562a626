"""What a run is made of: the scenario schema (configuration only), its loading from YAML, the
reference and disturbance sources it describes, and the encoder sensor model.

``from drake_cable_arm.scenario import load_scenario, Scenario`` imports configuration only.
"""

from .loading import BUILTIN, PAPER_SCENARIOS, load_scenario
from .schema import Scenario, SensorConfig


def __getattr__(name):
    # The resolved run reads the arm's URDF (pydrake.multibody): imported when asked for, so
    # that loading a scenario stays configuration only.
    if name in ("RunSpec", "resolve_run"):
        from . import run_spec

        return getattr(run_spec, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BUILTIN",
    "PAPER_SCENARIOS",
    "RunSpec",
    "Scenario",
    "SensorConfig",
    "load_scenario",
    "resolve_run",
]
