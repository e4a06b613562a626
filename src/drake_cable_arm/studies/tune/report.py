"""What a tune leaves in DIR besides its state (docs/tuning.md, "Output and resuming"):
``best_gains.yaml`` (a gains file), ``summary.md``, ``convergence.csv`` and the figures
(``reporting.tune_figures``); a study adds ``comparison.md`` over its tunes (``study``)."""

import math
import os

import numpy as np
from pydrake.common.yaml import yaml_dump

from ...controllers import controller_title
from ...reporting.summary import Summary, pipe_table
from ...reporting.summary import write_outputs as write_outputs_together
from ...reporting.tables import rows_to_csv
from .objective import metric_summary
from .run import comparison_summary


def best_gains_text(result):
    """best_gains.yaml: the tuned gains, headed by how to use them."""
    spec = result.problem.spec
    return (
        f"# Gains of {spec.controller} tuned by `drake-cable-arm tune` (objective "
        f"{result.best_objective:.6g}, start {result.start_objective:.6g}).\n"
        "# Use: --gains best_gains.yaml\n" + yaml_dump(result.best)
    )


def _fmt(x):
    if isinstance(x, (int, np.integer)):
        return str(x)
    return "diverged" if not math.isfinite(x) else f"{x:.4g}"


def _metric_table(doc, label_values, joints):
    """A {column: summary} table: objective, RMSE, max error, tau TV, diverged runs."""
    js = range(1, joints + 1)
    names = [("objective", "objective")]
    names += [(f"rmse_deg_w0_j{j}", f"RMSE joint {j} (deg)") for j in js]
    names += [(f"max_deg_w0_j{j}", f"max error joint {j} (deg)") for j in js]
    names += [(f"tau_tv_j{j}", f"tau_m total variation joint {j} (N m)") for j in js]
    names += [("diverged", "diverged runs")]
    cols = list(label_values)
    rows = [[title] + [_fmt(label_values[c].get(k, math.nan)) for c in cols] for k, title in names]
    return doc.grid(["", *cols], rows)


def _candidate_runs(rows, generation, candidate):
    key = (generation, candidate)
    return [r for r in rows if (r["generation"], r["candidate"]) == key and r["sample"] >= 0]


def summary_text(result):
    """summary.md's text."""
    problem, spec = result.problem, result.problem.spec
    n = problem.num_joints
    start_runs = _candidate_runs(result.rows, 0, 0)
    best_runs = _candidate_runs(result.rows, *result.best_key)
    tuned_on = {
        "start": {"objective": result.start_objective, **metric_summary(start_runs)},
        "tuned": {"objective": result.best_objective, **metric_summary(best_runs)},
    }
    generations, evaluated = counts(result)
    what = (
        f"{spec.robust.samples} samples of `robust.vary` (seed {spec.seed}), mean + "
        f"{spec.robust.worst_weight:g} x worst"
        if spec.robust.samples
        else "the scenario with `set` applied"
    )
    doc = Summary(f"Tune: {controller_title(spec.controller)} on {problem.scenario.name}")
    doc.para(
        f"SPEC {spec.source or '(built in)'}, hash {spec.digest()[:12]}. CMA-ES over "
        f"{problem.space.dimension} normalised coordinates ({', '.join(problem.space.names())}),"
        f" popsize {problem.popsize}, seed {spec.seed}: {generations} generations, "
        f"{evaluated} simulations (a ceiling of {spec.budget} per CMA-ES run), "
        f"{len(result.rows) - evaluated} candidates refused without running (gain condition "
        "or limits).",
        f" Wall time {result.wall_time:.0f} s." if result.wall_time else "",
    )
    doc.add(stopped_lines(result) + [""])
    doc.para(
        f"Objective: {spec.objective.rmse:g} x sum of joint RMSE (deg, metrics window "
        f"{problem.scenario.metrics.windows[0]}) + {spec.objective.tau_total_variation:g} x sum"
        f" of tau_m total variation (N m), over {what}."
    )
    _metric_table(doc.section("On the tuning samples"), tuned_on, n)
    compared = comparison_summary(problem, result.comparison)
    if compared:
        shown = problem.unmodified if spec.compare_unmodified else problem.scenario
        doc.section("Re-evaluated")
        if spec.held_out:
            doc.lines.append(
                f"Held-out: {spec.held_out.samples} samples drawn with seed "
                f"{spec.held_out.seed} (never tuned on)."
            )
        how = "as named, nothing set" if spec.compare_unmodified else "with set, no samples"
        doc.para(
            f"{'Unmodified' if spec.compare_unmodified else 'Nominal'}: {shown.name} {how} "
            f"(duration {shown.duration:g} s, window {shown.metrics.windows[0]}), one run."
        )
        columns = {f"{g} ({w.replace('_', '-')})": v for (g, w), v in compared.items()}
        _metric_table(doc, columns, n)
    gains = [[k, fmt_gain(v), fmt_gain(result.best[k])] for k, v in problem.start.items()]
    doc.section("Gains").grid(["field", "start", "tuned"], gains)
    condition = problem.condition
    if condition is not None:
        doc.section(
            f"Gain condition (21)-(22), delta1 = {condition.delta1:g}, "
            f"delta2 = {condition.delta2:g}"
        )
        start = condition.rows(problem.gains(problem.start))
        best = condition.rows(problem.gains(result.best))
        doc.grid(
            ["joint", "inequality", "start lhs - rhs", "tuned lhs - rhs"],
            [[a.joint, a.name, _margin(a), _margin(b)] for a, b in zip(start, best)],
        )
    return doc.text()


