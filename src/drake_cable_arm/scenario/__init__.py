"""What a run is made of: the scenario schema (configuration only), its loading from YAML, the
reference and disturbance sources it describes, and the encoder sensor model.

``from drake_cable_arm.scenario import load_scenario, Scenario`` imports configuration only.
"""

from .loading import BUILTIN, PAPER_SCENARIOS, load_scenario
from .run_spec import RunSpec, resolve_run
from .schema import Scenario, SensorConfig

__all__ = [
    "BUILTIN",
    "PAPER_SCENARIOS",
    "RunSpec",
    "Scenario",
    "SensorConfig",
    "load_scenario",
    "resolve_run",
]
