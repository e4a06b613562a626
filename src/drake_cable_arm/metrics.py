"""Tracking metrics and the tables that set ours beside the paper's.

Every metric is per joint and per controller, in degrees (errors) or N m (torques):
error RMSE and maximum absolute error over each scenario window, the convergence time (the
first time from which |e| stays below the scenario's threshold for its hold time, or to the end
of the run when no hold is set), and two chattering indices of tau_m over the run: its RMS and
its total variation sum |tau_k+1 - tau_k|.
"""

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

# The paper's Table 2 (experiment one, hardware), degrees: {controller: (joint1, joint2)}.
PAPER_TABLE2 = {
    "rmse": {"cnftsm_sta": (0.25, 0.18), "sm_sta": (0.33, 0.33), "nftsm_fast": (0.38, 0.31)},
    "max": {"cnftsm_sta": (0.94, 0.80), "sm_sta": (1.27, 1.05), "nftsm_fast": (1.59, 1.39)},
}
# The paper's Table 3: change of the proposed controller's metrics with the 0.5 kg payload, %.
PAPER_TABLE3_CHANGE = {"rmse": (-8.0, 11.1), "max": (6.4, 6.3)}
PAPER_SIMULATION_CLAIM = ("proposed converges fastest and tracks most precisely; Controller 2 "
                          "converges slowest; Controller 3 is the least precise")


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


def convergence_time(t, e, threshold, hold=None):
    """Per joint: the first t_c from which |e| < threshold holds for ``hold`` seconds, or to
    the end of the run when hold is None; inf when there is no such time."""
    out = np.full(e.shape[1], math.inf)
    last = t.size - 1
    for i in range(e.shape[1]):
        below = np.abs(e[:, i]) < threshold
        starts = np.nonzero(below & ~np.r_[False, below[:-1]])[0]  # runs of samples below
        stops = np.nonzero(below & ~np.r_[below[1:], False])[0]
        for a, b in zip(starts, stops):
            if (b == last) if hold is None else (t[b] - t[a] >= hold):
                out[i] = t[a]
                break
    return out


def total_variation(x, axis=0):
    return np.sum(np.abs(np.diff(x, axis=axis)), axis=axis)


@dataclass
class RunMetrics:
    """Metrics of one run. Window arrays are (windows x joints)."""

    controller: str
    windows: list          # [[start, end], ...]
    rmse_deg: np.ndarray
    max_deg: np.ndarray
    convergence_s: np.ndarray  # (joints,)
    tau_rms: np.ndarray        # (joints,)
    tau_tv: np.ndarray         # (joints,)


def compute_metrics(controller, logs, config, windows=None):
    """RunMetrics of aligned logs (arrays t, q_ref, q, tau_m; radians).

    ``config`` gives windows, convergence_threshold_deg and convergence_hold_s (a
    scenario.MetricsConfig); ``windows`` overrides its windows.
    """
    windows = config.windows if windows is None else windows
    threshold_deg, hold_s = config.convergence_threshold_deg, config.convergence_hold_s
    t = logs["t"]
    e_deg = np.rad2deg(logs["q_ref"] - logs["q"])
    r, m = [], []
    for start, end in windows:
        mask = window_mask(t, start, end)
        if not mask.any():
            raise ValueError(f"metrics window [{start}, {end}] s holds no sample of the run "
                             f"[{t[0]:g}, {t[-1]:g}] s")
        r.append(rmse(e_deg[mask]))
        m.append(np.max(np.abs(e_deg[mask]), axis=0))
    tau = logs["tau_m"]
    return RunMetrics(controller, [list(w) for w in windows], np.array(r), np.array(m),
                      convergence_time(t, e_deg, threshold_deg, hold_s), rmse(tau),
                      total_variation(tau))


def _fmt(x, digits=4):
    if math.isinf(x):
        return "never"
    return "n/a" if math.isnan(x) else f"{x:.{digits}g}"


