"""A campaign's summary.csv, paired.csv and summary.md, with their uncertainty: their columns,
statistics and tables are stated in docs/campaigns.md ("Statistics")."""

import math
import os
import re

from ...errors import FAILURE_CAUSES
from ...reporting.statistics import ALPHA, _sortable, paired_comparisons
from ...reporting.summary import (
    Summary,
    by_arm,
    median_cell,
    paired_rows,
    power_note,
    summary_table,
    write_compared,
)
from ...reporting.tables import distinct_titles, title_of

WINNER_METRIC = "rmse_deg_w0_sum"


def error_metrics(rows):
    """The error metrics of ``rows``: per window, each joint's RMSE then their sum, each
    joint's maximum error then their sum (``rmse_deg_w0_j1, ..., rmse_deg_w0_sum, ...``)."""
    found = {}
    for k in rows[0] if rows else ():
        if m := re.fullmatch(r"(rmse|max)_deg_w(\d+)_j\d+", k):
            found.setdefault((int(m[2]), m[1] == "max", k[: m.end(2)]), []).append(k)
    # a sum only where there is more than one joint
    return [k for key, ks in sorted(found.items()) for k in ks + [f"{key[2]}_sum"] * (len(ks) > 1)]


def _total(values):
    """The sum of ``values``, NaN where one is missing or not finite (as in a diverged run)."""
    ok = all(v is not None and math.isfinite(v) for v in values)
    return float(sum(values)) if ok else math.nan


def joint_sum(row, prefix):
    """``row``'s columns ``<prefix><joint>`` (e.g. ``rmse_deg_w0_j``) summed over the joints."""
    return _total([row[k] for k in sorted(row) if k.startswith(prefix)])


def with_sums(rows):
    """``rows`` with ``..._sum`` columns: each metric summed over the joints (``_total``)."""
    metrics = error_metrics(rows)
    sums = {m: [k for k in metrics if k.startswith(m[:-3] + "j")] for m in metrics if "_sum" in m}
    return [{**r, **{s: _total([r.get(k) for k in ks]) for s, ks in sums.items()}} for r in rows]


def summary_rows(campaign, rows):
    """Long rows: grid values, controller, metric, runs, then ``statistics.DESCRIBE_COLUMNS``
    and the failed runs by verified cause (FAILURE_CAUSES, see ``loop.failure``)."""
    rows = with_sums(rows)
    return summary_table(
        rows,
        error_metrics(rows),
        campaign.seed,
        campaign.controllers,
        campaign.grid,
        columns=lambda runs: ({"runs": len(runs)}, failure_counts(runs)) if runs else (None,) * 2,
    )


def paired_table(campaign, rows):
    """paired.csv's rows (see the module docstring)."""
    rows = with_sums(rows)
    metrics = list(getattr(campaign, "paired_metrics", None) or error_metrics(rows))
    return paired_comparisons(
        rows, metrics, campaign.seed, controllers=list(campaign.controllers), group=campaign.grid
    )


def winner_metric(rows):
    """The metric a winner is named on: the RMSE of window 0 summed over the joints (the one
    joint's RMSE for a 1-joint arm)."""
    return WINNER_METRIC if WINNER_METRIC in error_metrics(rows[:1]) else "rmse_deg_w0_j1"


def significant_winners(campaign, paired, metric=WINNER_METRIC):
    """{grid point: controller or None}: the controller whose verdict is lower than every other
    controller's on ``metric`` at that point (Holm-adjusted, p < 0.05), as the figures mark it
    (``campaign_figures.cell_winners``); None where no controller beats all the others."""
    from ...reporting.campaign_figures import cell_winners

    found = cell_winners(paired, list(campaign.grid), list(campaign.controllers))
    return {point: winner for (m, point), winner in found.items() if m == metric}


def failure_counts(runs):
    """{cause: how many of ``runs`` failed of it} for every cause in FAILURE_CAUSES."""
    return {c: sum(1 for r in runs if r.get("failure") == c) for c in FAILURE_CAUSES}


def _failures(entry):
    found = [f"{c} {entry[c]}" for c in FAILURE_CAUSES if entry.get(c)]
    return ", ".join(found) or "none"


