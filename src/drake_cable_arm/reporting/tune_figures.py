"""The figures of a tune (``plot_tune``; docs/tuning.md): ``objective.<fmt>``,
``convergence.<fmt>`` and ``errors.<fmt>`` (png by default, at ``DPI``), each with its legend
outside the axes kept whole (``figure_style.save(tight=True)``). Reads the tune's result only.
"""

import math
import os

from ..controllers import controller_title
from .figure_style import plt, save

DPI = 120


def plot_tune(result, folder, fmt="png", dpi=DPI):
    """Writes the figures of ``result`` into ``folder`` in ``fmt`` (png, svg or pdf; a png at
    ``dpi``); returns their paths."""
    os.makedirs(folder, exist_ok=True)
    title = controller_title(result.problem.spec.controller)
    how = dict(fmt=fmt, dpi=dpi)
    paths = [
        plot_objective(result, os.path.join(folder, f"objective.{fmt}"), title, **how),
        plot_convergence(
            result.records,
            result.start_objective,
            f"{title}: convergence",
            os.path.join(folder, f"convergence.{fmt}"),
            **how,
        ),
    ]
    if result.traces:
        paths.append(plot_errors(result, os.path.join(folder, f"errors.{fmt}"), title, **how))
    return paths


def _outside(ax, fontsize=8):
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=fontsize)


def plot_objective(result, path, title, fmt="png", dpi=DPI):
    fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
    best = math.inf
    xs, ys, best_line = [], [], []
    for g, values in result.history:
        finite = [v for v in values if v < 1e6]
        xs += [g] * len(finite)
        ys += finite
        best = min([best] + finite)
        best_line.append((g, best))
    ax.scatter(xs, ys, s=12, color="0.55", label="candidates (simulated, not diverged)")
    ax.plot(*zip(*best_line), color="tab:red", lw=1.8, label="best so far")
    ax.axhline(result.start_objective, color="k", ls="--", lw=1, label="start")
    ax.set_xlabel("generation (0: the start)")
    ax.set_ylabel("objective")
    if ys and min(ys) > 0:
        ax.set_yscale("log")
    ax.set_title(f"{title}: objective per generation", fontsize=10)
    _outside(ax)
    return save(fig, path, fmt, dpi, tight=True)


def plot_errors(result, path, title, fmt="png", dpi=DPI):
    n = next(iter(result.traces.values()))[1].shape[1]
    fig, axes = plt.subplots(
        n, 1, figsize=(8, 2.4 * n), sharex=True, squeeze=False, layout="constrained"
    )
    styles = {"start": dict(color="0.45", lw=0.9), "tuned": dict(color="tab:red", lw=0.9)}
    for name, (t, e) in result.traces.items():
        for j, ax in enumerate(axes[:, 0]):
            ax.plot(t, e[:, j], label=f"{name} gains", **styles[name])
    for j, ax in enumerate(axes[:, 0]):
        ax.set_ylabel(f"$e_{j + 1}$ (deg)")
        ax.grid(alpha=0.3)
    _outside(axes[0, 0])
    axes[-1, 0].set_xlabel("time $t$ (s)")
    shown = "unmodified" if result.problem.spec.compare_unmodified else "nominal"
    fig.suptitle(
        f"{title} on {result.problem.scenario.name} ({shown}):\n"
        "tracking error, start vs tuned gains",
        fontsize=10,
    )
    return save(fig, path, fmt, dpi, tight=True)


def plot_convergence(records, start_objective, title, path, fmt="png", dpi=DPI):
    """Best and median objective, and the step size, per generation of each run."""
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True, layout="constrained")
    for r in records:
        if not r.generations:
            continue
        g = [row["restart_generation"] for row in r.generations]
        label = f"run {r.restart} (popsize {r.popsize})"
        line = ax.plot(g, [row["best"] for row in r.generations], lw=1.8, label=f"{label}: best")
        color = line[0].get_color()
        medians = [min(row["median"], 1e6) for row in r.generations]
        ax.plot(g, medians, lw=0.9, ls=":", color=color, label=f"{label}: median")
        bx.plot(g, [row["sigma"] for row in r.generations], color=color)
    ax.axhline(start_objective, color="k", ls="--", lw=1, label="start")
    ax.set_ylabel("objective")
    ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    _outside(ax, fontsize=7)
    bx.set_ylabel("CMA-ES sigma")
    bx.set_yscale("log")
    bx.set_xlabel("generation of the run")
    return save(fig, path, fmt, dpi, tight=True)