def metrics_rows(scenario, runs, config):
    """Rows (dicts) of a scenario's metric table, one per controller and joint."""
    rows = []
    for r in runs:
        for i in range(r.rmse_deg.shape[1]):
            row = {"scenario": scenario, "controller": r.controller, "joint": i + 1}
            for w, (start, end) in enumerate(r.windows):
                row[f"rmse_deg_{start:g}-{end:g}s"] = r.rmse_deg[w, i]
                row[f"max_deg_{start:g}-{end:g}s"] = r.max_deg[w, i]
            row[f"convergence_s_{config.convergence_threshold_deg:g}deg"] = r.convergence_s[i]
            row["tau_rms_Nm"] = r.tau_rms[i]
            row["tau_total_variation_Nm"] = r.tau_tv[i]
            rows.append(row)
    return rows


def rows_to_markdown(rows):
    if not rows:
        return ""
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        lines.append("| " + " | ".join(
            _fmt(v) if isinstance(v, float) else str(v) for v in row.values()) + " |")
    return "\n".join(lines)


def rows_to_csv(rows):
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v)
                             for k, v in row.items()})
    return buf.getvalue()


def paper_table2_rows(runs):
    """Ours beside the paper's Table 2 (experiment one): RMSE and max error, 20-40 s."""
    rows = []
    for r in runs:
        if r.controller not in PAPER_TABLE2["rmse"]:
            continue
        for i in range(min(2, r.rmse_deg.shape[1])):
            rows.append({
                "controller": r.controller, "joint": i + 1,
                "rmse_deg_ours": float(r.rmse_deg[0, i]),
                "rmse_deg_paper": PAPER_TABLE2["rmse"][r.controller][i],
                "max_deg_ours": float(r.max_deg[0, i]),
                "max_deg_paper": PAPER_TABLE2["max"][r.controller][i]})
    return rows


def payload_change_rows(runs_without, runs_with):
    """Experiment two vs one: % change of RMSE and max error (the paper's Table 3 reports it
    for the proposed controller)."""
    base = {r.controller: r for r in runs_without}
    rows = []
    for r in runs_with:
        if r.controller not in base:
            continue
        b = base[r.controller]
        for i in range(r.rmse_deg.shape[1]):
            row = {"controller": r.controller, "joint": i + 1,
                   "rmse_deg_without": float(b.rmse_deg[0, i]),
                   "rmse_deg_with": float(r.rmse_deg[0, i]),
                   "rmse_change_pct_ours": float(100 * (r.rmse_deg[0, i] / b.rmse_deg[0, i] - 1)),
                   "max_deg_without": float(b.max_deg[0, i]),
                   "max_deg_with": float(r.max_deg[0, i]),
                   "max_change_pct_ours": float(100 * (r.max_deg[0, i] / b.max_deg[0, i] - 1))}
            if r.controller == "cnftsm_sta" and i < 2:
                row["rmse_change_pct_paper"] = PAPER_TABLE3_CHANGE["rmse"][i]
                row["max_change_pct_paper"] = PAPER_TABLE3_CHANGE["max"][i]
            else:
                row["rmse_change_pct_paper"] = math.nan
                row["max_change_pct_paper"] = math.nan
            rows.append(row)
    return rows


def ordering_verdict(runs, window_index=-1):
    """Plain-language check of the paper's ordering on these runs: per joint, which controller
    is most precise (lowest RMSE in the window) and which converges first."""
    lines = []
    names = [r.controller for r in runs]
    if not runs:
        return lines
    for i in range(runs[0].rmse_deg.shape[1]):
        rm = [r.rmse_deg[window_index, i] for r in runs]
        ct = [r.convergence_s[i] for r in runs]
        parts = [f"most precise {names[int(np.argmin(rm))]}, "
                 f"least precise {names[int(np.argmax(rm))]}"]
        if min(ct) == max(ct):
            parts.append("convergence: a tie (" + (
                "none converges" if math.isinf(ct[0]) else f"all at {ct[0]:g} s") + ")")
        else:
            parts.append(f"fastest convergence {names[int(np.argmin(ct))]}, "
                         f"slowest {names[int(np.argmax(ct))]}")
        lines.append(f"joint {i + 1}: " + "; ".join(parts))
    return lines
