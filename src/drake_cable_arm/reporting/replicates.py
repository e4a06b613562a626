"""A reproduce study's noise replicates as tables (docs/results.md): each metric of each
controller and joint over the runs of one scenario with sensor-noise seeds ``seed``, ``seed +
1``, ... (replicate 0: the single run of every other table), as its median and the 95 %
percentile bootstrap interval of that median (``statistics.bootstrap_ci``), beside the paper's
number where the scenario's ``paper_table`` prints one.

    <out>/<scenario>/replicates.csv   one row per controller, joint and metric (COLUMNS)
    <out>/<scenario>/replicates.md    the same as a table of ``median [ci_low, ci_high]``

A convergence that never happens is +inf and counted; a metric a run does not define (NaN) is
left out of n. Each interval is seeded from the scenario, controller, joint and metric only.
"""

import math
import os

import numpy as np

from .metrics import run_metrics
from .statistics import bootstrap_ci, stream_seed
from .summary import Summary, write_outputs
from .tables import _fmt, metrics_rows, paper_number, rows_to_csv, title_of

COLUMNS = (
    "scenario",
    "controller",
    "title",
    "joint",
    "metric",
    "median",
    "ci_low",
    "ci_high",
    "n",
    "min",
    "max",
    "paper",
)
INTERVAL = (
    "median [95 % percentile bootstrap interval of the median: 2000 resamples of the noise "
    "replicates]"
)
_IDENTITY = ("scenario", "controller", "title", "joint")
_STATISTICS = COLUMNS[5:11]  # median, ci_low, ci_high, n, min, max


def summarise(values, *labels):
    """{median, ci_low, ci_high, n, min, max} of ``values`` (NaN dropped; inf kept), the
    interval a percentile bootstrap of the median seeded by ``stream_seed(0, *labels)``."""
    x = np.asarray([v for v in values if not math.isnan(v)], dtype=float)
    if x.size == 0:
        return dict(zip(_STATISTICS, [math.nan] * 3 + [0] + [math.nan] * 2, strict=True))
    low, high = bootstrap_ci(x, np.median, stream_seed(0, *labels))
    if x.size == 1:  # one run: the interval is that run's number
        low = high = float(x[0])
    found = [float(np.median(x)), low, high, int(x.size), float(np.min(x)), float(np.max(x))]
    return dict(zip(_STATISTICS, found, strict=True))


def replicate_metric_rows(scenario, replicates, titles=None, first=None):
    """{(controller, joint): {metric: [value per replicate]}} of ``replicates`` ({controller:
    [RunResult, ...]}, in replicate order), with the metric columns of ``metrics.csv``;
    ``first`` {(scenario name, controller): RunMetrics} holds replicate 0's if known."""
    out = {}
    for controller, results in replicates.items():
        for i, r in enumerate(results):
            known = (first or {}).get((scenario.name, controller)) if i == 0 else None
            run = known or run_metrics(scenario, r)
            for row in metrics_rows(scenario.name, [run], scenario.metrics, titles):
                values = out.setdefault((controller, row["joint"]), {})
                for k, v in row.items():
                    if k not in _IDENTITY:
                        values.setdefault(k, []).append(float(v))
    return out


def _paper(scenario, controller, joint, metric):
    """The paper's number for this cell (``metric`` as ``rmse``/``max`` of the first window or
    ``rmse_change_pct``/``max_change_pct``), or NaN."""
    kind, _, what = metric.partition("_")
    table = scenario.paper_table
    if kind in ("rmse", "max") and what == {"table2": "first", "table3": "change_pct"}.get(table):
        return paper_number(table, kind, controller, joint)
    return math.nan


def _first(values, kind):
    """(name, values) of the first window's ``kind`` (rmse or max) metric, or (None, None)."""
    return next(((k, v) for k, v in values.items() if k.startswith(f"{kind}_deg_")), (None,) * 2)


def replicate_rows(scenario, replicates, titles=None, baseline=None):
    """Rows of COLUMNS for ``replicates`` ({controller: [RunResult per replicate]}).

    ``baseline``: for a ``table3`` scenario, the replicates of the study's ``table2`` scenario
    (the arm without payload): the percentage change of the first window's RMSE and maximum
    error from it is added per replicate, replicate i against replicate i (the same seed
    offset), as ``rmse_change_pct`` and ``max_change_pct``.
    """
    found = replicate_metric_rows(scenario, replicates, titles)
    base = replicate_metric_rows(scenario, baseline, titles) if baseline else {}
    return _rows(scenario, found, base, titles)


