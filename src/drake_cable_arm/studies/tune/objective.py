"""The objective of a candidate from its runs' rows.

    cost(run) = rmse * sum_j rmse_deg_w0_j + tau_total_variation * sum_j tau_tv_j
    objective = mean_i cost(run_i) + worst_weight * max_i cost(run_i)      (over the samples)

A diverged run costs DIVERGED_COST, the worst a run can cost (every finite cost is capped
there), so a candidate that diverges anywhere ranks behind every one that never does; a
candidate refused before running (gain condition, field limits) gets REFUSED_COST, worse still.
"""

import math

import numpy as np

from ..campaign.summary import joint_sum

DIVERGED_COST = 1.0e6
REFUSED_COST = 1.0e7


def rmse_sum(row):
    """Sum over joints of the RMSE (deg) in metrics window 0 (NaN if one is not finite)."""
    return joint_sum(row, "rmse_deg_w0_j")


def tau_tv_sum(row):
    """Sum over joints of the total variation of tau_m (N m) (NaN if one is not finite)."""
    return joint_sum(row, "tau_tv_j")


def run_cost(row, objective):
    """The cost of one run (DIVERGED_COST if it diverged or any metric is not finite)."""
    if row["diverged"]:
        return DIVERGED_COST
    cost = objective.rmse * rmse_sum(row) + objective.tau_total_variation * tau_tv_sum(row)
    return min(cost, DIVERGED_COST) if math.isfinite(cost) else DIVERGED_COST


def candidate_objective(rows, objective, worst_weight):
    """mean + worst_weight * worst of the runs' costs (one run: its cost times 1 +
    worst_weight, so robust and nominal objectives share a scale)."""
    costs = np.array([run_cost(r, objective) for r in rows])
    return float(costs.mean() + worst_weight * costs.max())


def metric_summary(rows):
    """Means over the runs of what the objective reads, per joint: {name: value}; NaN where
    any run diverged."""
    out = {"runs": len(rows), "diverged": int(sum(bool(r["diverged"]) for r in rows))}
    for prefix in ("rmse_deg_w0_j", "max_deg_w0_j", "tau_tv_j"):
        for k in sorted(k for k in rows[0] if k.startswith(prefix)):
            out[k] = float(np.mean([r[k] for r in rows]))
    return out
