"""A study's answer (several tunes, e.g. the built-in ``fair-comparison``): every controller's
start and tuned gains on the same held-out samples (the same held-out seed and ``robust.vary``
give the same draws to every tune: common random numbers), compared pairwise with the paired
statistics of campaigns (``reporting.statistics``), and on the unmodified scenario (one run
each: numbers, no test).

    DIR/comparison.md    the tables, which differences are significant, the stop of each tune
    DIR/summary.csv      per arm (controller and gains) and metric: n, median and mean with 95 %
                         bootstrap intervals, p5, p95, worst, diverged
    DIR/paired.csv       every pair of arms per metric: median a - b [interval], Wilcoxon p, Holm

Metrics per held-out run: ``rmse_deg_w0_sum`` (RMSE summed over the joints, deg),
``tau_tv_sum`` (total variation of tau_m summed over the joints, N m: chattering) and ``cost``
(the tune's cost of the run: the objective's weights).

comparison.md names each arm by its controller's title (``arm_titles``); the CSV files keep
the arm's label of controller references (``arm_label``).
"""

import math

from ...reporting.statistics import fmt_interval, paired_comparisons
from ...reporting.summary import Summary, described, paired_rows, power_note, write_outputs
from ...reporting.tables import distinct_titles, rows_to_csv
from .objective import rmse_sum, run_cost, tau_tv_sum
from .report import fmt_gain

METRICS = ("rmse_deg_w0_sum", "tau_tv_sum", "cost")
TITLES = {
    "rmse_deg_w0_sum": "RMSE j1 + j2 (deg)",
    "tau_tv_sum": "tau_m total variation (N m)",
    "cost": "cost (objective weights)",
}


def _which(result, gains):
    """``paper`` / ``start`` (the start gains, as the tune names them) or ``tuned``."""
    if gains != "start":
        return "tuned"
    return "paper" if result.problem.spec.start == "paper-experiment" else "start"


def arm_label(result, gains):
    """``cnftsm_sta paper`` / ``cnftsm_sta tuned``: the controller and which gains."""
    return f"{result.problem.spec.controller} {_which(result, gains)}"


def arm_titles(results):
    """{arm label: the arm for a reader}: ``Proposed (TDE + CNFTSM + modified STA) paper``..."""
    names = distinct_titles([r.problem.spec.controller for r in results])
    return {
        arm_label(r, g): f"{names[r.problem.spec.controller]} {_which(r, g)}"
        for r in results
        for g in ("start", "tuned")
    }


def held_out_rows(results, where="held_out"):
    """One row per run of ``where`` (held_out, unmodified): controller = the arm's label,
    sample, diverged and METRICS."""
    out = []
    for result in results:
        objective = result.problem.spec.objective
        for r in result.comparison:
            if r["set"] != where:
                continue
            ok = not r["diverged"]
            out.append(
                {
                    "controller": arm_label(result, r["gains"]),
                    "sample": r["sample"],
                    "diverged": r["diverged"],
                    "rmse_deg_w0_sum": rmse_sum(r) if ok else math.nan,
                    "tau_tv_sum": tau_tv_sum(r) if ok else math.nan,
                    "cost": run_cost(r, objective),
                }
            )
    return out


def arms(results):
    return [arm_label(r, g) for r in results for g in ("start", "tuned")]


def study_tables(results, seed):
    """(summary rows, paired rows) of the held-out runs."""
    rows = held_out_rows(results)
    labels = arms(results)
    summary = []
    for label in labels:
        mine = [r for r in rows if r["controller"] == label]
        stats = described(mine, METRICS, seed, label)
        summary += [{"arm": label, "metric": m, **stat} for m, stat in stats.items()]
    paired = paired_comparisons(rows, METRICS, seed, controllers=labels)
    return summary, paired


def _stop_lines(results, names):
    lines = []
    for result in results:
        simulations = sum(1 for r in result.rows if r["sample"] >= 0)
        generations = sum(len(r.generations) for r in result.records)
        reasons = "; ".join(f"stopped: {r.stopped}" for r in result.records)
        lines.append(
            f"{names[result.problem.spec.controller]}: {generations} generations, {simulations} "
            f"simulations, {result.wall_time:.0f} s; {reasons}"
        )
    return lines


def write_study(study, results, out_dir, wall_time):
    """DIR/comparison.md, summary.csv and paired.csv of a study; returns comparison.md's text."""
    spec = results[0].problem.spec
    seed = spec.held_out.seed if spec.held_out else spec.seed
    summary, paired = study_tables(results, seed)
    shown = arm_titles(results)
    names = distinct_titles([r.problem.spec.controller for r in results])
    n = max((e["n"] + e["diverged"] for e in summary), default=0)
    doc = Summary(f"Study {study.name}")
    doc.para(
        f"Each controller tuned by CMA-ES with the same ceiling ({spec.budget} simulations per "
        f"run), stop rule (pycma's criteria; plateau: < {100 * spec.stop.plateau_tolerance:g} % "
        f"over {spec.stop.plateau_generations} generations) and objective "
        f"({spec.objective.rmse:g} x sum RMSE + {spec.objective.tau_total_variation:g} x sum "
        f"tau TV, mean + {spec.robust.worst_weight:g} x worst over {spec.robust.samples} "
        f"samples). Wall time {wall_time:.0f} s."
    )
    doc.bullets(_stop_lines(results, names))
    doc.section(
        f"On {n} held-out samples (seed {seed}, never tuned on; the same draws for every arm)",
        "Median [95 % bootstrap interval of the median] over the runs that did not diverge.",
    )
    table = []
    for label in arms(results):
        mine = {e["metric"]: e for e in summary if e["arm"] == label}
        cells = [
            fmt_interval(e["median"], e["median_ci_low"], e["median_ci_high"])
            for e in (mine[m] for m in METRICS)
        ]
        table.append([shown[label], *cells, mine[METRICS[0]]["diverged"]])
    doc.grid(["arm", *(TITLES[m] for m in METRICS), "diverged"], table)
    doc.section(
        "Paired comparisons on the held-out samples",
        f"Median of a - b [95 % bootstrap interval] over the {n} samples, two-sided Wilcoxon "
        f"signed-rank p (scipy), Holm-adjusted over the {len(paired)} rows of paired.csv; the "
        "verdict names the lower arm where p_holm < 0.05. A diverged run ranks worst.",
    )
    doc.add(power_note(paired)).table(paired_rows(paired, shown, lower="**{}** lower"))
    unmodified = held_out_rows(results, "unmodified")
    if unmodified:
        doc.section(f"Unmodified {results[0].problem.unmodified.name} (one run per arm: no test)")
        doc.grid(
            ["arm", *(TITLES[m] for m in METRICS)],
            [
                [shown.get(r["controller"], r["controller"])]
                + ["diverged" if r["diverged"] else f"{r[m]:.4g}" for m in METRICS]
                for r in unmodified
            ],
        )
    doc.section("Tuned gains").bullets(
        f"{names[r.problem.spec.controller]}: `"
        + ", ".join(f"{k}: {fmt_gain(v)}" for k, v in r.best.items())
        + "`"
        for r in results
    )
    text = doc.text()
    write_outputs(
        out_dir,
        [
            ("summary.csv", rows_to_csv(summary)),
            ("paired.csv", rows_to_csv(paired)),
            ("comparison.md", text),
        ],
    )
    return text
