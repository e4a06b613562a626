"""Tune files as data: what is tuned, against what, and with how many simulations; every key
is in docs/tuning.md. A *study* file has ``controllers: {name: {key: value, ...}, ...}`` in
place of ``controller``: one tune per controller, each entry overriding the shared keys.

The dataclasses below are the file's keys and defaults, loaded as a scenario is (``specs``:
the one strict loader, then ``yaml_load_typed``; distributions are ``pydrake.common.schema``'s);
every bad value is a ConfigError that names the file and the key's YAML path.
"""

import copy
import hashlib
import json
import os
from dataclasses import dataclass, field
from typing import Optional

from ...errors import ConfigError
from ...yaml_files import excerpt, plain
from .. import specs
from ..specs import number, whole

# The stated limits of a tune's size (a larger one is refused before anything runs).
MAX_BUDGET = 100_000  # simulations per tune
MAX_SAMPLES = 10_000  # robust.samples, held_out.samples
MAX_TRIES = 10_000  # draws per candidate before a generation gives up on it
MAX_POPSIZE = 1_000
MAX_RESTARTS = 20  # further CMA-ES runs (ipop doubles the population each time)
MAX_PLATEAU = 1_000  # generations of the plateau rule

BUILTIN_STUDIES = ("fair-comparison",)
RESTART_MODES = ("ipop", "seeds")


@dataclass
class Objective:
    """Weights of the cost of one run: rmse * sum_j RMSE_j (deg, metrics window 0) +
    tau_total_variation * sum_j sum_k |tau_m,k+1 - tau_m,k| (N m)."""

    rmse: float = field(default=1.0, metadata=number(0.0, low_open=False))
    tau_total_variation: float = field(default=0.0, metadata=number(0.0, low_open=False))


@dataclass
class Robust:
    """The candidate's objective over ``samples`` campaign samples (common random numbers: the
    same draws for every candidate): mean + worst_weight * worst. samples = 0: the scenario
    itself, unmodified by ``vary``."""

    samples: int = field(default=0, metadata=whole(0, MAX_SAMPLES))
    worst_weight: float = field(default=0.5, metadata=number(0.0, low_open=False))
    vary: dict = field(default_factory=dict)  # {path: schema distribution}, as a campaign's


@dataclass
class GainCondition:
    """Bounds of the TDE error |eps_dot_i| < delta1 + delta2 |s_i| in (21)-(22)."""

    delta1: float = field(default=0.01, metadata=number(0.0))
    delta2: float = field(default=0.01, metadata=number(0.0))


@dataclass
class HeldOut:
    """Samples drawn with another seed, on which start and best are compared after tuning."""

    samples: int = field(default=16, metadata=whole(1, MAX_SAMPLES))
    seed: int = field(default=1001, metadata=whole(0, specs.MAX_SEED))


@dataclass
class Stop:
    """The plateau rule: stop when the best objective of the run improved by less than
    ``plateau_tolerance`` (a fraction of it) over the last ``plateau_generations`` generations
    (0: no plateau rule; pycma's own criteria and the budget still stop)."""

    plateau_generations: int = field(default=5, metadata=whole(0, MAX_PLATEAU))
    plateau_tolerance: float = field(default=0.01, metadata=number(0.0, 1.0, low_open=False))


