"""Figures of a campaign's rows, each with its caption (``captions.json`` beside them):
``rmse_distribution``, ``metrics_vs_<parameter>`` and, on a two-path grid, ``rmse_grid`` and
``winners_grid``, as docs/campaigns.md lists them. Reads rows (dicts) and the campaign's
controllers, vary and grid only; axes are named in words and units (``parameter_labels``).
"""

import json
import math
import os
import textwrap

import numpy as np

from ..files import atomic_write
from .figure_style import DEFAULT_DPI, check_format, controller_styles
from .figure_style import save as _save
from .parameter_labels import metric_label, parameter_label

BINS = 8


def _joints(rows, metric="rmse_deg_w0_j"):
    return sorted({int(k[len(metric) :]) for k in rows[0] if k.startswith(metric)}) if rows else []


def _color(c):
    """The controller's colour in every figure of the package (plug-ins included)."""
    return controller_styles([c])[c][1]


def _title(c, width=None):
    """The controller's title, wrapped to ``width`` characters (a narrow tick label, a cell)."""
    title = controller_styles([c])[c][0]
    return textwrap.fill(title, width) if width else title


def _ok(rows, c, key):
    return [
        r
        for r in rows
        if r["controller"] == c
        and not r["diverged"]
        and r.get(key) is not None
        and math.isfinite(r[key])
    ]


def _window(campaign):
    start, end = campaign.scenario.metrics.windows[0]
    return f"{start:g}-{end:g} s"


def plot_campaign(campaign, rows, folder, fmt="png", dpi=DEFAULT_DPI, verdicts=None):
    """Writes the figures and ``captions.json`` into ``folder`` (``fmt`` png, svg or pdf;
    ``dpi`` for png); returns the figures' paths.

    ``verdicts``: {(metric, grid point tuple): the controller that is significantly best
    there, or None}; see ``cell_winners``. None: no test was made, and no cell claims a
    winner."""
    check_format(fmt, dpi)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(folder, exist_ok=True)
    joints = _joints(rows)
    if not joints:
        return []
    figures = []  # (path, caption)
    figures.append(_plot_distribution(plt, campaign, rows, joints, folder, fmt, dpi))
    for p in scalar_parameters(campaign, rows):
        figures.append(_plot_metric_lines(plt, campaign, rows, p, folder, fmt, dpi))
    if campaign.grid and len(campaign.grid) == 2:
        figures.append(_plot_grid(plt, campaign, rows, joints, folder, fmt, dpi, verdicts))
        figures.append(_plot_winners(plt, campaign, rows, joints, folder, fmt, dpi, verdicts))
    record = [{"file": os.path.basename(p), "caption": c} for p, c in figures]
    atomic_write(
        os.path.join(folder, "captions.json"), lambda f: f.write(json.dumps(record, indent=1))
    )
    return [p for p, _ in figures]


def scalar_parameters(campaign, rows):
    """The gridded and varied columns of ``rows`` that hold numbers (at least two values)."""
    paths = list(campaign.grid or {}) + list(campaign.vary or {})
    found = []
    for k in rows[0]:
        if not any(k == p or k.startswith(p + "[") for p in paths):
            continue
        values = {r.get(k) for r in rows}
        numbers = {v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)}
        if len(numbers) >= 2:
            found.append(k)
    return found


def _plot_distribution(plt, campaign, rows, joints, folder, fmt, dpi):
    controllers = list(campaign.controllers)
    fig, axes = plt.subplots(1, len(joints), figsize=(4.2 * len(joints), 3.6), squeeze=False)
    for ax, j in zip(axes[0], joints, strict=True):
        key = f"rmse_deg_w0_j{j}"
        data = [[r[key] for r in _ok(rows, c, key)] or [math.nan] for c in controllers]
        box = ax.boxplot(data, whis=(5, 95), patch_artist=True, showfliers=True)
        for patch, c in zip(box["boxes"], controllers, strict=True):
            patch.set_facecolor(_color(c) or "0.7")
            patch.set_alpha(0.5)
        ax.set_xticks(
            range(1, len(controllers) + 1), [_title(c, 22) for c in controllers], fontsize=7
        )
        ax.set_title(f"joint {j}: RMSE over {_window(campaign)}", fontsize=9)
        ax.set_ylabel("RMSE (deg)")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{campaign.name}: RMSE over {campaign.num_samples} samples", fontsize=9)
    fig.tight_layout()
    path = os.path.join(folder, f"rmse_distribution.{fmt}")
    _save(fig, path, fmt, dpi)
    caption = (
        f"RMSE of each controller over {_window(campaign)}, per joint, across the campaign's "
        "runs that did not diverge: box = quartiles, line = median, whiskers = 5th-95th "
        "percentile, points beyond them drawn."
    )
    return path, caption


