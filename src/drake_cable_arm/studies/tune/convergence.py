"""When a CMA-ES run of a tune stops, and the record of how it converged.

A run stops at the first of: pycma's own termination criteria (``tolfun``, ``tolx``,
``tolstagnation``, ``tolflatfitness``, ...), the plateau rule (the best objective of the run
improved by less than ``plateau_tolerance`` of itself over the last ``plateau_generations``
generations) and the budget (the run's ceiling of generations: ``budget`` then, and only then).

``convergence.csv`` holds per generation the restart, its generation, the simulations so far,
the best objective of the run so far, the generation's median objective and CMA-ES's step size
after it; ``figures/convergence.png`` draws them.
"""

import math
import os
from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunRecord:
    """One CMA-ES run of a tune: its settings, its generations, why it stopped."""

    restart: int
    popsize: int
    seed: int
    ceiling: int  # generations the budget allows
    generations: list = field(default_factory=list)  # convergence rows
    stopped: str = ""
    best: float = math.inf
    best_key: tuple = None  # (generation, candidate) of its best feasible candidate
    best_x: np.ndarray = None


def plateau(bests, generations, tolerance):
    """The plateau rule on ``bests`` (the run's best objective after each generation): a
    reason (text) when the best improved by less than ``tolerance`` x |best| over the last
    ``generations`` generations, else ""."""
    if generations <= 0 or len(bests) <= generations:
        return ""
    before, now = bests[-1 - generations], bests[-1]
    if not (math.isfinite(before) and math.isfinite(now)):
        return ""
    gain = before - now
    if gain <= tolerance * abs(before):
        share = gain / abs(before) if before else 0.0
        return (
            f"plateau (the best improved by {100 * share:.2g} % over the last {generations} "
            f"generations, less than {100 * tolerance:g} %)"
        )
    return ""


def stop_reason(record, optimizer, stop):
    """Why ``record``'s run stops after its last generation ("" to go on)."""
    cma_reasons = optimizer.stop_reasons()
    if cma_reasons:
        return "pycma " + ", ".join(f"{k} ({_short(v)})" for k, v in sorted(cma_reasons.items()))
    bests = [g["best"] for g in record.generations]
    reason = plateau(bests, stop.plateau_generations, stop.plateau_tolerance)
    if reason:
        return reason
    if len(record.generations) >= record.ceiling:
        return f"budget (the ceiling of {record.ceiling} generations was reached)"
    return ""


def _short(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def generation_row(record, generation, simulations, values, feasible, sigma):
    """The convergence row of one generation (``values`` its candidates' objectives, of which
    the ``feasible`` ones may be the best)."""
    eligible = [v for v, ok in zip(values, feasible) if ok]
    previous = record.generations[-1]["best"] if record.generations else math.inf
    return {
        "restart": record.restart,
        "generation": generation,
        "restart_generation": len(record.generations) + 1,
        "simulations": simulations,
        "best": min([previous] + eligible),
        "median": float(np.median(values)),
        "sigma": sigma,
        "popsize": record.popsize,
    }


def plot_convergence(records, start_objective, title, path):
    """Best and median objective, and the step size, per generation of each run."""
    import matplotlib.pyplot as plt

    from ...reporting.figure_style import save  # sets the Agg backend

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    for r in records:
        if not r.generations:
            continue
        g = [row["restart_generation"] for row in r.generations]
        label = f"run {r.restart} (popsize {r.popsize})"
        line = ax.plot(g, [row["best"] for row in r.generations], lw=1.8, label=f"{label}: best")
        ax.plot(
            g,
            [min(row["median"], 1e6) for row in r.generations],
            lw=0.9,
            ls=":",
            color=line[0].get_color(),
            label=f"{label}: median",
        )
        bx.plot(g, [row["sigma"] for row in r.generations], color=line[0].get_color())
    ax.axhline(start_objective, color="k", ls="--", lw=1, label="start")
    ax.set_ylabel("objective")
    ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    bx.set_ylabel("CMA-ES sigma")
    bx.set_yscale("log")
    bx.set_xlabel("generation of the run")
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    save(fig, path, "png", 120)
