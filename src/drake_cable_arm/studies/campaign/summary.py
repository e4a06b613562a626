"""A campaign's summary, with its uncertainty.

- ``summary.csv``: per grid point, controller and error metric (each ``rmse_deg_w{w}_j{j}`` /
  ``max_deg_w{w}_j{j}`` and their sums over the joints, ``..._sum``): ``n`` (runs that did not
  diverge), median and mean each with a seeded 95 % bootstrap interval, p5, p95, worst (over
  the runs that did not diverge) and the number of diverged runs
  (``reporting.statistics.describe``).
- ``paired.csv``: every pair of controllers on the same samples (common random numbers), per
  grid point and metric of ``paired_metrics`` (default: every summary metric): the median of a
  - b with its bootstrap interval, the two-sided Wilcoxon signed-rank p-value
  (``scipy.stats.wilcoxon(a, b)``), its Holm adjustment over every row of the file and the
  verdict (``reporting.statistics.paired_comparisons``); a diverged run ranks worst.
- ``summary.md``: the tables, and a winner only where the tests name one ("no significant
  difference" elsewhere); with a grid, the winner of each grid point. It names each controller
  by its title (``ControllerSpec.title``); the CSV files keep the references the campaign
  lists.
"""

import math
import os

from ...errors import FAILURE_CAUSES
from ...files import atomic_write
from ...reporting.statistics import (
    ALPHA,
    describe,
    fmt_interval,
    fmt_p,
    paired_comparisons,
    stream_seed,
)
from ...reporting.tables import (
    distinct_titles,
    heading,
    rows_to_csv,
    rows_to_markdown,
    title_of,
)

WINNER_METRIC = "rmse_deg_w0_sum"


def error_metrics(rows):
    """The error metrics of ``rows``: per window, each joint's RMSE then their sum, each
    joint's maximum error then their sum (``rmse_deg_w0_j1, ..., rmse_deg_w0_sum, ...``)."""
    keys = list(rows[0]) if rows else []
    out = []
    for kind in ("rmse_deg_w", "max_deg_w"):
        per_window = {}
        for k in keys:
            if k.startswith(kind) and "_j" in k:
                per_window.setdefault(k[len(kind) :].split("_j")[0], []).append(k)
        for w in sorted(per_window, key=int):  # a sum only where there is more than one joint
            out += per_window[w] + ([f"{kind}{w}_sum"] if len(per_window[w]) > 1 else [])
    return sorted(out, key=lambda m: (int(m.split("_w")[1].split("_")[0]), m.startswith("max")))


def with_sums(rows):
    """``rows`` with ``..._sum`` columns: each metric summed over the joints (NaN where any
    joint's value is missing, as in a diverged run)."""
    metrics = error_metrics(rows)
    sums = [m for m in metrics if m.endswith("_sum")]
    out = []
    for r in rows:
        extra = {}
        for s in sums:
            parts = [r.get(k) for k in metrics if k.startswith(s[: -len("sum")] + "j")]
            ok = all(v is not None and math.isfinite(v) for v in parts)
            extra[s] = float(sum(parts)) if ok else math.nan
        out.append({**r, **extra})
    return out


def grid_key(campaign, row):
    return tuple(row.get(p) for p in campaign.grid)


def summary_rows(campaign, rows):
    """Long rows: grid values, controller, metric, runs, then ``statistics.DESCRIBE_COLUMNS``
    and the failed runs by verified cause (FAILURE_CAUSES, see ``loop.failure``)."""
    rows = with_sums(rows)
    out = []
    metrics = error_metrics(rows)
    groups = {}
    for row in rows:
        groups.setdefault((grid_key(campaign, row), row["controller"]), []).append(row)
    for point in sorted({k[0] for k in groups}, key=_sortable):
        for c in campaign.controllers:
            runs = groups.get((point, c), [])
            if not runs:
                continue
            ok = [r for r in runs if not r["diverged"]]
            for m in metrics:
                entry = dict(zip(campaign.grid, point))
                entry.update(controller=c, metric=m, runs=len(runs))
                seed = stream_seed(campaign.seed, *point, c, m)
                entry.update(describe([r[m] for r in ok], seed, diverged=len(runs) - len(ok)))
                entry.update(failure_counts(runs))
                out.append(entry)
    return out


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
    return (
        WINNER_METRIC if any(WINNER_METRIC in r for r in with_sums(rows[:1])) else "rmse_deg_w0_j1"
    )