def counts(result):
    """(CMA-ES generations, simulations) of a tune (a refused candidate's row is not run)."""
    simulated = sum(1 for r in result.rows if r["sample"] >= 0)
    return sum(len(r.generations) for r in result.records), simulated


def stopped_lines(result):
    """``stopped: <reason>`` of each CMA-ES run, and how far the restarts' bests agree."""
    records = result.records
    if len(records) <= 1:
        return [f"stopped: {records[0].stopped}" if records else "stopped: nothing ran"]
    runs = [
        [r.restart, r.popsize, r.seed, len(r.generations), _fmt(r.best), f"stopped: {r.stopped}"]
        for r in records
    ]
    lines = [f"{len(records)} CMA-ES runs (restart_mode {result.problem.spec.restart_mode}):", ""]
    lines += pipe_table(
        ["run", "popsize", "seed", "generations", "best objective", "stopped"], runs
    )
    bests = [r.best for r in records if math.isfinite(r.best)]
    xs = [np.clip(r.best_x, 0, 1) for r in records if r.best_x is not None]
    if len(bests) > 1:
        spread = max(bests) - min(bests)
        lines += [
            "",
            f"The runs' bests agree within {_fmt(spread)} ({100 * spread / min(bests):.2g} % of "
            "the lowest); their normalised coordinates differ by at most "
            f"{float(np.max(np.ptp(np.array(xs), axis=0))):.3g} (of a [0, 1] range).",
        ]
    return lines


def fmt_gain(v):
    """A gain for a table: its value, or a vector's values, to 4 digits."""
    return ", ".join(f"{x:.4g}" for x in v) if isinstance(v, list) else f"{v:.4g}"


def _margin(row):
    if not math.isfinite(row.rhs):
        return "no bound (fails)"
    return f"{row.margin:+.4g} ({'holds' if row.holds else 'FAILS'})"


def write_outputs(result, out_dir, figures=True, figure_format="png", dpi=None):
    """best_gains.yaml, convergence.csv, summary.md (together, summary.md last) and, with
    ``figures``, figures/ of one tune in ``figure_format`` (a png at ``dpi``; None: the tune
    figures' own); returns summary.md's text."""
    if figures:
        from ...reporting.tune_figures import DPI, plot_tune

        plot_tune(result, os.path.join(out_dir, "figures"), figure_format, dpi or DPI)
    text = summary_text(result)
    generations = [g for r in result.records for g in r.generations]
    files = [("best_gains.yaml", best_gains_text(result))]
    files += [("convergence.csv", rows_to_csv(generations)), ("summary.md", text)]
    write_outputs_together(out_dir, files)
    return text
