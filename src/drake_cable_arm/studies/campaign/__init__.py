"""Campaigns: many runs of one scenario over uncertain arms, sensors or gains, on a local
process pool or a Dask cluster, stored as they finish, resumable and replayable
(docs/campaigns.md).

Command line: ``drake-cable-arm campaign SPEC --out DIR [--workers N] [--scheduler ADDR]``
(see ``spec`` for the file format, ``..store`` for DIR's layout).

Python API (also what ``studies.tune`` drives)::

    from drake_cable_arm.studies.campaign import load_campaign, run_campaign, draw, plan

    campaign = load_campaign("robustness")           # or a .yaml file: a Campaign
    rows = run_campaign(campaign, "out/", workers=2)  # every row, as dicts, sorted
    samples = plan(campaign)                          # every sample, drawn and checked

    # Common random numbers: {path: value} of draw i, a function of (seed, i, path) only.
    values = draw({"plant.payload_mass": schema.Uniform(0.0, 1.0)}, seed=7, index=i)
    scenario = with_values(load_scenario("paper-experiment-1"), values)

One run and many: ``studies.evaluate`` (``evaluate``, ``RunTask``, ``scenario_text``; the row
columns) and ``studies.driver.Runner``; their old names here warn (``tasks.MOVED``).
"""

# The names below load their module when first asked for, so that ``import
# drake_cable_arm.studies.campaign.spec`` (the command line's --help lists the built-in
# campaigns) loads neither the engine nor pyarrow.
from ..._lazy import lazy_names
from .tasks import MOVED, moved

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

__all__ = sorted([*_PUBLIC, "RunTask", "Runner", "evaluate", "evaluate_task", "scenario_text"])

_lazy_getattr, __dir__ = lazy_names(__name__, {**_PUBLIC, **dict.fromkeys(MOVED, "tasks")})


def __getattr__(name):
    return moved(name, __name__) if name in MOVED else _lazy_getattr(name)
