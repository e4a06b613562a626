"""A tune study's comparison.md, summary.csv and paired.csv (docs/tuning.md, "The fair
comparison"): every arm (a controller with its start or tuned gains) on the same held-out
samples, compared pairwise as a campaign's controllers are, and on the unmodified scenario.

Metrics per held-out run: ``rmse_deg_w0_sum`` (RMSE summed over the joints, deg),
``tau_tv_sum`` (total variation of tau_m summed over the joints, N m) and ``cost`` (the
tune's objective of the run). comparison.md names each arm by its controller's title
(``arm_titles``); the CSV files by its label of controller references (``arm_label``).
"""

import math

from ...reporting import summary as shared
from ...reporting.statistics import paired_comparisons
from ...reporting.tables import distinct_titles
from .objective import rmse_sum, run_cost, tau_tv_sum
from .report import counts, fmt_gain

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
    rows, labels = held_out_rows(results), arms(results)
    summary = shared.summary_table(rows, METRICS, seed, labels, column="arm")
    return summary, paired_comparisons(rows, METRICS, seed, controllers=labels)


def _stop_lines(results, names):
    lines = []
    for result in results:
        generations, simulations = counts(result)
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
    doc = shared.Summary(f"Study {study.name}")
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
    for label, mine in shared.by_arm(summary, column="arm")[()].items():
        cells = [shared.median_cell(mine[m]) for m in METRICS]
        table.append([shown[label], *cells, mine[METRICS[0]]["diverged"]])
    doc.grid(["arm", *(TITLES[m] for m in METRICS), "diverged"], table)
    doc.section(
        "Paired comparisons on the held-out samples",
        f"Median of a - b [95 % bootstrap interval] over the {n} samples, two-sided Wilcoxon "
        f"signed-rank p (scipy), Holm-adjusted over the {len(paired)} rows of paired.csv; the "
        "verdict names the lower arm where p_holm < 0.05. A diverged run ranks worst.",
    )
    doc.add(shared.power_note(paired)).table(
        shared.paired_rows(paired, shown, lower="**{}** lower")
    )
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
    shared.write_compared(out_dir, summary, paired, "comparison.md", doc.text())
    return doc.text()
