"""When a CMA-ES run of a tune stops, and the record of how it converged.

A run stops at the first of: pycma's own termination criteria (``tolfun``, ``tolx``,
``tolstagnation``, ``tolflatfitness``, ...), the plateau rule (the best objective of the run
improved by less than ``plateau_tolerance`` of itself over the last ``plateau_generations``
generations) and the budget (the run's ceiling of generations: ``budget`` then, and only then).

``convergence.csv`` holds per generation the restart, its generation, the simulations so far,
the best objective of the run so far, the generation's median objective and CMA-ES's step size
after it; ``figures/convergence.png`` draws them (``reporting.tune_figures``).
"""

import math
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