@dataclass
class TuneSpec:
    """One controller's tune, as read from a tune file (see the module docstring): the file's
    keys with their defaults (``scenario``, ``controller`` and ``search`` must be given), then
    ``source``, ``raw`` and ``inputs``."""

    scenario: str
    controller: str
    search: dict[str, list]
    start: str = "paper-experiment"
    set: dict = field(default_factory=dict)
    objective: Objective = field(default_factory=Objective)
    robust: Robust = field(default_factory=Robust)
    gain_condition: Optional[GainCondition] = None
    budget: int = field(default=200, metadata=whole(1, MAX_BUDGET))
    seed: int = field(default=1, metadata=whole(0, specs.MAX_SEED))
    popsize: Optional[int] = field(default=None, metadata=whole(3, MAX_POPSIZE))
    sigma0: float = field(default=0.25, metadata=number(0.0, 1.0))
    max_tries: int = field(default=100, metadata=whole(1, MAX_TRIES))
    held_out: Optional[HeldOut] = None
    compare_unmodified: bool = False
    stop: Stop = field(default_factory=Stop)
    restarts: int = field(default=0, metadata=whole(0, MAX_RESTARTS))
    restart_mode: str = "ipop"
    source: str = ""  # the file it came from (errors name it)
    raw: dict = field(default_factory=dict, repr=False)  # the file's values, for the hash
    inputs: dict = field(default_factory=dict, repr=False)  # {file: SHA-256} of files read

    def digest(self) -> str:
        """SHA-256 of everything that decides the result, the content of every file it reads
        included (a different one refuses an old DIR)."""
        text = json.dumps([self.raw, self.inputs], sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def runs_per_candidate(self) -> int:
        return max(1, self.robust.samples)


_NOT_IN_FILE = ("source", "raw", "inputs")
TOP_KEYS = tuple(k for k in TuneSpec.__dataclass_fields__ if k not in _NOT_IN_FILE)
STUDY_KEYS = tuple(k for k in TOP_KEYS if k != "controller") + ("controllers",)


@dataclass
class StudySpec:
    """Several tunes with one budget and objective (a study file)."""

    name: str
    tunes: list[TuneSpec]
    source: str = ""


def load_tune_file(name_or_path):
    """A TuneSpec or StudySpec from a built-in study name or a YAML file; ValueError naming the
    file and the key otherwise."""
    return specs.load_spec(name_or_path, BUILTIN_STUDIES, __package__, "tune", _load)


def _load(data, path):
    if "controllers" not in data:
        specs.check_keys(data, TOP_KEYS, "tune")
        return _tune(path, data, "")
    specs.check_keys(data, STUDY_KEYS, "tune")
    entries = data["controllers"]
    if not isinstance(entries, dict) or not entries:
        raise ConfigError(
            f"controllers = {excerpt(entries)} must be a mapping "
            "{controller: {key: value}} with at least one controller",
            path="controllers",
        )
    shared = {k: v for k, v in data.items() if k != "controllers"}
    tunes = []
    for name, overrides in entries.items():
        prefix = f"controllers.{name}."
        overrides = {} if overrides is None else overrides
        if not isinstance(overrides, dict):
            raise ConfigError(
                f"controllers.{name} = {excerpt(overrides)} must be a mapping", path=prefix[:-1]
            )
        specs.check_keys(overrides, STUDY_KEYS[:-1], "tune", prefix)
        merged = {**copy.deepcopy(shared), **overrides, "controller": name}
        tunes.append(_tune(path, merged, prefix))
    return StudySpec(os.path.splitext(os.path.basename(path))[0], tunes, path)


def _tune(path, data, prefix):
    """A TuneSpec of one merged mapping; values checked by type and range here, by meaning in
    ``tune.validate`` (which knows the controller and the arm)."""
    for key in ("scenario", "controller", "search"):
        if key not in data:
            raise ConfigError(f"{prefix}{key} is missing", path=prefix + key)
    folder = os.path.dirname(path)
    scenario = specs.relative(specs.text(f"{prefix}scenario", data["scenario"]), folder)
    start = specs.relative(specs.text(f"{prefix}start", data.get("start", TuneSpec.start)), folder)
    specs.text(f"{prefix}controller", data["controller"])
    search = data["search"]
    if not isinstance(search, dict) or not search:
        raise ConfigError(
            f"{prefix}search = {excerpt(search)} must map gain fields to [low, high]",
            path=f"{prefix}search",
        )
    typed_data = {k: v for k, v in data.items() if k != "search"}
    robust = data.get("robust")
    vary = robust.get("vary") if isinstance(robust, dict) else None
    if isinstance(robust, dict):  # its vary is loaded as a campaign's (specs.load_vary)
        typed_data["robust"] = {k: v for k, v in robust.items() if k != "vary"}
    defaults = TuneSpec(scenario="", controller="", search={})
    spec = specs.typed(TuneSpec, typed_data, prefix, defaults)
    spec.search = dict(search)
    spec.set = specs.dotted_mapping(f"{prefix}set", spec.set)
    spec.robust.vary = specs.load_vary(vary, f"{prefix}robust.vary")
    spec.scenario, spec.start, spec.source = scenario, start, path
    if spec.restart_mode not in RESTART_MODES:
        name = f"{prefix}restart_mode"
        raise ConfigError(
            f"{name} = {spec.restart_mode!r} is not allowed: use {' or '.join(RESTART_MODES)}",
            path=name,
        )
    spec.raw = {**plain(data), "scenario": scenario, "start": start}
    _check_values(spec, prefix)
    return spec


def _check_values(spec, prefix):
    """What one field's range cannot say: weights, samples and seeds that contradict."""
    if spec.objective.rmse == 0.0 and spec.objective.tau_total_variation == 0.0:
        raise ConfigError(
            f"{prefix}objective: every weight is 0, nothing to minimise", path=f"{prefix}objective"
        )
    if spec.robust.vary and spec.robust.samples == 0:
        raise ConfigError(
            f"{prefix}robust.samples = 0 but robust.vary is given: set how many "
            "samples the objective is computed over (>= 1)",
            path=f"{prefix}robust.samples",
        )
    if spec.held_out is not None:
        if not spec.robust.vary:
            raise ConfigError(
                f"{prefix}held_out: held-out samples need robust.vary (what "
                "differs between samples)",
                path=f"{prefix}held_out",
            )
        if spec.held_out.seed == spec.seed:
            raise ConfigError(
                f"{prefix}held_out.seed = {spec.held_out.seed} is the tuning "
                "seed: held-out samples need another seed",
                path=f"{prefix}held_out.seed",
            )
