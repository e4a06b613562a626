"""A study's written report: per-scenario metric tables, and the tables that set ours beside
the paper's, chosen by each scenario's ``paper_table`` (data, not scenario names).

Controllers are named by their titles in the Markdown and by their keys (plus a ``title``
column) in the CSV; ``titles`` ({key: title}, e.g. from the runs' RunSpecs) gives them, and a
key it lacks is looked up (``tables.title_of``)."""

import os

from ..files import atomic_write
from .metrics import clip_windows, run_metrics
from .paper import PAPER_SIMULATION_CLAIM, WHY_DIFFERENT
from .replicates import write_replicate_tables
from .summary import write_outputs
from .tables import (
    metrics_rows,
    ordering_verdict,
    paper_table2_rows,
    payload_change_rows,
    rows_to_csv,
    rows_to_markdown,
    title_of,
)


def gains_lines(runs, titles=None):
    """One Markdown line per run: the controller's title and key, the gains it used (as
    recorded in its npz) and their source."""
    lines = []
    for c, r in runs.items():
        gains = getattr(r, "gains", None)
        if not gains:
            continue
        values = ", ".join(
            f"{k} = {v:g}" if isinstance(v, float) else f"{k} = [{', '.join(f'{x:g}' for x in v)}]"
            for k, v in gains.items()
        )
        source = f", gains {r.gains_source}" if getattr(r, "gains_source", "") else ""
        lines.append(f"- {title_of(c, titles)}, `{c}`{source}: {values}")
    return lines


def write_tables(
    scenario, runs, out_dir, extra_sections=(), stem="metrics", titles=None, metrics=None
):
    """Writes <out>/<scenario>/<stem>.md and .csv for ``runs`` ({controller: RunResult}), with
    the gains each run used; returns (the Markdown text, the RunMetrics list: ``metrics`` if
    given, else ``run_metrics`` of each run)."""
    m = scenario.metrics
    if metrics is None:
        metrics = [run_metrics(scenario, r) for r in runs.values()]
    rows = metrics_rows(scenario.name, metrics, m, titles)
    folder = os.path.join(out_dir, scenario.name)
    os.makedirs(folder, exist_ok=True)
    text = [
        f"## {scenario.name}: {scenario.description}",
        "",
        "Errors in degrees, torques in N m (tau RMS and total variation over the run); "
        f"convergence: the first time from which |e| < {m.convergence_threshold_deg:g} deg "
        + (
            "to the end of the run."
            if m.convergence_hold_s is None
            else f"for {m.convergence_hold_s:g} s."
        ),
        "",
        rows_to_markdown(rows),
        "",
    ]
    text += _cut_note(scenario, runs)
    if len(metrics) > 1:
        text += ["Ordering on our runs (RMSE over the last window):"]
        text += [f"- {line}" for line in ordering_verdict(metrics, titles=titles)] + [""]
    gains = gains_lines(runs, titles)
    if gains:
        text += ["Gains used (per joint, as recorded in each run's npz):"] + gains + [""]
    text += list(extra_sections)
    md = "\n".join(text).rstrip() + "\n"
    write_outputs(folder, [(f"{stem}.csv", rows_to_csv(rows)), (f"{stem}.md", md)])
    return md, metrics


def _cut_note(scenario, runs):
    """A line saying so when a shortened run cut the scenario's metric windows."""
    end = min(float(r.logs["t"][-1]) for r in runs.values())
    windows = [list(w) for w in scenario.metrics.windows]
    cut = clip_windows(windows, end)
    if cut == windows:
        return []
    fmt = ", ".join
    return [
        f"Windows cut to this {end:g} s run (of {scenario.duration:g} s): "
        f"{fmt(f'{a:g}-{b:g} s' for a, b in cut)} instead of the scenario's "
        f"{fmt(f'{a:g}-{b:g} s' for a, b in windows)}.",
        "",
    ]


def write_run_tables(scenario, result, out_dir, titles=None, metrics=None):
    """Writes one run's metrics beside its log: <out>/<scenario>/<controller>.metrics.md and
    .csv (so that runs of different controllers never overwrite each other's)."""
    c = result.controller
    return write_tables(scenario, {c: result}, out_dir, (), f"{c}.metrics", titles, metrics)


def write_study_tables(scenarios, all_runs, out_dir, titles=None, replicates=None):
    """Every table of a study into ``out_dir``: each run's (``write_run_tables``), each
    scenario's, then the paper comparisons its scenarios ask for (``paper_table``:
    ``simulation``, ``table2``, ``table3``; Table 3 compares against the study's ``table2``
    scenario), then with ``replicates`` = (every, seeds) the noise replicates' tables
    (``replicates.write_replicate_tables``). Each run's metrics are computed once. Returns
    tables.md's text."""
    sections, metrics_of, first = [], {}, {}
    for scenario in scenarios:
        extra = []
        if scenario.paper_table == "simulation":
            extra = [f"Paper (section V-B, qualitative): {PAPER_SIMULATION_CLAIM}.", ""]
        runs = all_runs[scenario.name]
        metrics = [run_metrics(scenario, r) for r in runs.values()]
        for r, one in zip(runs.values(), metrics, strict=True):
            write_run_tables(scenario, r, out_dir, titles, [one])
            first[scenario.name, r.controller] = one
        md, _ = write_tables(scenario, runs, out_dir, extra, titles=titles, metrics=metrics)
        metrics_of[scenario.paper_table] = metrics
        sections.append(md)
    if "table2" in metrics_of:
        rows = paper_table2_rows(metrics_of["table2"], titles)
        sections.append(
            "## Experiment one beside the paper's Table 2 (20-40 s, degrees)\n\n"
            + rows_to_markdown(rows)
            + "\n\n"
            + WHY_DIFFERENT
            + "\n"
        )
    if {"table2", "table3"} <= set(metrics_of):
        rows = payload_change_rows(metrics_of["table2"], metrics_of["table3"], titles)
        sections.append(
            "## Experiment two vs one: change with the 0.5 kg payload (cf. the "
            "paper's Table 3, which reports the proposed controller)\n\n"
            + rows_to_markdown(rows)
            + "\n"
        )
    text = "\n".join(sections)
    if replicates:
        every, seeds = replicates
        tables = write_replicate_tables(scenarios, every, seeds, out_dir, titles, first)
        text = "\n".join([text.rstrip() + "\n", *tables])
    atomic_write(os.path.join(out_dir, "tables.md"), lambda f: f.write(text))
    return text