def _bins(x_all):
    """Bin centres and a function mapping a value to its bin: the distinct values of a
    gridded parameter, or ``BINS`` equal-width bins of a varied one (centre: the median of
    the values in it; an empty bin is not drawn)."""
    distinct = sorted(set(x_all))
    if len(distinct) <= BINS:
        return distinct, distinct.index, False
    edges = np.linspace(min(x_all), max(x_all), BINS + 1)

    def bin_of(x):
        return int(np.clip(np.searchsorted(edges, x, side="right") - 1, 0, BINS - 1))

    members = [[x for x in x_all if bin_of(x) == i] for i in range(BINS)]
    centres = [float(np.median(m)) if m else math.nan for m in members]
    return centres, bin_of, True


def _plot_metric_lines(plt, campaign, rows, p, folder, fmt, dpi):
    """Every error metric against parameter ``p``: one panel per metric, every controller."""
    metrics = [k for k in rows[0] if k.startswith(("rmse_deg_w", "max_deg_w"))]
    cols = min(2, len(metrics))
    nrows = math.ceil(len(metrics) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 2.9 * nrows), squeeze=False)
    for ax in axes.flat[len(metrics) :]:
        ax.set_visible(False)
    x_all = [r[p] for r in rows if isinstance(r.get(p), (int, float))]
    centres, bin_of, binned = _bins(x_all)
    for ax, m in zip(axes.flat, metrics, strict=False):
        for c in campaign.controllers:
            groups = [[] for _ in centres]
            for r in _ok(rows, c, m):
                if isinstance(r.get(p), (int, float)):
                    groups[bin_of(r[p])].append(r[m])
            xs = [x for x, g in zip(centres, groups, strict=True) if g]
            med = [float(np.median(g)) for g in groups if g]
            lo = [float(np.percentile(g, 25)) for g in groups if g]
            hi = [float(np.percentile(g, 75)) for g in groups if g]
            ax.plot(xs, med, "o-", ms=3, color=_color(c), label=_title(c))
            ax.fill_between(xs, lo, hi, color=_color(c), alpha=0.18, lw=0)
        ax.set_xlabel(parameter_label(p), fontsize=8)
        ax.set_ylabel(metric_label(m, campaign.scenario.metrics.windows), fontsize=8)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{campaign.name}: error metrics against {parameter_label(p)}", fontsize=9)
    fig.tight_layout()
    safe = p.replace(".", "_").replace("[", "_").replace("]", "")
    path = os.path.join(folder, f"metrics_vs_{safe}.{fmt}")
    _save(fig, path, fmt, dpi)
    how = (
        f"in {BINS} equal-width bins of the varied parameter (x: the median of each bin)"
        if binned
        else "at each of its values"
    )
    caption = (
        f"Every error metric against {parameter_label(p)} ({p}), {how}: per controller the "
        "median over the runs that did not diverge (line) and its interquartile range (band)."
    )
    return path, caption


def _median(rows, c, key, match):
    vals = [r[key] for r in rows if r["controller"] == c and match(r)]
    if any(v is None or not math.isfinite(v) for v in vals) or not vals:
        return math.nan  # a diverged run at that point
    return float(np.median(vals))


def _label(v):
    return "off" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def cell_winners(paired, grid_paths, controllers):
    """{(metric, point): winner or None} from a paired-comparison table (rows with the grid
    columns, ``metric``, ``a``, ``b`` and a Holm-adjusted ``verdict``): a controller wins a
    cell when it is the verdict of every pair it is in there."""
    cells = {}
    for row in paired:
        point = tuple(row.get(p) for p in grid_paths)
        cells.setdefault((row["metric"], point), []).append(row)
    out = {}
    for key, pairs in cells.items():
        winner = None
        for c in controllers:
            mine = [r for r in pairs if c in (r["a"], r["b"])]
            if mine and len(mine) == len(controllers) - 1 and all(r["verdict"] == c for r in mine):
                winner = c
        out[key] = winner
    return out


def _grid_axes(ax, campaign, tick_size):
    """The grid's values as ticks and its two parameters as the axes' names."""
    (p0, v0), (p1, v1) = campaign.grid.items()
    ax.set_xticks(range(len(v1)), [_label(y) for y in v1], fontsize=tick_size)
    ax.set_yticks(range(len(v0)), [_label(x) for x in v0], fontsize=tick_size)
    ax.set_xlabel(parameter_label(p1), fontsize=8)
    ax.set_ylabel(parameter_label(p0), fontsize=8)


def _grid_values(campaign, rows, c, key):
    (p0, v0), (p1, v1) = campaign.grid.items()
    return np.array(
        [
            [
                _median(rows, c, key, lambda r, x=x, y=y: r.get(p0) == x and r.get(p1) == y)
                for y in v1
            ]
            for x in v0
        ]
    )


