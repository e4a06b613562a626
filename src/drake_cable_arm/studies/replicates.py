"""A reproduce study's noise replicates and identity.

Replicate i of a run is the same run with the scenario's sensor-noise ``seed`` + i (modulo
2^32): replicate 0 is the run itself. A scenario that draws no noise (``sensor.noise_std_deg``
empty or zero) does not depend on the seed and runs once. Replicates after the first are saved
under ``<out>/replicates/seed-<seed>/`` (``replicate_dir``), so that replicate 0 is where a
single run is and no two replicates share a file. ``study_identity`` is what
``reproduce.json`` holds.
"""

import dataclasses
import hashlib
import json
import os

from pydrake.common.yaml import yaml_dump_typed

from ..controllers import controller_name
from ..errors import ConfigError
from ..scenario.run_spec import resolve_run
from ..scenario.sensors import has_noise
from .identity import input_digests, input_files

MAX_REPLICATES = 1000
NOISE_FIELD = "sensor.noise_std_deg"  # what the seed draws, and all it draws


def seed_matters(scenario, varied=()):
    """Whether the runs of ``scenario`` depend on its seed: the seed draws the sensor noise
    and nothing else, so they do when the scenario draws some, or when one of ``varied`` (the
    dotted fields a study sets run by run) is that noise."""
    return has_noise(scenario.sensor) or any(k.startswith(NOISE_FIELD) for k in varied)


def no_noise_note(scenario, consequence):
    """The line a study prints when its seeds cannot differ: what that means for it."""
    return f"note: {scenario.name} draws no sensor noise ({NOISE_FIELD}){consequence}"


def replicate_dir(out_dir, run, replicate):
    """The folder a replicate's ``<scenario>/<controller>.npz`` is saved under: ``out_dir``
    itself for replicate 0, ``out_dir/replicates/seed-<seed>`` for the others."""
    if out_dir is None or replicate == 0:
        return out_dir
    return os.path.join(out_dir, "replicates", f"seed-{run.seed}")


def check_replicates(replicates, field="--replicates"):
    """``replicates`` as an int, or ConfigError unless it is a whole number in [1,
    MAX_REPLICATES]."""
    if isinstance(replicates, bool) or not isinstance(replicates, int):
        raise ConfigError(f"{field} = {replicates!r} is not a whole number", path=field)
    if not 1 <= replicates <= MAX_REPLICATES:
        raise ConfigError(
            f"{field} = {replicates} is outside the allowed range [1, {MAX_REPLICATES}] "
            "(sensor-noise seeds per scenario and controller)",
            path=field,
        )
    return replicates


def study_identity(scenarios, controllers, tasks, duration, replicates):
    """(hash, inputs, canonical text) of a reproduce study, as a campaign's manifest holds
    them: ``inputs`` {file: SHA-256} of every file it reads (each scenario's ``base:`` chain,
    its URDF and gains files, the plug-in modules), ``canonical`` the scenarios as resolved,
    the controllers, the duration, the replicates, every run's key and the inputs; ``hash``
    the first 16 hex digits of the canonical text's SHA-256."""
    files = [f for ref, s in scenarios.items() for f in input_files(ref, s, controllers)]
    inputs = input_digests(list(dict.fromkeys(files)))
    canonical = json.dumps(
        {
            "scenarios": {s.name: yaml_dump_typed(s) for s in scenarios.values()},
            "controllers": [controller_name(c) for c in controllers],
            "duration": duration,
            "replicates": replicates,
            "runs": sorted(
                f"{run.scenario.name}/{run.name}/seed-{run.seed}: {run.key}" for run, _ in tasks
            ),
            "inputs": inputs,
        },
        sort_keys=True,
    )
    return hashlib.sha256(canonical.encode()).hexdigest()[:16], inputs, canonical


def replicate_runs(runs, replicates=1):
    """[(RunSpec, replicate)] of every RunSpec of ``runs`` and its ``replicates`` - 1 noise
    replicates (see the module docstring)."""
    out = []
    for run in runs:
        out.append((run, 0))
        if not seed_matters(run.scenario):
            continue
        for i in range(1, replicates):
            seed = (int(run.scenario.seed) + i) % 2**32
            scenario = dataclasses.replace(run.scenario, seed=seed)
            out.append((resolve_run(scenario, run.controller, duration=run.duration), i))
    return out
