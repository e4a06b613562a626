"""The controller's timing record: for each status it answered, when the status was received
and when the command went out (time.perf_counter, s), and the figures the bridge reports."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LatencyLog:
    """One row per answered status: its time t_k (s), receipt and publish (wall clock, s).

    ``skipped`` counts statuses never answered (a gap in the status clock: lost, or
    superseded by a newer one pending in the same cycle), ``rejected`` malformed or
    wrong-sized messages, ``stale`` statuses older than one already answered.
    """

    period: float = 1e-3
    t: list = field(default_factory=list)
    receipt: list = field(default_factory=list)
    publish: list = field(default_factory=list)
    skipped: int = 0
    rejected: int = 0
    stale: int = 0

    def add(self, t, receipt, publish):
        self.t.append(t)
        self.receipt.append(receipt)
        self.publish.append(publish)

    def latencies(self):
        """Status receipt to command publish, s, one per command."""
        return np.asarray(self.publish) - np.asarray(self.receipt)

    def summary(self):
        """A dict of the reported figures (latencies in microseconds).

        A *missed deadline* is a status whose command went out more than one period h after it
        arrived, or a status never answered (skipped); the rate is the commands published per
        second of wall clock between the first and the last.
        """
        lat = self.latencies()
        n = lat.size
        late = self.skipped
        out = {
            "commands": n,
            "skipped": self.skipped,
            "rejected": self.rejected,
            "stale": self.stale,
            "median_us": float("nan"),
            "p99_us": float("nan"),
            "max_us": float("nan"),
            "missed_deadlines": late,
            "rate_hz": float("nan"),
        }
        if n:
            out.update(
                median_us=float(np.median(lat) * 1e6),
                p99_us=float(np.percentile(lat, 99) * 1e6),
                max_us=float(lat.max() * 1e6),
                missed_deadlines=int(np.sum(lat > self.period)) + late,
            )
        if n > 1:
            span = self.publish[-1] - self.publish[0]
            out["rate_hz"] = (n - 1) / span if span > 0 else float("nan")
        return out

    def arrays(self):
        """The record as arrays for the npz log."""
        return {
            "latency_t": np.asarray(self.t),
            "latency_receipt": np.asarray(self.receipt),
            "latency_publish": np.asarray(self.publish),
        }


def format_summary(s, period=1e-3):
    """One line of the figures of ``LatencyLog.summary``."""
    if not s["commands"]:
        return f"no status answered; ignored {s['rejected']} malformed, {s['stale']} stale"
    samples = s["commands"] + s["skipped"]
    return (
        f"latency status receipt -> command publish: median {s['median_us']:.0f} us, "
        f"p99 {s['p99_us']:.0f} us, max {s['max_us']:.0f} us; missed "
        f"{period * 1e3:g} ms deadlines: {s['missed_deadlines']} of {samples}; command "
        f"rate {s['rate_hz']:.1f} Hz; ignored {s['rejected']} malformed, {s['stale']} stale"
    )
