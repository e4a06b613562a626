"""Honest outcomes of a tune: a search that cannot move is refused before it runs, and a tune
that ends without a feasible candidate stops with one line (``RunStopped``, exit 3) instead of
writing a ``best_gains.yaml`` that fails its own condition.
"""

from collections import Counter

import numpy as np

from ...errors import ConfigError, RunStopped

PROBES = (0.0, 0.25, 0.5, 0.75, 1.0)  # positions tried along each searched coordinate


def check_search_can_move(problem, where=""):
    """ConfigError naming ``search.<field>`` when no value of its range is within the gain's
    limits (every candidate would be refused and "tuned" would be the start)."""
    space = problem.space
    x0 = np.clip(space.position(problem.start), 0.0, 1.0)
    for k, coordinate in enumerate(space.coords):
        reasons = []
        for p in PROBES:
            x = x0.copy()
            x[k] = p
            mapping = space.mapping(x)
            try:
                problem.gains(mapping)
                break  # one allowed value: the search can move along it
            except ValueError as err:
                reasons.append(str(err))
        else:
            raise ConfigError(
                f"{where}search.{coordinate.name} = [{coordinate.low:g}, {coordinate.high:g}]: "
                f"no value of the range is allowed ({reasons[0][:120]}), so every candidate "
                "would be refused and the search cannot move: give a range within the limits",
                path=f"search.{coordinate.name}",
            )


def check_outcome(problem, rows):
    """RunStopped when no evaluated candidate is feasible (the start included), or when every
    candidate besides the start was refused: there is no tuned answer to stand by."""
    by_candidate = {}
    for r in rows:
        by_candidate.setdefault((r["generation"], r["candidate"]), r)
    start = by_candidate.get((0, 0))
    others = [r for key, r in by_candidate.items() if key != (0, 0)]
    feasible = [r for r in others if r["feasible"]]
    if feasible:
        return
    reasons = Counter(str(r["refused"] or "not feasible")[:80] for r in others)
    summary = "; ".join(f"{n} x {reason}" for reason, n in reasons.most_common(2))
    name = problem.spec.controller
    if start is None or not start["feasible"]:
        why = problem.refusal(problem.start) or "not feasible"
        raise RunStopped(
            f"tune {name}: no candidate is feasible, the start neither ({why[:80]}); "
            f"{len(others)} candidates refused ({summary}): no best_gains.yaml is written; "
            "loosen gain_condition or move the search ranges"
        )
    raise RunStopped(
        f"tune {name}: the search could not move: all {len(others)} candidates were refused "
        f"({summary}); the start is the only feasible gains, so no tuned gains are written"
    )