def _plot_grid(plt, campaign, rows, joints, folder, fmt, dpi, verdicts):
    """Median RMSE heat maps, one row per joint on one colour scale across the controllers."""
    (p0, v0), (p1, v1) = campaign.grid.items()
    controllers = list(campaign.controllers)
    fig, axes = plt.subplots(
        len(joints), len(controllers), figsize=(3.6 * len(controllers) + 0.8, 3.0 * len(joints)),
        squeeze=False, layout="constrained",
    )  # fmt: skip
    for a, j in enumerate(joints):
        key = f"rmse_deg_w0_j{j}"
        z = {c: _grid_values(campaign, rows, c, key) for c in controllers}
        finite = np.concatenate([v[np.isfinite(v)] for v in z.values()])
        vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        for b, c in enumerate(controllers):
            ax = axes[a][b]
            im = ax.imshow(
                z[c], origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax
            )
            for (x, y), val in np.ndenumerate(z[c]):
                won = verdicts is not None and verdicts.get((key, (v0[x], v1[y]))) == c
                text = "div." if math.isnan(val) else f"{val:.2g}" + (" *" if won else "")
                ax.text(y, x, text, ha="center", va="center", fontsize=6.5, color="w",
                        fontweight="bold" if won else "normal")  # fmt: skip
                if won:
                    ax.add_patch(plt.Rectangle((y - 0.48, x - 0.48), 0.96, 0.96, fill=False,
                                               ec="red", lw=1.6))  # fmt: skip
            _grid_axes(ax, campaign, 7)
            ax.set_title(f"{_title(c, 40)}: joint {j}", fontsize=8)
        fig.colorbar(im, ax=list(axes[a]), fraction=0.03, label=f"median RMSE j{j} (deg)")
    fig.suptitle(f"{campaign.name}: median RMSE over {_window(campaign)}", fontsize=9)
    path = os.path.join(folder, f"rmse_grid.{fmt}")
    _save(fig, path, fmt, dpi)
    tested = verdicts is not None and any(
        m.startswith("rmse_deg_w0_j") for m, _ in (verdicts or {})
    )
    marked = (
        "A framed, starred cell: that controller is significantly best there on that joint "
        "(paired Wilcoxon signed-rank test over the cell's samples, Holm-adjusted, 5 %)."
        if tested
        else "This campaign tested no per-joint RMSE (paired_metrics), so no cell is marked; "
        "the winners figure gives the summed RMSE's winners."
        if verdicts is not None
        else "No significance test was made for this campaign, so no cell is marked."
    )
    caption = (
        f"Median RMSE over {_window(campaign)} of each controller (columns) and joint (rows) "
        f"over the grid of {parameter_label(p0)} and {parameter_label(p1)}; one colour scale "
        f"per joint for every controller, so colours compare across panels; 'div.': a run "
        f"diverged there. {marked}"
    )
    return path, caption


def cell_winner(verdicts, point, joints):
    """The significant winner of one grid cell, as ``summary.md`` names it: the verdict on the
    RMSE of window 0 summed over the joints where that was tested, else the controller that
    wins every joint's RMSE; None where no controller is significantly lowest (or no test)."""
    verdicts = verdicts or {}
    summed = ("rmse_deg_w0_sum", point)
    if len(joints) > 1 and summed in verdicts:
        return verdicts[summed]
    names = [verdicts.get((f"rmse_deg_w0_j{j}", point)) for j in joints]
    return names[0] if names and all(n == names[0] for n in names) else None


def _plot_winners(plt, campaign, rows, joints, folder, fmt, dpi, verdicts):
    """Per cell, the significant winner of the RMSE summed over the joints (``cell_winner``)."""
    (p0, v0), (p1, v1) = campaign.grid.items()
    fig, ax = plt.subplots(figsize=(1.5 * len(v1) + 2.4, 0.7 * len(v0) + 1.8), layout="constrained")
    for a, x in enumerate(v0):
        for b, y in enumerate(v1):
            best = cell_winner(verdicts, (x, y), joints)
            label = _title(best, 18) if best else "no significant\nwinner"
            ax.add_patch(plt.Rectangle((b - 0.5, a - 0.5), 1, 1, alpha=0.45,
                                       color=_color(best) if best else "0.85"))  # fmt: skip
            ax.text(b, a, label, ha="center", va="center", fontsize=7)
    ax.set_xlim(-0.5, len(v1) - 0.5)
    ax.set_ylim(-0.5, len(v0) - 0.5)
    _grid_axes(ax, campaign, 8)
    ax.set_title(f"{campaign.name}: significantly lowest RMSE, {_window(campaign)}", fontsize=9)
    path = os.path.join(folder, f"winners_grid.{fmt}")
    _save(fig, path, fmt, dpi)
    caption = (
        "Per grid cell, the controller whose RMSE summed over the joints is significantly "
        "lowest (where the campaign tested only per-joint RMSE: lowest on every joint), as "
        "summary.md names it (paired Wilcoxon signed-rank tests against each other controller "
        "over the cell's samples, Holm-adjusted, 5 %), else 'no significant winner'."
        + ("" if verdicts is not None else " No test was made for this campaign.")
    )
    return path, caption