def significant_winners(campaign, paired, metric=WINNER_METRIC):
    """{grid point: controller or None}: the controller whose verdict is lower than every other
    controller's on ``metric`` at that point (Holm-adjusted, p < 0.05); None where no
    controller beats all the others significantly."""
    by = {}
    for r in paired:
        if r["metric"] == metric:
            by.setdefault(tuple(r.get(p) for p in campaign.grid), []).append(r)
    out = {}
    for point, pairs in by.items():
        out[point] = None
        for c in campaign.controllers:
            mine = [p for p in pairs if c in (p["a"], p["b"])]
            if mine and all(p["verdict"] == c for p in mine):
                out[point] = c
    return out


def failure_counts(runs):
    """{cause: how many of ``runs`` failed of it} for every cause in FAILURE_CAUSES."""
    return {c: sum(1 for r in runs if r.get("failure") == c) for c in FAILURE_CAUSES}


def _failures(entry):
    found = [f"{c} {entry[c]}" for c in FAILURE_CAUSES if entry.get(c)]
    return ", ".join(found) or "none"


def titles(campaign):
    """{controller reference: its title} of the campaign's controllers."""
    return distinct_titles(campaign.controllers)


def failures_markdown(rows, names=None):
    """One example message per cause that occurred (the first run's), for summary.md
    (``names``: {controller: title})."""
    lines = []
    for cause in FAILURE_CAUSES:
        failed = [r for r in rows if r.get("failure") == cause]
        if failed:
            r = failed[0]
            lines.append(
                f"- {cause}: {len(failed)} run{'s' if len(failed) > 1 else ''}; e.g. sample "
                f"{r['sample']} {title_of(r['controller'], names)}: "
                f"{r.get('failure_error', '')}"
            )
    return ["## Failed runs by verified cause", "", *lines, ""] if lines else []


def _sortable(point):
    return tuple((v is not None, v if v is not None else 0) for v in point)


