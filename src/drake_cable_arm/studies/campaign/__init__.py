"""Campaigns: many runs of one scenario over uncertain arms, sensors or gains, on a local
process pool or a Dask cluster, stored as they finish, resumable and replayable.

Command line: ``drake-cable-arm campaign SPEC --out DIR [--workers N] [--scheduler ADDR]``
(see ``spec`` for the file format, ``..store`` for DIR's layout).

Python API (also what ``studies.tune`` drives)::

    from drake_cable_arm.studies.campaign import load_campaign, run_campaign, draw
    from drake_cable_arm.studies.evaluate import evaluate, RunTask, scenario_text
    from drake_cable_arm.studies.driver import Runner

    campaign = load_campaign("robustness")           # or a .yaml file: a Campaign
    rows = run_campaign(campaign, "out/", workers=2)  # every row, as dicts, sorted

    # One run: plain data in, one row out (a diverging run is diverged=True, never a raise).
    text = scenario_text(load_scenario("paper-experiment-1"))   # or a mapping, or a Scenario
    row = evaluate(text, "cnftsm_sta", {"k1": [2.0], "k4": [6.0]}, sample=3)
    row["rmse_deg_w0_j1"], row["diverged"], row["diverged_at"], row["wall_time"]

    # Many: argument tuples of evaluate, rows back in task order, on 2 processes or Dask.
    with Runner(workers=2) as runner:                # Runner(scheduler="tcp://host:8786")
        rows = runner.map([RunTask(text, "sm_sta", None, i) for i in range(8)],
                          on_row=lambda index, row: ...)

    # Common random numbers: {path: value} of draw i, a function of (seed, i, path) only.
    values = draw({"plant.payload_mass": schema.Uniform(0.0, 1.0)}, seed=7, index=i)
    scenario = with_values(load_scenario("paper-experiment-1"), values)

``evaluate(scenario, controller, gains=None, sample=0, columns=None, keep_error=False)``:
``gains`` is None (the scenario's preset), a preset name, or a mapping of gain fields laid
over the scenario's preset; ``columns`` are copied into the row. Row columns are listed in
``studies.evaluate``.
"""

# The names below load their module when first asked for, so that ``import
# drake_cable_arm.studies.campaign.spec`` (the command line's --help lists the built-in
# campaigns) loads neither the engine nor pyarrow. The single-run engine and the Runner moved
# to ``studies.evaluate`` and ``studies.driver``: their old names here warn (``tasks.MOVED``).
from ..._lazy import lazy_names

_PUBLIC = {
    "get_path": "paths",
    "set_path": "paths",
    "with_values": "paths",
    "plan": "run",
    "run_campaign": "run",
    "draw": "sampling",
    "make_sample": "sampling",
    "path_seed": "sampling",
    "sample_seed": "sampling",
    "BUILTIN": "spec",
    "Campaign": "spec",
    "load_campaign": "spec",
}
_MOVED = ("RunTask", "Runner", "evaluate", "evaluate_task", "scenario_text")

__all__ = [
    "BUILTIN",
    "Campaign",
    "RunTask",
    "Runner",
    "draw",
    "evaluate",
    "evaluate_task",
    "get_path",
    "load_campaign",
    "make_sample",
    "path_seed",
    "plan",
    "run_campaign",
    "sample_seed",
    "scenario_text",
    "set_path",
    "with_values",
]

_lazy_getattr, __dir__ = lazy_names(__name__, {**_PUBLIC, **dict.fromkeys(_MOVED, "tasks")})


def __getattr__(name):
    if name in _MOVED:
        from .tasks import moved

        return moved(name, __name__)
    return _lazy_getattr(name)
