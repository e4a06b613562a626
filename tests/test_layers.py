"""The package's layers: imports run one way, and configuration imports nothing that builds.

These tests guard against an import that runs up the layers (a plant module importing a
controller, the scenario schema importing the closed loop, running code importing a study),
a configuration module (the scenario schema, the plant parameters) that pulls in Drake's
builders, the controllers or the plant, and a new top-level module that belongs to no layer.
Every module's imports are read with ``ast`` (including imports inside functions), so a lazy
import cannot hide; loading the scenarios is also checked in a fresh interpreter.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import drake_cable_arm

PACKAGE = Path(drake_cable_arm.__file__).parent

# Lowest first; peers share a rank. A module may import its own rank and the ranks before it,
# never after. (The bridge runs the controllers against hardware: a study's peer; ``plugins``,
# the kept plug-in API, re-exports names of the controllers: their peer.)
RANKS = [
    ["utilities"],
    ["plant"],
    ["controllers", "plugins"],
    ["scenario"],
    ["loop"],
    ["reporting"],
    ["studies", "bridge", "identify"],
    ["cli"],
]
LAYERS = [layer for rank in RANKS for layer in rank]
RANK = {layer: i for i, rank in enumerate(RANKS) for layer in rank}
UTILITIES = {
    "",
    "__version__",
    "_lazy",
    "_startup",
    "_validation",
    "errors",
    "files",
    "models",
    "yaml_files",
}

# Configuration: plain data that a YAML file can hold. They may import these ...
CONFIG_MODULES = ["drake_cable_arm.scenario.schema", "drake_cable_arm.plant.params"]
CONFIG_MAY_IMPORT = {
    "drake_cable_arm._validation",
    "drake_cable_arm.errors",
    "drake_cable_arm.plant.params",
    "drake_cable_arm.scenario.schema",
}
# ... and of Drake only its schema / YAML types and the simulator's configuration (with
# the list of integration schemes it checks against).
CONFIG_MAY_IMPORT_FROM_DRAKE = {
    "pydrake.common",
    "pydrake.common.schema",
    "pydrake.common.yaml",
    "pydrake.systems.analysis",
}


def layer_of(module):
    """The layer of a dotted name inside the package (drake_cable_arm.X...)."""
    parts = module.split(".")
    assert parts[0] == "drake_cable_arm", module
    top = parts[1] if len(parts) > 1 else ""
    if top in UTILITIES:
        return "utilities"
    if top == "__main__":
        return "cli"
    assert top in LAYERS, (
        f"{module}: the top-level name {top!r} is in no layer; add it to "
        f"tests/test_layers.py (and README's Layout)"
    )
    return top


def module_name(path):
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path):
    """(imported module, imported names) of every import statement in the file; relative
    imports resolved against the file's package."""
    name = module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            names = tuple(alias.name for alias in node.names)
            if node.module is None:  # from . import a, b: each a module of the package
                out += [(f"{target}.{n}", ()) for n in names]
            else:
                out.append((target, names))
    return out


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_the_package_has_modules_in_every_layer():
    layers = {layer_of(module_name(p)) for p in MODULES}
    assert layers == set(LAYERS)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_imports_run_down_the_layers(path):
    mine = layer_of(module_name(path))
    for target, _ in imports_of(path):
        if target.split(".")[0] == "drake_cable_arm":
            assert RANK[layer_of(target)] <= RANK[mine], (
                f"{module_name(path)} ({mine}) imports {target} ({layer_of(target)}), "
                "a higher layer"
            )


@pytest.mark.parametrize("module", CONFIG_MODULES)
def test_configuration_imports_nothing_that_builds(module):
    path = PACKAGE.parent / (module.replace(".", "/") + ".py")
    for target, names in imports_of(path):
        root = target.split(".")[0]
        if root == "drake_cable_arm":
            assert target in CONFIG_MAY_IMPORT, f"{module} imports {target}"
        elif root == "pydrake":
            assert target in CONFIG_MAY_IMPORT_FROM_DRAKE, f"{module} imports {target}"
            if target == "pydrake.systems.analysis":
                assert set(names) <= {"SimulatorConfig", "GetIntegrationSchemes"}, (
                    f"{module} imports {names}"
                )


def test_loading_the_scenarios_builds_nothing():
    """In a fresh interpreter: import the scenario package and load every built-in scenario;
    neither Drake's multibody nor the package's controllers, plant builders or loop load."""
    code = (
        "import sys\n"
        "from drake_cable_arm.scenario import BUILTIN, load_scenario\n"
        "[load_scenario(name) for name in BUILTIN]\n"
        "print('\\n'.join(sorted(sys.modules)))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    loaded = set(proc.stdout.split())
    assert "drake_cable_arm.scenario.schema" in loaded  # it did run
    forbidden = {
        "pydrake.multibody",
        "pydrake.geometry",
        "drake_cable_arm.controllers",
        "drake_cable_arm.plant.cable_arm",
        "drake_cable_arm.plant.arm_model",
        "drake_cable_arm.plant.cable_drive",
        "drake_cable_arm.loop",
        "drake_cable_arm.scenario.sources",
        "drake_cable_arm.scenario.sensors",
    }
    assert not {m for m in loaded for f in forbidden if m == f or m.startswith(f + ".")}


def test_the_plug_in_api_imports_without_drake_systems():
    """A plug-in's module (examples/tde_pd.py) needs the plug-in API (drake_cable_arm.plugins):
    in a fresh interpreter it imports, and the example plug-in loads, without pydrake.systems
    (a law is plain Python, testable without Drake)."""
    code = (
        "import sys\n"
        "from drake_cable_arm.plugins import *\n"
        "from drake_cable_arm.plugins import __all__\n"
        "assert len(__all__) >= 11\n"
        "spec = controller_spec('examples/tde_pd.py:TDE_PD')\n"
        "print(spec.title)\n"
        "print('\\n'.join(sorted(sys.modules)))\n"
    )
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=root
    )
    assert proc.returncode == 0, proc.stderr
    loaded = set(proc.stdout.split())
    assert "drake_cable_arm.controllers.law" in loaded
    assert not {m for m in loaded if m == "pydrake.systems" or m.startswith("pydrake.systems.")}


# What `drake-cable-arm --help` (and so every command's start, every subprocess test and
# spawned worker) must not pay for: each is loaded by the command that needs it.
NOT_AT_START = ("scipy", "matplotlib", "pyarrow", "pandas", "dask", "distributed", "lcm", "cma")


def test_the_command_line_starts_without_the_heavy_dependencies():
    """--help in a fresh interpreter loads none of NOT_AT_START (measured with -X importtime:
    the modules it imported; benchmarks/startup.py measures the time)."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "drake_cable_arm", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = {
        line.rsplit("|", 1)[1].strip().split(".")[0]
        for line in proc.stderr.splitlines()
        if line.startswith("import time:") and "|" in line
    }
    assert "drake_cable_arm" in loaded and "pydrake" in loaded
    assert not loaded & set(NOT_AT_START), sorted(loaded & set(NOT_AT_START))