def _rows(scenario, found, base, titles):
    """``replicate_rows`` of the ``replicate_metric_rows`` of the scenario and its baseline."""
    rows = []
    for (controller, joint), values in found.items():
        paper_key = {}
        for kind in ("rmse", "max"):
            name, ours = _first(values, kind)
            paper_key[name] = kind + "_first"
            theirs = _first(base.get((controller, joint), {}), kind)[1]
            if ours is not None and theirs is not None:
                n = min(len(ours), len(theirs))
                values[f"{kind}_change_pct"] = [
                    100.0 * (a / b - 1.0) for a, b in zip(ours[:n], theirs[:n])
                ]
        for metric, xs in values.items():
            row = {
                "scenario": scenario.name,
                "controller": controller,
                "title": title_of(controller, titles),
                "joint": joint,
                "metric": metric,
            }
            row.update(summarise(xs, scenario.name, controller, joint, metric))
            row["paper"] = _paper(scenario, controller, joint, paper_key.get(metric, metric))
            rows.append(row)
    return rows


def replicates_markdown(scenario, rows, seeds):
    """The Markdown of ``rows`` (one scenario's): a row per controller and joint, a column per
    metric holding ``median [ci_low, ci_high]``, and the paper's number beside where it has
    one."""
    n = max((r["n"] for r in rows), default=0)
    table = {}
    for r in rows:
        cell = table.setdefault(
            (r["controller"], r["joint"]),
            {"controller": r["controller"], "title": r["title"], "joint": r["joint"]},
        )
        cell[r["metric"]] = _interval(r)
        if not math.isnan(r["paper"]):
            cell[f"{r['metric']} (paper)"] = f"{r['paper']:g}"
    s = "s" if n != 1 else ""
    doc = Summary().section(
        f"{scenario.name} over {n} sensor-noise seed{s} ({_seeds_text(seeds)})",
        f"Each cell: {INTERVAL}; n = {n} run{s} per cell",
        ". This scenario draws no sensor noise (sensor.noise_std_deg), so its runs do not "
        "depend on the seed: it ran once."
        if n == 1
        else ".",
    )
    return "\n".join(doc.table(list(table.values())).lines)


def _interval(row):
    """``1.21 [1.18, 1.25]`` (``never`` for an infinite convergence time, ``n/a`` without a
    value)."""
    median, low, high = (_fmt(row[k], 3) for k in ("median", "ci_low", "ci_high"))
    return median if row["n"] == 0 else f"{median} [{low}, {high}]"


def _seeds_text(seeds):
    seeds = sorted(seeds)
    if len(seeds) <= 3:
        return "seed " + ", ".join(map(str, seeds))
    return f"seeds {seeds[0]}-{seeds[-1]}"


def write_replicate_tables(scenarios, every, seeds, out_dir, titles=None, first=None):
    """Writes each scenario's <out>/<scenario>/replicates.md and .csv, of ``every`` ({scenario
    name: {controller: [RunResult per replicate]}}) and ``seeds`` ({scenario name: its
    seeds}), a ``table3`` scenario's changes against the study's ``table2`` scenario (the
    arm without payload); returns the Markdown texts. ``first``: as replicate_metric_rows."""
    found = {s.name: replicate_metric_rows(s, every[s.name], titles, first) for s in scenarios}
    base = next((s for s in scenarios if s.paper_table == "table2"), None)
    texts = []
    for s in scenarios:
        baseline = {}
        if s.paper_table == "table3" and base:  # the table2 runs as this scenario measures
            same = (base.metrics, base.reference) == (s.metrics, s.reference)
            baseline = found[base.name] if same else replicate_metric_rows(s, every[base.name])
        rows = _rows(s, found[s.name], baseline, titles)
        folder = os.path.join(out_dir, s.name)
        os.makedirs(folder, exist_ok=True)
        texts.append(replicates_markdown(s, rows, seeds[s.name]))
        write_outputs(folder, [("replicates.csv", rows_to_csv(rows)), ("replicates.md", texts[-1])])
    return texts
