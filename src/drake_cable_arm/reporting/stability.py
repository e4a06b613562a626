"""Named stability verdicts of one run, decided from its logs, each with its evidence: each a
pure function of arrays (checked on constructed signals). docs/margin.md ("Stability
verdicts") states each verdict, its threshold (the constants below) and its evidence; a run's
``verdict`` is the first of VERDICTS that holds, ``verdicts`` every one that holds.
"""

import math
from dataclasses import dataclass, field

import numpy as np

VERDICTS = ("diverged", "growing", "limit_cycle", "saturated", "bounded")
GROWTH_WINDOWS = 6  # windows over the last two thirds of the run, each giving a peak |e|
GROWTH_FACTOR = 2.0  # the fitted exponential through those peaks grows by more than this
GROWTH_FLOOR_DEG = 1.0  # ... on a joint whose last window's peak |e| is at least this
LIMIT_CYCLE_DEG = 2.0  # the error's swing (each way, about its trend) that counts a cycle
LIMIT_CYCLE_TAU_NM = 5.0  # the torque's swing (each way, about its trend) that counts a cycle
LIMIT_CYCLE_CYCLES = 3  # full cycles in the last third that make the oscillation sustained
LIMIT_CYCLE_SMOOTH_S = 0.02  # both signals are first averaged over this (a moving mean)
SATURATED_SHARE = 0.10  # share of one joint's samples at its torque limit

# The columns a study's row carries (``Verdict.columns``), in this order.
COLUMNS = (
    "verdict",
    "verdicts",
    "verdict_evidence",
    "growth_ratio",
    "cycle_deg",
    "cycle_hz",
    "saturated_share",
)


@dataclass
class Verdict:
    """One run's verdict: ``name`` (one of VERDICTS), every verdict that holds (``names``),
    the evidence in words, and the numbers behind it (the largest over the joints): the
    envelope's growth factor (``growth``), the error cycles' amplitude (deg, 0: none
    sustained) and frequency (Hz), the share of samples at the torque limit."""

    name: str
    names: list = field(default_factory=list)
    evidence: str = ""
    growth_ratio: float = math.nan
    cycle_deg: float = 0.0
    cycle_hz: float = math.nan
    saturated_share: float = 0.0

    def columns(self):
        """The row columns (COLUMNS) of this verdict."""
        words = {"verdict": self.name, "verdicts": " ".join(self.names)}
        words["verdict_evidence"] = self.evidence
        return {**words, **{k: float(getattr(self, k)) for k in COLUMNS[3:]}}


def _as_2d(x):
    x = np.asarray(x, dtype=float)
    return x.reshape(-1, 1) if x.ndim == 1 else x


def growth(t, error_deg):
    """The growth of each joint's error envelope over the last two thirds of the run: the
    span split into GROWTH_WINDOWS equal windows, the envelope the peak |e| of each, and a
    least-squares line through ln(envelope) against the windows' mid-times. Returns per joint
    (rate in 1/s, factor = exp(rate * (last mid-time - first mid-time)), the envelopes as a
    (windows x n) array); ``error_deg`` is (N x n), deg, at times ``t`` (N,)."""
    t = np.asarray(t, dtype=float)
    e = np.abs(_as_2d(error_deg))
    edges = np.linspace(t[0] + (t[-1] - t[0]) / 3.0, t[-1], GROWTH_WINDOWS + 1)
    inside = [(t >= a - 1e-12) & (t <= b + 1e-12) for a, b in zip(edges, edges[1:])]
    if any(not m.any() for m in inside):  # a run too short to have samples in every window
        n = e.shape[1]
        return np.zeros(n), np.ones(n), np.zeros((GROWTH_WINDOWS, n))
    envelope = np.array([e[m].max(axis=0) for m in inside])
    mids = 0.5 * (edges[1:] + edges[:-1])
    logs = np.log(np.maximum(envelope, 1e-12))
    rate = np.polyfit(mids - mids[0], logs, 1)[0]
    return rate, np.exp(rate * (mids[-1] - mids[0])), envelope


def cycles(t, x, level):
    """The sustained oscillation of one signal ``x`` (N,) at times ``t``: (number of full
    cycles, their median amplitude, frequency in Hz) of the linearly detrended signal. A
    Schmitt trigger at +-level marks each crossing from below -level to above +level or back;
    k such crossings make k // 2 full cycles, each cycle's amplitude half the peak-to-peak
    between the crossings that bound it, and the frequency is the whole periods between the
    first crossing and the last one the same way, over the time between them. (0, 0.0, nan)
    when it never swings through +-level and back."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 3 or not np.all(np.isfinite(x)):
        return 0, 0.0, math.nan
    x = x - np.polyval(np.polyfit(t - t[0], x, 1), t - t[0])
    side = np.where(x >= level, 1, np.where(x <= -level, -1, 0))
    marked = np.nonzero(side)[0]
    flips = marked[1:][np.diff(side[marked]) != 0]  # the first sample past the other level
    if flips.size < 3:
        return 0, 0.0, math.nan
    amplitudes = [0.5 * (x[a:b].max() - x[a:b].min()) for a, b in zip(flips, flips[2:])]
    whole = (flips.size - 1) // 2  # periods between crossings the same way
    hz = whole / float(t[flips[2 * whole]] - t[flips[0]])
    return int(flips.size // 2), float(np.median(amplitudes)), hz


def smoothed(t, x, span=LIMIT_CYCLE_SMOOTH_S):
    """(times, moving mean of ``x`` (N,) over ``span`` s), the mean of each run of whole
    windows placed at its centre (N - w + 1 samples; ``x`` itself when w <= 1)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    dt = (t[-1] - t[0]) / max(t.size - 1, 1)
    w = int(round(span / dt)) if dt > 0 else 1
    if w <= 1 or w >= t.size:
        return t, x
    c = np.cumsum(np.r_[0.0, x])
    mean = (c[w:] - c[:-w]) / w
    centre = np.convolve(t, np.full(w, 1.0 / w), mode="valid")
    return centre, mean


