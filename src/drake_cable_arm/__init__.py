"""drake-cable-arm: a cable-driven manipulator and model-free TDE sliding-mode controllers in
Drake.

Packages, in the direction imports run (each uses only those above it):

- ``plant``: the arm (motor-cable drive, URDF and closed-form link models);
- ``controllers``: the TDE controllers, their laws, gains and registry;
- ``plugins``: the kept API for controller plug-ins (docs/controllers.md);
- ``scenario``: what a run is made of (schema, loading, references, sensors);
- ``loop``: building and running one closed loop, its logs;
- ``reporting``: metrics, tables and figures;
- ``studies``: many runs (the paper's reproduction, campaigns, margins, tuning; execution on a
  pool or a Dask cluster);
- ``bridge``: the LCM bridge to a robot (the controller and a simulated-hardware node);
- ``identify``: the arm's parameters fitted from a log of it;
- ``cli``: the ``drake-cable-arm`` command.
"""

# First of all: in the drake-cable-arm program, a signal during the imports below and the
# command's own is one line, exit 130 / 143 (``_startup``); as a library, nothing happens.
from . import _startup  # noqa: F401, I001 - imported for that effect, before anything else

# The public names, imported from here; each is loaded when first asked for, so that
# ``import drake_cable_arm`` stays light.
_PUBLIC = {
    "load_scenario": "scenario",
    "resolve_run": "scenario",
    "RunSpec": "scenario",
    "Scenario": "scenario",
    "AddCableArmPlant": "plant.cable_arm",
    "CableArmPlant": "plant.cable_arm",
    "PlantConfig": "plant.params",
    "make_controller": "controllers",
    "ControllerSpec": "controllers",
    "ControlLaw": "controllers",
    "MakeClosedLoop": "loop.closed_loop",
    "MakeController": "loop.closed_loop",
    "BuildClosedLoop": "loop.closed_loop",
    "run_scenario": "loop.simulate",
    "ConfigError": "errors",
    "SimulationDiverged": "errors",
}
__all__ = sorted(_PUBLIC) + ["__version__"]
# The subpackages and modules a user imports by name (``import drake_cable_arm.plugins``).
_MODULES = [
    "bridge",
    "cli",
    "controllers",
    "errors",
    "identify",
    "loop",
    "plant",
    "plugins",
    "reporting",
    "scenario",
    "studies",
]


def _version() -> str:
    """The installed distribution's version (importlib.metadata costs about 0.1 s to import and
    search, so it is read only when asked for)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drake-cable-arm")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


def __getattr__(name):
    if name == "__version__":
        globals()["__version__"] = value = _version()
        return value
    if name in _PUBLIC or name in _MODULES:
        import importlib

        if name in _MODULES:  # drake_cable_arm.plugins without importing it first
            return importlib.import_module(f".{name}", __name__)
        return getattr(importlib.import_module(f".{_PUBLIC[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    # The public names and modules, though none is imported yet (dir() would list almost
    # nothing of a lazily importing package).
    return sorted(set(__all__) | set(_MODULES) | {n for n in globals() if n.startswith("__")})
