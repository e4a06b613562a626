"""Tracking metrics of one run, per joint, in degrees (errors) or N m (torques): error RMSE and
maximum |e| over each window, the convergence time, the RMS and total variation of tau_m, and
for a step reference the settling time and overshoot (docs/results.md; ``reporting.tables``
lays them out).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..scenario.schema import StepReference


def window_mask(t, start, end):
    """Samples with start <= t <= end (to within a nanosecond)."""
    return (t >= start - 1e-9) & (t <= end + 1e-9)


def clip_windows(windows, duration):
    """The windows cut to a run of ``duration`` s; those that start after it ends are dropped,
    and [0, duration] stands in when none is left (a shortened run, e.g. --duration)."""
    kept = [[w[0], min(w[1], duration)] for w in windows if w[0] < duration]
    return kept or [[0.0, duration]]


def rmse(x, axis=0):
    return np.sqrt(np.mean(np.square(x), axis=axis))


def convergence_time(t, e, threshold, hold=None, start=0.0):
    """Per joint: the first t_c >= ``start`` from which |e| < threshold holds for ``hold``
    seconds, or to the end of the run when hold is None; inf when there is no such time."""
    out = np.full(e.shape[1], math.inf)
    last = t.size - 1
    for i in range(e.shape[1]):
        below = (np.abs(e[:, i]) < threshold) & (t >= start - 1e-9)
        starts = np.nonzero(below & ~np.r_[False, below[:-1]])[0]  # runs of samples below
        stops = np.nonzero(below & ~np.r_[below[1:], False])[0]
        for a, b in zip(starts, stops):
            if (b == last) if hold is None else (t[b] - t[a] >= hold):
                out[i] = t[a]
                break
    return out


def total_variation(x, axis=0):
    return np.sum(np.abs(np.diff(x, axis=axis)), axis=axis)


def step_response(t, q, initial, final, start, band_pct=2.0):
    """Settling time (s, from the step's start) and overshoot (% of the step) per joint of a
    step from ``initial`` to ``final`` (per-joint arrays, same unit as q) starting at
    ``start`` (s, per joint).

    Settling: the first time from which |q - final| <= band_pct % of |final - initial| holds
    to the end of the run (inf if it never does). Overshoot: the largest excursion past
    ``final`` after the start, in the step's direction (0 when q never passes it). A joint
    whose step is zero gets NaN for both.
    """
    n = q.shape[1]
    settling, overshoot = np.full(n, math.nan), np.full(n, math.nan)
    for i in range(n):
        size = final[i] - initial[i]
        if size == 0.0:
            continue
        after = t >= start[i] - 1e-9
        outside = np.abs(q[:, i] - final[i]) > band_pct / 100.0 * abs(size)
        late = np.nonzero(outside & after)[0]
        if late.size == 0:
            settling[i] = 0.0
        elif late[-1] == t.size - 1:
            settling[i] = math.inf
        else:
            settling[i] = max(t[late[-1] + 1] - start[i], 0.0)
        past = (q[after, i] - final[i]) * math.copysign(1.0, size)
        overshoot[i] = max(0.0, float(past.max())) / abs(size) * 100.0
    return settling, overshoot


@dataclass
class RunMetrics:
    """Metrics of one run. Window arrays are (windows x joints)."""

    controller: str
    windows: list  # [[start, end], ...]
    rmse_deg: np.ndarray
    max_deg: np.ndarray
    convergence_s: np.ndarray  # (joints,)
    tau_rms: np.ndarray  # (joints,)
    tau_tv: np.ndarray  # (joints,)
    settling_s: np.ndarray | None = None  # (joints,), step references only
    overshoot_pct: np.ndarray | None = None  # (joints,), step references only


def compute_metrics(controller, logs, config, windows=None, reference=None):
    """RunMetrics of aligned logs (arrays t, q_ref, q, tau_m; radians).

    ``config`` gives windows, convergence_threshold_deg, convergence_hold_s,
    convergence_start_s and settling_band_pct (a scenario.MetricsConfig); ``windows``
    overrides its windows. With a ``reference`` that is a scenario.StepReference, the step's
    settling time and overshoot are computed too.
    """
    windows = config.windows if windows is None else windows
    threshold_deg, hold_s = config.convergence_threshold_deg, config.convergence_hold_s
    t = logs["t"]
    e_deg = np.rad2deg(logs["q_ref"] - logs["q"])
    r, m = [], []
    for start, end in windows:
        mask = window_mask(t, start, end)
        if not mask.any():
            raise ConfigError(
                f"metrics window [{start}, {end}] s holds no sample of the run "
                f"[{t[0]:g}, {t[-1]:g}] s",
                path="metrics.windows",
            )
        r.append(rmse(e_deg[mask]))
        m.append(np.max(np.abs(e_deg[mask]), axis=0))
    tau = logs["tau_m"]
    settling = overshoot = None
    if isinstance(reference, StepReference):
        n = logs["q"].shape[1]
        settling, overshoot = step_response(
            t,
            np.rad2deg(logs["q"]),
            _per_joint(reference.initial_deg, n),
            _per_joint(reference.final_deg, n),
            _per_joint(reference.start_s, n),
            config.settling_band_pct,
        )
    return RunMetrics(
        controller,
        [list(w) for w in windows],
        np.array(r),
        np.array(m),
        convergence_time(t, e_deg, threshold_deg, hold_s, config.convergence_start_s),
        rmse(tau),
        total_variation(tau),
        settling,
        overshoot,
    )


def _per_joint(values, n):
    values = np.asarray(values, dtype=float)
    return np.full(n, values[0]) if values.size == 1 else values


def run_metrics(scenario, result):
    """The RunMetrics of ``result`` (a RunResult) over the scenario's windows, cut to its run."""
    m, logs = scenario.metrics, result.logs
    windows = clip_windows(m.windows, logs["t"][-1])
    return compute_metrics(result.controller, logs, m, windows, scenario.reference)