def saturation(tau, tau_max):
    """Per joint, the share of samples whose |tau| is at or beyond its limit ``tau_max``
    (a per-joint list; None or empty: no limit, all zero)."""
    tau = np.abs(_as_2d(tau))
    if tau_max is None or len(tau_max) == 0:
        return np.zeros(tau.shape[1])
    limit = np.broadcast_to(np.asarray(tau_max, dtype=float), (tau.shape[1],))
    return np.mean(tau >= limit * (1.0 - 1e-9), axis=0)


def judge(t, error, tau, tau_max=None, failure="", failed_at=math.nan):
    """The Verdict of one run from its logs: ``t`` (N,) s, ``error`` (N x n) rad (q_ref - q),
    ``tau`` (N x n) N m (the commanded tau_m), ``tau_max`` the per-joint limit (None: none).
    A run that failed (``failure``, its verified cause; ``failed_at`` s) is ``diverged``,
    whatever its logs up to then (which may be None)."""
    if failure:
        when = f" at t = {failed_at:.4g} s" if math.isfinite(failed_at) else ""
        return Verdict("diverged", ["diverged"], f"failed{when} ({failure})")
    t = np.asarray(t, dtype=float)
    e = np.rad2deg(_as_2d(error))
    tau = _as_2d(tau)
    found, evidence = [], []
    verdict = Verdict("bounded")
    rate, factor, envelope = growth(t, e)
    end = envelope[-1]
    grows = (factor > GROWTH_FACTOR) & (end >= GROWTH_FLOOR_DEG)
    verdict.growth_ratio = float(factor.max()) if factor.size else math.nan
    if grows.any():
        j = int(np.argmax(np.where(grows, factor, -1.0)))
        found.append("growing")
        evidence.append(
            f"growing: joint {j + 1} error envelope x{factor[j]:.3g} over the last two thirds "
            f"(> {GROWTH_FACTOR:g}; fitted {rate[j]:.3g} 1/s, peaks {envelope[0, j]:.3g} to "
            f"{end[j]:.3g} deg)"
        )
    last = t >= t[0] + 2.0 * (t[-1] - t[0]) / 3.0 - 1e-12  # the last third of the run
    found_cycles = []  # (error first, amplitude, evidence)
    for what, signal, level, unit in (
        ("error", e, LIMIT_CYCLE_DEG, "deg"),
        ("torque", tau, LIMIT_CYCLE_TAU_NM, "N m"),
    ):
        for j in range(signal.shape[1]):
            n, amp, hz = cycles(*smoothed(t[last], signal[last, j]), level)
            if n < LIMIT_CYCLE_CYCLES:
                continue
            if what == "error" and amp > verdict.cycle_deg:
                verdict.cycle_deg, verdict.cycle_hz = amp, hz
            found_cycles.append(
                (
                    what == "error",
                    amp,
                    f"limit_cycle: joint {j + 1} {what} {amp:.3g} {unit} at {hz:.3g} Hz ({n} "
                    f"cycles of +-{level:g} {unit} over the last third)",
                )
            )
    if found_cycles:
        found.append("limit_cycle")
        evidence.append(max(found_cycles)[2])
    share = saturation(tau, tau_max)
    verdict.saturated_share = float(share.max()) if share.size else 0.0
    if verdict.saturated_share > SATURATED_SHARE:
        j = int(np.argmax(share))
        found.append("saturated")
        limit = float(np.ravel(tau_max)[min(j, len(tau_max) - 1)])
        evidence.append(
            f"saturated: joint {j + 1} at its {limit:g} N m limit on {100 * share[j]:.0f}% of "
            f"the samples (> {100 * SATURATED_SHARE:g}%)"
        )
    verdict.names = found or ["bounded"]
    verdict.name = verdict.names[0]
    verdict.evidence = "; ".join(evidence) if evidence else _bounded_evidence(e, factor)
    return verdict


def _bounded_evidence(e, factor):
    peak = float(np.max(np.abs(e))) if e.size else 0.0
    return (
        f"bounded: peak |e| {peak:.3g} deg, envelope x{float(np.max(factor)):.2f} over the last "
        "two thirds, no sustained cycle, limit not engaged"
    )


def run_verdict(logs, tau_max=None, failure="", failed_at=math.nan):
    """``judge`` of a run's aligned logs (``loop.simulate``: t, q_ref, q, tau_m)."""
    if failure or logs is None:
        return judge(None, None, None, tau_max, failure or "diverged", failed_at)
    return judge(logs["t"], logs["q_ref"] - logs["q"], logs["tau_m"], tau_max)
