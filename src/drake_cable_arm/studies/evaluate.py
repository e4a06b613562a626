"""The single-run engine of every study: a task (a ``RunSpec`` resolved in the parent, a sample
index, extra columns) in, one row out. A failed run is a row with ``diverged = True``, the time
it failed at and its verified cause (``loop.failure``), never an exception; its metrics are NaN
and its verdict ``diverged``. The row's columns: docs/campaigns.md ("Output", ``runs.parquet``),
then ``build_time`` (s).
"""

import functools
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load_typed

from ..controllers import gains_to_mapping, load_gains
from ..controllers.gains import PRESET_KEY, scenario_gains
from ..errors import FAILURE_CAUSES, SimulationDiverged
from ..scenario.schema import Scenario
from .campaign.paths import with_values


def scenario_text(scenario):
    """A Scenario as the YAML text a task carries (and ``samples/<i>.yaml`` holds)."""
    return yaml_dump_typed(scenario)


def load_task_scenario(scenario, values=None):
    """A Scenario from YAML text, a mapping, or a Scenario, with {path: value} ``values`` set
    on a copy. YAML text is parsed once per worker (the last few texts are kept)."""
    if isinstance(scenario, dict):
        scenario = yaml_dump(scenario)
    if isinstance(scenario, str):
        scenario = _parsed(scenario)
    return with_values(scenario, values or {}, "values")


@functools.lru_cache(maxsize=4)
def _parsed(text):
    return yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())


def task_gains(controller, scenario, gains):
    """The gains object: the scenario's for ``controller`` (``gains`` None), a preset name,
    a gains file or object, or a mapping of gain fields laid over the scenario's gains (over
    its key ``preset`` when it has one)."""
    if gains is None:
        return scenario_gains(scenario.gains, controller)
    if isinstance(gains, dict) and PRESET_KEY not in gains:
        merged = gains_to_mapping(scenario_gains(scenario.gains, controller))
        for k, v in gains.items():
            merged[k] = np.asarray(v, dtype=float).tolist() if np.ndim(v) else v
        gains = merged
    return load_gains(controller, gains, where="gains")


def evaluate(
    scenario, controller, gains=None, sample=0, columns=None, keep_error=False, values=None
):
    """Runs one controller on one scenario and returns its row (see the module docstring);
    the arguments are ``RunTask``'s."""
    return evaluate_task(RunTask(scenario, controller, gains, sample, columns, keep_error, values))


def resolve_task_run(scenario, controller, gains=None, values=None):
    """The RunSpec of a run given as data (``RunTask``'s fields), resolved here."""
    from ..scenario.run_spec import resolve_run

    scenario = load_task_scenario(scenario, values)
    return resolve_run(
        scenario, controller, task_gains(controller, scenario, gains), gains_field="gains"
    )


@dataclass(frozen=True)
class Task:
    """One run of a study as a worker takes it: the ``RunSpec`` resolved in the parent (it
    pickles whole, for a spawned pool and Dask), the sample index the row carries, extra
    {column: value} copied into the row, and ``keep_error``: also return ``t`` and ``e_deg``."""

    run: object
    sample: int = 0
    columns: dict | None = None
    keep_error: bool = False

    @property
    def controller(self):
        return self.run.controller

    def resolved(self):
        return self


@dataclass(frozen=True)
class RunTask:
    """One run as data, ``resolved()`` to its ``Task`` where it is called (a Runner resolves it
    in the parent, before it travels).

    Attributes:
        scenario: YAML text of a scenario, a mapping of one, or a Scenario.
        controller: a controller name or plug-in reference.
        gains: None (the scenario's preset), a preset name, or a mapping of gain fields
            (per-joint lists or floats) over the scenario's preset.
        sample: the sample index the row carries.
        columns: extra {column: value} copied into the row (e.g. the varied values).
        keep_error: also return ``t`` and ``e_deg`` (arrays) in the row, for figures.
        values: {dotted path: value} set on (a copy of) the scenario first.
    """

    scenario: object
    controller: str
    gains: object = None
    sample: int = 0
    columns: dict | None = None
    keep_error: bool = False
    values: dict | None = None

    def resolved(self):
        run = resolve_task_run(self.scenario, self.controller, self.gains, self.values)
        return Task(run, self.sample, self.columns, self.keep_error)


def resolved_task(task, name="task"):
    """The ``Task`` of ``task`` (a ``RunTask`` resolved here); TypeError for anything else."""
    if not isinstance(task, (Task, RunTask)):
        raise TypeError(f"{name} = {type(task).__name__} must be a Task or RunTask")
    return task.resolved()


def evaluate_task(task) -> dict:
    """The row of a ``Task`` (or of a ``RunTask``, resolved here; see the module docstring):
    a diverged run is a row."""
    from ..loop.simulate import run_scenario
    from ..reporting.metrics import compute_metrics
    from ..reporting.stability import judge, run_verdict

    start = time.perf_counter()
    task = resolved_task(task)
    run = task.run
    row = first_columns(task.sample, run.controller, task.columns)
    try:
        result = run_scenario(run)
    except SimulationDiverged as err:
        if err.cause not in FAILURE_CAUSES:  # run_scenario verifies every failure's cause
            raise
        row.update(diverged=True, diverged_at=err.time, failure=err.cause)
        row.update(failure_error=" ".join(str(err).split()))
        row.update(metric_columns(None, len(run.windows), run.num_joints))
        row.update(judge(None, None, None, None, err.cause, row["diverged_at"]).columns())
        row.update(wall_time=time.perf_counter() - start, build_time=math.nan)
        return row
    m = compute_metrics(run.controller, result.logs, run.metrics, run.windows)
    row.update(metric_columns(m, len(run.windows), m.rmse_deg.shape[1]))
    row.update(run_verdict(result.logs, run.scenario.plant.tau_max).columns())
    row.update(wall_time=result.wall_time, build_time=result.build_time)
    if task.keep_error:
        row["t"] = result.logs["t"]
        row["e_deg"] = np.rad2deg(result.logs["q_ref"] - result.logs["q"])
    return row


def first_columns(sample, controller, columns=None):
    """A row's first columns: ``sample``, ``controller``, those of a run that did not fail,
    then the task's extra ``columns``."""
    row = {"sample": int(sample), "controller": controller, "diverged": False}
    row.update(diverged_at=math.nan, failure="", failure_error="")
    return {**row, **(columns or {})}


def metric_columns(m, num_windows, num_joints):
    """The metric columns of RunMetrics ``m`` (None: NaN, a diverged run)."""

    def value(metric, *at):
        return math.nan if m is None else float(getattr(m, metric)[at])

    out = {}
    for w, j in itertools.product(range(num_windows), range(num_joints)):
        out[f"rmse_deg_w{w}_j{j + 1}"] = value("rmse_deg", w, j)
        out[f"max_deg_w{w}_j{j + 1}"] = value("max_deg", w, j)
    for j in range(num_joints):
        for metric in ("convergence_s", "tau_rms", "tau_tv"):
            out[f"{metric}_j{j + 1}"] = value(metric, j)
    return out
