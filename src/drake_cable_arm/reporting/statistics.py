"""Uncertainty of many-run answers (docs/campaigns.md, "Statistics"): seeded bootstrap
intervals, paired Wilcoxon signed-rank tests between controllers run on the same samples,
Holm's adjustment and the verdicts they allow. A diverged run ranks worst in a paired
comparison (its value is +inf); ``describe`` summarises the finite values only and counts
the others as ``diverged``.
"""

import hashlib
import math

import numpy as np
from scipy import stats as _scipy_stats

BOOTSTRAP_RESAMPLES = 2000
CONFIDENCE = 0.95
ALPHA = 0.05
DESCRIBE_COLUMNS = (
    "n",
    "median",
    "median_ci_low",
    "median_ci_high",
    "mean",
    "mean_ci_low",
    "mean_ci_high",
    "p5",
    "p95",
    "worst",
    "diverged",
)
PAIRED_COLUMNS = (
    "metric",
    "a",
    "b",
    "n",
    "median_diff",
    "ci_low",
    "ci_high",
    "p_value",
    "p_holm",
    "verdict",
)


def stream_seed(seed, *labels):
    """A 63-bit seed from ``seed`` and ``labels`` only (so an interval does not depend on the
    order in which the others were computed)."""
    text = "\x1f".join([str(int(seed))] + [str(x) for x in labels])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little") >> 1


def _quantiles(x, q):
    """Percentiles without interpolating between infinite values (``inverted_cdf`` then)."""
    method = "linear" if np.all(np.isfinite(x)) else "inverted_cdf"
    return np.percentile(x, q, method=method)


def bootstrap_ci(values, statistic, seed, resamples=BOOTSTRAP_RESAMPLES, confidence=CONFIDENCE):
    """Percentile bootstrap interval (low, high) of ``statistic`` (a function of a 2-D array
    along axis 1) over ``values``, with ``resamples`` resamples drawn by
    ``numpy.random.default_rng(seed)``; (nan, nan) for fewer than 2 values (no interval)."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    draws = x[rng.integers(0, x.size, size=(resamples, x.size))]
    est = statistic(draws, axis=1)
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = _quantiles(est, [tail, 100.0 - tail])
    return float(low), float(high)


def describe(values, seed, diverged=0):
    """{DESCRIBE_COLUMNS: value} of the finite ``values`` (None and NaN are dropped); the
    medians' and means' 95 % bootstrap intervals are seeded by ``seed``. ``diverged`` is
    reported as given."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    out = dict.fromkeys(DESCRIBE_COLUMNS, math.nan)
    out["n"], out["diverged"] = int(x.size), int(diverged)
    if x.size == 0:
        return out
    out["median"], out["mean"] = float(np.median(x)), float(np.mean(x))
    out["median_ci_low"], out["median_ci_high"] = bootstrap_ci(x, np.median, seed)
    out["mean_ci_low"], out["mean_ci_high"] = bootstrap_ci(x, np.mean, stream_seed(seed, "mean"))
    out["p5"], out["p95"] = (float(v) for v in np.percentile(x, [5, 95]))
    out["worst"] = float(np.max(x))
    return out


def _differences(a, b):
    """a - b, 0 where both diverged (inf - inf: a tie)."""
    with np.errstate(invalid="ignore"):
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return np.where(np.isnan(d), 0.0, d)


def signed_rank_p(a, b):
    """Two-sided p-value of ``scipy.stats.wilcoxon(a, b)`` with its defaults; 1.0 when every
    difference is zero (nothing to rank: no evidence of a difference)."""
    d = _differences(a, b)
    if d.size == 0:
        return math.nan
    if not np.any(d != 0):
        return 1.0
    return float(_scipy_stats.wilcoxon(d).pvalue)


def holm(p_values):
    """Holm's step-down adjustment of ``p_values`` (NaN stays NaN and is not counted)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, math.nan)
    idx = np.flatnonzero(~np.isnan(p))
    m = idx.size
    order = idx[np.argsort(p[idx], kind="stable")]
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


def verdict(median_diff, p_holm, a, b, alpha=ALPHA):
    """``a`` or ``b`` (the lower error) where ``p_holm < alpha``, else ``"none"``."""
    if p_holm is None or math.isnan(p_holm) or p_holm >= alpha or median_diff == 0:
        return "none"
    return a if median_diff < 0 else b


def _value(row, metric):
    if row.get("diverged"):
        return math.inf
    v = row.get(metric)
    return math.inf if v is None or not math.isfinite(v) else float(v)


def paired_rows(rows, metric, a, b, seed, key="sample"):
    """One unadjusted row of PAIRED_COLUMNS (p_holm, verdict to fill) for controllers ``a``
    and ``b`` on ``metric`` over the ``key`` values both ran."""
    xa = {r[key]: _value(r, metric) for r in rows if r["controller"] == a}
    xb = {r[key]: _value(r, metric) for r in rows if r["controller"] == b}
    both = sorted(set(xa) & set(xb))
    va = np.array([xa[k] for k in both], dtype=float)
    vb = np.array([xb[k] for k in both], dtype=float)
    d = _differences(va, vb)
    low, high = bootstrap_ci(d, np.median, stream_seed(seed, metric, a, b))
    return {
        "metric": metric,
        "a": a,
        "b": b,
        "n": len(both),
        "median_diff": float(np.median(d)) if d.size else math.nan,
        "ci_low": low,
        "ci_high": high,
        "p_value": signed_rank_p(va, vb),
        "p_holm": math.nan,
        "verdict": "none",
    }


def paired_comparisons(rows, metrics, seed, controllers=None, group=(), key="sample"):
    """Every pair of ``controllers`` (default: in the order met) on every metric, within each
    ``group`` (grid paths: one family of rows per grid point), Holm-adjusted over all rows.

    Args:
        rows: run rows with ``controller``, ``diverged``, ``key`` (the sample, shared by the
            controllers' runs of one draw) and the metric columns.
        metrics: column names compared.
        seed: seeds the bootstrap intervals of the median differences.
        controllers: the order of the pairs (a before b).
        group: columns whose values make a family (e.g. a campaign's grid paths).
    Returns: a list of dicts: the ``group`` columns, then PAIRED_COLUMNS.
    """
    if controllers is None:
        controllers = list(dict.fromkeys(r["controller"] for r in rows))
    groups = {}
    for r in rows:
        groups.setdefault(tuple(r.get(g) for g in group), []).append(r)
    table = []
    for point in sorted(groups, key=_sortable):
        mine = groups[point]
        for m in metrics:
            for i, a in enumerate(controllers):
                for b in controllers[i + 1 :]:
                    row = dict(zip(group, point))
                    row.update(paired_rows(mine, m, a, b, stream_seed(seed, *point), key))
                    if row["n"]:
                        table.append(row)
    for row, p in zip(table, holm([r["p_value"] for r in table])):  # Holm over every row
        row["p_holm"] = p
        row["verdict"] = verdict(row["median_diff"], p, row["a"], row["b"])
    return table


def _sortable(point):
    return tuple((v is not None, v if v is not None else 0) for v in point)


def fmt_interval(value, low, high, digits=3):
    """``1.21 [1.18, 1.25]``; without an interval (one value) ``1.21 (n = 1)``."""

    def f(x):
        return "n/a" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"

    if math.isnan(low) and math.isnan(high):
        return f"{f(value)} (no interval)"
    return f"{f(value)} [{f(low)}, {f(high)}]"


def fmt_p(p):
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"