def _value(v):
    return "null" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def _fmt(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


def _cell(e):
    if e["n"] == 0:
        return "all diverged"
    return (
        f"{fmt_interval(e['median'], e['median_ci_low'], e['median_ci_high'])} "
        f"(p5-p95 {_fmt(e['p5'])}-{_fmt(e['p95'])}, worst {_fmt(e['worst'])})"
    )


def markdown(campaign, rows, long_rows, paired=None):
    """summary.md's text (``paired``: paired.csv's rows, computed from ``rows`` if None)."""
    if paired is None:
        paired = paired_table(campaign, rows)
    names = titles(campaign)
    lines = heading(f"Campaign {campaign.name}", campaign.description)
    lines += [
        f"Scenario {campaign.scenario.name} ({campaign.scenario.duration:g} s), "
        f"{campaign.samples} samples per controller"
        + (f" at each of {len(campaign.grid_points)} grid points" if campaign.grid else "")
        + f", seed {campaign.seed}; varied: "
        + (", ".join(campaign.vary) or "nothing")
        + ". Errors in degrees: median [95 % bootstrap interval of the median] (5th-95th "
        "percentile, worst) over the runs that did not diverge; `..._sum` is the sum over the "
        "joints. Every statistic of every metric is in summary.csv.",
        "",
    ]
    if campaign.samples == 1:
        lines += [
            "One sample per controller: no interval and no test can be computed; rerun "
            "with `samples` >= 6 for a paired test to be able to decide.",
            "",
        ]
    shown = [m for m in error_metrics(with_sums(rows)) if m.startswith("rmse_deg_w0")]
    by = {}
    for e in long_rows:
        by.setdefault(tuple(e.get(p) for p in campaign.grid), []).append(e)
    for point, entries in by.items():
        if campaign.grid:
            lines += [
                "## " + ", ".join(f"{p} = {_value(v)}" for p, v in zip(campaign.grid, point)),
                "",
            ]
        table = []
        for c in campaign.controllers:
            mine = {e["metric"]: e for e in entries if e["controller"] == c}
            if not mine:
                continue
            first = next(iter(mine.values()))
            row = {
                "controller": names[c],
                "runs": first["runs"],
                "diverged": first["diverged"],
                "failures": _failures(first),
            }
            for m in shown:
                row[m] = _cell(mine[m])
            table.append(row)
        lines += [rows_to_markdown(table), ""]
    lines += paired_markdown(campaign, paired, names)
    if campaign.grid:
        lines += winners_markdown(campaign, long_rows, paired, winner_metric(rows), names)
    lines += failures_markdown(rows, names)
    return "\n".join(lines)


def paired_markdown(campaign, paired, names=None):
    """Paired tests of the summed metrics (without a grid; with one see the winners), the
    controllers named by ``names`` ({controller: title}; default: their titles)."""
    if campaign.grid:
        return []
    names = titles(campaign) if names is None else names
    shown = [r for r in paired if r["metric"].endswith("_sum")] or paired
    lines = power_note(paired) + [
        "## Paired comparisons",
        "",
        f"Controller a against b on the same samples: median of a - b [95 % bootstrap "
        f"interval], two-sided Wilcoxon signed-rank p (scipy), Holm-adjusted over the "
        f"{len(paired)} rows of paired.csv; a verdict needs p_holm < {ALPHA:g}. A diverged "
        "run ranks worst. Per joint: paired.csv.",
        "",
    ]
    table = []
    for r in shown:
        table.append(
            {
                "metric": r["metric"],
                "a - b": f"{title_of(r['a'], names)} - {title_of(r['b'], names)}",
                "n": r["n"],
                "median a - b": fmt_interval(r["median_diff"], r["ci_low"], r["ci_high"]),
                "p": fmt_p(r["p_value"]),
                "p Holm": fmt_p(r["p_holm"]),
                "verdict": (
                    f"{title_of(r['verdict'], names)} lower"
                    if r["verdict"] != "none"
                    else "no significant difference"
                ),
            }
        )
    return lines + [rows_to_markdown(table), ""] if table else []


def power_note(paired):
    """A line saying when the sample count is too small for any verdict: the smallest two-sided
    p an exact signed-rank test of n pairs can give is 2 / 2^n, and Holm multiplies the
    smallest p of the file by its number of rows."""
    if not paired:
        return []
    n = min(r["n"] for r in paired)
    smallest = 2.0 / 2.0**n
    if n > 50 or smallest * len(paired) < ALPHA:
        return []
    return [
        f"Too few samples to decide: with n = {n} pairs the smallest p a signed-rank test can "
        f"give is {smallest:.2g}, and Holm over the {len(paired)} rows of paired.csv needs p < "
        f"{ALPHA / len(paired):.2g}; no verdict is possible at this sample count.",
        "",
    ]


def winners_markdown(campaign, long_rows, paired, metric=WINNER_METRIC, names=None):
    """The winner of each grid point, the controllers named by ``names`` ({controller:
    title}; default: their titles)."""
    names = titles(campaign) if names is None else names
    found = significant_winners(campaign, paired, metric)
    medians = {}
    for e in long_rows:
        if e["metric"] == metric:
            point = tuple(e.get(p) for p in campaign.grid)
            score = e["median"] if e["diverged"] == 0 else math.inf
            medians.setdefault(point, {})[e["controller"]] = score
    lines = [
        "## Where each controller wins",
        "",
        *power_note(paired),
        f"Median RMSE (window 0, summed over the joints) per controller; the winner is the "
        f"controller lower than each other one in the paired test (Holm-adjusted p < {ALPHA:g} "
        "over every row of paired.csv); elsewhere no significant difference. A controller with "
        "a diverged run at a point shows inf there.",
        "",
    ]
    table = []
    for point in sorted(medians, key=_sortable):
        row = {p: _value(v) for p, v in zip(campaign.grid, point)}
        for c in campaign.controllers:
            row[names[c]] = _fmt(medians[point].get(c, math.nan))
        winner = found.get(point)
        row["winner"] = names[winner] if winner else "no significant difference"
        table.append(row)
    return lines + [rows_to_markdown(table), ""]


def write_summary(campaign, rows, out_dir, figures=True, figure_format="png", dpi=300):
    """Writes summary.md, summary.csv, paired.csv (and the figures, as ``figure_format`` at
    ``dpi``); returns the paths."""
    long_rows = summary_rows(campaign, rows)
    paired = paired_table(campaign, rows)
    md = os.path.join(out_dir, "summary.md")
    csv = os.path.join(out_dir, "summary.csv")
    pcsv = os.path.join(out_dir, "paired.csv")
    atomic_write(md, lambda f: f.write(markdown(campaign, rows, long_rows, paired) + "\n"))
    atomic_write(csv, lambda f: f.write(rows_to_csv(long_rows)))
    atomic_write(pcsv, lambda f: f.write(rows_to_csv(paired)))
    paths = [md, csv, pcsv]
    if figures:
        from ...reporting.campaign_figures import cell_winners, plot_campaign

        # The heat maps and the winner map mark a cell's winner only where the paired test
        # (Holm-adjusted) says so.
        verdicts = cell_winners(paired, list(campaign.grid), list(campaign.controllers))
        paths += plot_campaign(
            campaign, rows, os.path.join(out_dir, "figures"), figure_format, dpi, verdicts=verdicts
        )
    from ...reporting.study_pages import write_campaign_page

    paths.append(write_campaign_page(out_dir, campaign))
    return paths
