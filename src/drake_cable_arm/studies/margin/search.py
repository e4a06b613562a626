"""The bisection of one stability boundary on integer positions 0 .. ``top``, independent of
how the runs are made (docs/margin.md). Its two ends are evaluated first: a single boundary
must lie between them (one end stable, the other not), else the search ends there and says so;
then it bisects the bracket [stable side, unstable side] until the two are adjacent. ``asks``
gives every open search's midpoint and, with more workers than open searches, those of the next
levels (speculation): the path taken is plain bisection's whatever the number of workers.
"""

import math
from dataclasses import dataclass, field


@dataclass
class Search:
    """One boundary search over positions 0 .. top, known as ``key`` (e.g. (grid point,
    controller)): the bracket's ``stable`` and ``unstable`` sides (None: not known yet, or
    none); ``outcome`` "" while open, then "boundary", "stable" or "unstable" (the whole
    range); ``results`` {position: stable?} of every position evaluated."""

    key: object
    top: int
    stable: int | None = None
    unstable: int | None = None
    outcome: str = ""
    results: dict = field(default_factory=dict)

    @property
    def open(self):
        return self.outcome == ""

    def wanted(self, depth):
        """The positions this search needs now: its two ends first, then the midpoints of
        the next ``depth`` levels of its bracket (not yet evaluated)."""
        if not self.open:
            return []
        ends = [p for p in (0, self.top) if p not in self.results]
        if ends:
            return ends
        out, brackets = [], [(self.stable, self.unstable)]
        for _ in range(depth):
            deeper = []
            for a, b in brackets:
                if abs(b - a) <= 1:
                    continue
                m = midpoint(a, b)
                if m not in self.results and m not in out:
                    out.append(m)
                deeper += [(a, m), (m, b)]
            brackets = deeper
        return out

    def settle(self):
        """Walks down the bracket as far as the results known take it."""
        if not self.open or 0 not in self.results or self.top not in self.results:
            return
        if self.stable is None and self.unstable is None:
            low, high = self.results[0], self.results[self.top]
            if low == high:  # no single boundary in the range
                self.outcome = "stable" if low else "unstable"
                self.stable, self.unstable = (self.top, None) if low else (None, 0)
                return
            self.stable, self.unstable = (0, self.top) if low else (self.top, 0)
        while abs(self.unstable - self.stable) > 1:
            m = midpoint(self.stable, self.unstable)
            if m not in self.results:
                return
            if self.results[m]:
                self.stable = m
            else:
                self.unstable = m
        self.outcome = "boundary"


def midpoint(a, b):
    """The position halfway between a and b (rounded towards a), strictly between them."""
    lo, hi = min(a, b), max(a, b)
    m = (lo + hi) // 2
    return m if a < b else hi - (m - lo)


def depth_for(workers, open_searches):
    """How many levels to ask for: enough to keep ``workers`` busy, at least one."""
    if open_searches == 0:
        return 1
    return max(1, int(math.floor(math.log2(workers / open_searches + 1))))


def asks(searches, workers):
    """[(search, position), ...]: what every open search needs now, enough levels deep to keep
    ``workers`` busy."""
    active = [s for s in searches if s.open]
    depth = depth_for(workers, len(active))
    return [(s, p) for s in active for p in s.wanted(depth)]


def run_searches(searches, evaluate, workers=1):
    """Runs every Search to its end; ``evaluate([(search, position), ...])`` returns
    [stable?, ...] in order (it may take the whole list in parallel). Returns the searches."""
    while any(s.open for s in searches):
        wanted = asks(searches, workers)
        if not wanted:
            raise RuntimeError("a search that is open asks for nothing")  # a bug, not input
        for (s, p), stable in zip(wanted, evaluate(wanted)):
            s.results[p] = bool(stable)
        for s in searches:
            s.settle()
    return searches
