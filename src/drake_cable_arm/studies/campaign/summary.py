"""A campaign's summary: per controller (and grid point) the median, 5th and 95th percentile
and worst of each error metric over the runs that did not diverge, and the divergence rate,
as ``summary.md`` and ``summary.csv``; with a grid, which controller wins where.
"""

import math
import os

import numpy as np

from ...errors import FAILURE_CAUSES
from ...files import atomic_write
from ...reporting.tables import rows_to_csv, rows_to_markdown

STATS = ("median", "p5", "p95", "worst")


def error_metrics(rows):
    """The error metric columns (RMSE and maximum error per window and joint), in order."""
    keys = list(rows[0]) if rows else []
    return [k for k in keys if k.startswith(("rmse_deg_w", "max_deg_w"))]


def grid_key(campaign, row):
    return tuple(row.get(p) for p in campaign.grid)


def stats(values):
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return dict.fromkeys(STATS, math.nan)
    return {
        "median": float(np.median(x)),
        "p5": float(np.percentile(x, 5)),
        "p95": float(np.percentile(x, 95)),
        "worst": float(np.max(x)),
    }


def summary_rows(campaign, rows):
    """Long rows: grid values, controller, metric, runs, diverged, divergence_rate, the
    failed runs by verified cause (FAILURE_CAUSES, see ``loop.failure``), STATS."""
    out = []
    metrics = error_metrics(rows)
    groups = {}
    for row in rows:
        groups.setdefault((grid_key(campaign, row), row["controller"]), []).append(row)
    points = sorted({k[0] for k in groups}, key=_sortable)
    for point in points:
        for c in campaign.controllers:
            runs = groups.get((point, c), [])
            if not runs:
                continue
            ok = [r for r in runs if not r["diverged"]]
            for m in metrics:
                entry = dict(zip(campaign.grid, point))
                entry.update(
                    controller=c,
                    metric=m,
                    runs=len(runs),
                    diverged=len(runs) - len(ok),
                    divergence_rate=(len(runs) - len(ok)) / len(runs),
                    **failure_counts(runs),
                )
                entry.update(stats([r[m] for r in ok]))
                out.append(entry)
    return out


def failure_counts(runs):
    """{cause: how many of ``runs`` failed of it} for every cause in FAILURE_CAUSES."""
    return {c: sum(1 for r in runs if r.get("failure") == c) for c in FAILURE_CAUSES}


def _failures(entry):
    found = [f"{c} {entry[c]}" for c in FAILURE_CAUSES if entry.get(c)]
    return ", ".join(found) or "none"


def failures_markdown(rows):
    """One example message per cause that occurred (the first run's), for summary.md."""
    lines = []
    for cause in FAILURE_CAUSES:
        failed = [r for r in rows if r.get("failure") == cause]
        if failed:
            r = failed[0]
            lines.append(
                f"- {cause}: {len(failed)} run{'s' if len(failed) > 1 else ''}; e.g. sample "
                f"{r['sample']} {r['controller']}: {r.get('failure_error', '')}"
            )
    return ["## Failed runs by verified cause", "", *lines, ""] if lines else []


def _sortable(point):
    return tuple((v is not None, v if v is not None else 0) for v in point)


def _value(v):
    return "null" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def _fmt(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


def markdown(campaign, rows, long_rows):
    """summary.md's text."""
    lines = [f"# Campaign {campaign.name}", ""]
    if campaign.description:
        lines += [campaign.description, ""]
    lines += [
        f"Scenario {campaign.scenario.name} ({campaign.scenario.duration:g} s), "
        f"{campaign.samples} samples per controller"
        + (f" at each of {len(campaign.grid_points)} grid points" if campaign.grid else "")
        + f", seed {campaign.seed}; varied: "
        + (", ".join(campaign.vary) or "nothing")
        + ". Errors in degrees: median "
        "[5th, 95th percentile] and worst over the runs that did not diverge.",
        "",
    ]
    metrics = error_metrics(rows)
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
                "controller": c,
                "runs": first["runs"],
                "diverged": f"{100 * first['divergence_rate']:.0f} %",
                "failures": _failures(first),
            }
            for m in metrics:
                e = mine[m]
                row[m] = (
                    f"{_fmt(e['median'])} [{_fmt(e['p5'])}, {_fmt(e['p95'])}] "
                    f"worst {_fmt(e['worst'])}"
                )
            table.append(row)
        lines += [rows_to_markdown(table), ""]
    if campaign.grid:
        lines += winners_markdown(campaign, long_rows)
    lines += failures_markdown(rows)
    return "\n".join(lines)


def winners(campaign, long_rows, metric_prefix="rmse_deg_w0_"):
    """{grid point: (winner, {controller: median of the metric summed over joints})}; a
    controller that diverged in any run at a point cannot win there."""
    out = {}
    for e in long_rows:
        if not e["metric"].startswith(metric_prefix):
            continue
        point = tuple(e.get(p) for p in campaign.grid)
        entry = out.setdefault(point, {})
        score = e["median"] if e["divergence_rate"] == 0 else math.inf
        entry[e["controller"]] = entry.get(e["controller"], 0.0) + score
    return {
        p: (min(s, key=s.get) if min(s.values()) < math.inf else None, s) for p, s in out.items()
    }


def winners_markdown(campaign, long_rows):
    found = winners(campaign, long_rows)
    lines = [
        "## Where each controller wins",
        "",
        "Lowest median RMSE (window 0, summed over the joints) at each grid point; a "
        "controller with a diverged run at a point cannot win it.",
        "",
    ]
    table = []
    for point, (best, scores) in sorted(found.items(), key=lambda kv: _sortable(kv[0])):
        row = {p: _value(v) for p, v in zip(campaign.grid, point)}
        for c in campaign.controllers:
            row[c] = _fmt(scores.get(c, math.nan))
        row["winner"] = best or "none"
        table.append(row)
    return lines + [rows_to_markdown(table), ""]


def write_summary(campaign, rows, out_dir, figures=True, figure_format="png", dpi=300):
    """Writes summary.md, summary.csv (and the figures, as ``figure_format`` at ``dpi``);
    returns the paths."""
    long_rows = summary_rows(campaign, rows)
    md = os.path.join(out_dir, "summary.md")
    csv = os.path.join(out_dir, "summary.csv")
    atomic_write(md, lambda f: f.write(markdown(campaign, rows, long_rows) + "\n"))
    atomic_write(csv, lambda f: f.write(rows_to_csv(long_rows)))
    paths = [md, csv]
    if figures:
        from ...reporting.campaign_figures import plot_campaign

        paths += plot_campaign(campaign, rows, os.path.join(out_dir, "figures"), figure_format, dpi)
    from ...reporting.study_pages import write_campaign_page

    paths.append(write_campaign_page(out_dir, campaign))
    return paths