def _value(v):
    return "null" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def _fmt(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


def _cell(e):
    if e["n"] == 0:
        return "all diverged"
    return f"{median_cell(e)} (p5-p95 {_fmt(e['p5'])}-{_fmt(e['p95'])}, worst {_fmt(e['worst'])})"


def markdown(campaign, rows, long_rows, paired=None):
    """summary.md's text (``paired``: paired.csv's rows, computed from ``rows`` if None)."""
    if paired is None:
        paired = paired_table(campaign, rows)
    names = distinct_titles(campaign.controllers)
    doc = Summary(f"Campaign {campaign.name}", campaign.description)
    doc.para(
        f"Scenario {campaign.scenario.name} ({campaign.scenario.duration:g} s), "
        f"{campaign.samples} samples per controller",
        f" at each of {len(campaign.grid_points)} grid points" if campaign.grid else "",
        f", seed {campaign.seed}; varied: {', '.join(campaign.vary) or 'nothing'}. Errors in "
        "degrees: median [95 % bootstrap interval of the median] (5th-95th percentile, worst) "
        "over the runs that did not diverge; `..._sum` is the sum over the joints. Every "
        "statistic of every metric is in summary.csv.",
    )
    if campaign.samples == 1:
        doc.para(
            "One sample per controller: no interval and no test can be computed; rerun "
            "with `samples` >= 6 for a paired test to be able to decide."
        )
    shown = [m for m in error_metrics(with_sums(rows)) if m.startswith("rmse_deg_w0")]
    for point, per_controller in by_arm(long_rows, campaign.grid).items():
        if campaign.grid:
            doc.section(", ".join(f"{p} = {_value(v)}" for p, v in zip(campaign.grid, point)))
        table = []
        for c in [c for c in campaign.controllers if c in per_controller]:
            mine = per_controller[c]
            first = next(iter(mine.values()))
            row = {"controller": names[c], "runs": first["runs"], "diverged": first["diverged"]}
            row["failures"] = _failures(first)
            table.append(row | {m: _cell(mine[m]) for m in shown})
        doc.table(table)
    doc.add(paired_markdown(campaign, paired, names))
    if campaign.grid:
        doc.add(winners_markdown(campaign, long_rows, paired, winner_metric(rows), names))
    doc.failures(rows, lambda r: f"sample {r['sample']} {title_of(r['controller'], names)}")
    return doc.text()


def paired_markdown(campaign, paired, names=None):
    """Paired tests of the summed metrics (without a grid; with one see the winners), the
    controllers named by ``names`` ({controller: title}; default: their titles)."""
    shown = [r for r in paired if r["metric"].endswith("_sum")] or paired
    if campaign.grid or not shown:
        return []
    doc = Summary().add(power_note(paired))
    doc.section(
        "Paired comparisons",
        "Controller a against b on the same samples: median of a - b [95 % bootstrap "
        "interval], two-sided Wilcoxon signed-rank p (scipy), Holm-adjusted over the "
        f"{len(paired)} rows of paired.csv; a verdict needs p_holm < {ALPHA:g}. A diverged "
        "run ranks worst. Per joint: paired.csv.",
    )
    names = distinct_titles(campaign.controllers) if names is None else names
    return doc.table(paired_rows(shown, names)).lines


def winners_markdown(campaign, long_rows, paired, metric=WINNER_METRIC, names=None):
    """The winner of each grid point, the controllers named by ``names`` ({controller:
    title}; default: their titles)."""
    names = distinct_titles(campaign.controllers) if names is None else names
    found = significant_winners(campaign, paired, metric)
    doc = Summary().section("Where each controller wins").add(power_note(paired))
    doc.para(
        "Median RMSE (window 0, summed over the joints) per controller; the winner is the "
        f"controller lower than each other one in the paired test (Holm-adjusted p < {ALPHA:g} "
        "over every row of paired.csv); elsewhere no significant difference. A controller with "
        "a diverged run at a point shows inf there."
    )
    table, per_point = [], by_arm(long_rows, campaign.grid)
    for point in sorted(per_point, key=_sortable):
        row = {p: _value(v) for p, v in zip(campaign.grid, point)}
        for c in campaign.controllers:
            e = per_point[point].get(c, {}).get(metric)
            median = math.nan if e is None else e["median"] if e["diverged"] == 0 else math.inf
            row[names[c]] = _fmt(median)
        winner = found.get(point)
        row["winner"] = names[winner] if winner else "no significant difference"
        table.append(row)
    return doc.table(table).lines


def write_summary(campaign, rows, out_dir, figures=True, figure_format="png", dpi=300):
    """Writes summary.md, summary.csv, paired.csv (and the figures, as ``figure_format`` at
    ``dpi``); returns the paths."""
    from ...reporting.campaign_figures import cell_winners, plot_campaign
    from ...reporting.study_pages import write_campaign_page

    long_rows = summary_rows(campaign, rows)
    paired = paired_table(campaign, rows)
    text = markdown(campaign, rows, long_rows, paired)
    paths = write_compared(out_dir, long_rows, paired, "summary.md", text)
    if figures:
        # The heat maps and the winner map mark a cell's winner only where the paired test
        # (Holm-adjusted) says so.
        verdicts = cell_winners(paired, list(campaign.grid), list(campaign.controllers))
        folder = os.path.join(out_dir, "figures")
        paths += plot_campaign(campaign, rows, folder, figure_format, dpi, verdicts=verdicts)
    return [paths[2], *paths[:2], *paths[3:], write_campaign_page(out_dir, campaign)]
