"""A margin study as a study kind (``driver.Study``, docs/margin.md): its searches
(``search``'s bisection) asked round by round from the rows done so far, every run a ``Task``
of the single-run engine resolved here, run and stored by the driver; then the confirmation
trials of each decisive point. ``DIR/runs.parquet``: every run, its sample (= (trial x grid
points + search) x (top + 1) + position), controller, search, value, trial, the grid values and
the engine's row (its verdict).
"""

import math

from ...reporting.stability import COLUMNS as VERDICT_COLUMNS
from ..campaign.sampling import columns as grid_columns
from ..driver import run_study
from ..evaluate import Task, resolve_task_run
from ..replicates import no_noise_note, seed_matters
from .search import Search, asks


def replicates_repeat(spec):
    """True when ``spec`` asks for replicates that cannot differ: its scenario draws no sensor
    noise (the seed draws only that) and neither its parameter nor its grid sets any."""
    return bool(spec.replicates) and not seed_matters(spec.scenario, [spec.parameter, *spec.grid])


def unstable_by(spec, row):
    """The criteria of ``spec.fail_on`` that hold for ``row``, in FAIL_ON's order: a failed
    run is ``diverged``; ``growing``, ``limit_cycle`` and ``saturated`` are its verdicts
    (``reporting.stability``); ``rmse_ceiling``: any joint's RMSE in metrics window 0 above
    ``rmse_ceiling_deg``."""
    if row["diverged"]:
        return ["diverged"]
    held = set(str(row.get("verdicts") or "").split())
    out = [c for c in spec.fail_on if c in held]
    rmse = [v for k, v in row.items() if k.startswith("rmse_deg_w0_j")]
    ceiling = spec.rmse_ceiling_deg
    if "rmse_ceiling" in spec.fail_on and not all(math.isfinite(v) and v <= ceiling for v in rmse):
        out.append("rmse_ceiling")
    return out


def is_stable(spec, row):
    return not unstable_by(spec, row)


def criterion(spec, row):
    """The criterion that makes a run unstable (the first of ``unstable_by``), or ""."""
    return (unstable_by(spec, row) or [""])[0]


def failure_cause(spec, row):
    """Why a run counts as unstable: its verified failure cause, or the criterion."""
    return (row["failure"] or "diverged") if row["diverged"] else criterion(spec, row)


def sample_of(spec, search, position, trial=0):
    """The sample index of a run: (trial * grid points + search) * (top + 1) + position."""
    return (trial * len(spec.grid_points) + search) * (spec.top + 1) + position


def decisive(search):
    """The positions a search's answer rests on: the two sides of its boundary, or the
    range's two ends when it found none."""
    return [search.stable, search.unstable] if search.outcome == "boundary" else [0, search.top]


class MarginStudy:
    """``margin`` as a ``driver.Study``: its searches replayed from the rows done, then the
    confirmation trials of their decisive points."""

    kind = "margin"
    table = "runs.parquet"
    keys = ("sample", "controller")
    total = None  # a search: one progress line per run
    required = (VERDICT_COLUMNS[:2], "written before runs had verdicts")

    def __init__(self, spec, figures=True, figure_format="png", dpi=300):
        self.spec = spec
        self.name = spec.name
        self.figures = (figures, figure_format, dpi)
        self.log = print

    def identity(self):
        return self.spec.hash(), self.spec.canonical(), self.spec.inputs

    def first_runs(self):
        from ...scenario import resolve_run

        return [resolve_run(self.spec.scenario, self.spec.controllers[0])]

    def order(self, row):
        return row["sample"], row["controller"]

    def opened(self, store, done, log):
        self.log, spec, points = log, self.spec, self.spec.grid_points
        log(
            f"margin {spec.name} ({spec.hash()}): {spec.parameter} over [{spec.low:g}, "
            f"{spec.high:g}] for {len(spec.controllers)} controllers x {len(points)} grid "
            f"point{'s' if len(points) > 1 else ''}"
            + (f"; resuming from {len(done)} stored runs in {store.out_dir}" if done else ""),
            flush=True,
        )
        if replicates_repeat(spec):
            repeat = "s repeat" if spec.replicates > 1 else " repeats"
            consequence = (
                f" and the margin varies none: its {spec.replicates} replicate seed{repeat} "
                "each decisive point's run (seeds_held counts the same run again)"
            )
            log(no_noise_note(spec.scenario, consequence), flush=True)

    def searches(self, done):
        """Every search, walked down its bracket as far as the rows ``done`` take it."""
        spec = self.spec
        searches = [
            Search((g, c), spec.top) for g in range(len(spec.grid_points)) for c in spec.controllers
        ]
        by_key = {s.key: s for s in searches}
        for (sample, c), row in done.items():
            g, p = divmod(sample, spec.top + 1)  # trial 0's samples: g a grid point
            if (g, c) in by_key:
                by_key[g, c].results[p] = is_stable(spec, row)
        for s in searches:
            s.settle()
        return searches

    def task(self, search, position, trial=0):
        (g, c), spec = search.key, self.spec
        values, gains = spec.task(spec.grid_points[g], c, position, trial)
        # A list-valued grid value is stored as columns path[0], path[1], ... (a campaign's).
        columns = {"search": g, "value": spec.value(position), "trial": trial}
        columns.update(grid_columns(spec.grid_points[g]))
        run = resolve_task_run(spec.scenario, c, gains, values)
        return Task(run, sample_of(spec, g, position, trial), columns)

    def ask(self, done, workers):
        searches = self.searches(done)
        if any(s.open for s in searches):
            return [self.task(s, p) for s, p in asks(searches, workers)]
        spec = self.spec
        confirm = [
            (s, p, k)
            for s in searches
            for p in decisive(s)
            for k in range(1, spec.trials)
            if (sample_of(spec, s.key[0], p, k), s.key[1]) not in done
        ]
        if not confirm:
            return None
        self.log(
            f"confirming {2 * len(searches)} decisive points in {spec.trials - 1} more "
            f"run{'s' if spec.trials > 2 else ''} each",
            flush=True,
        )
        return [self.task(s, p, k) for s, p, k in confirm]

    def progress(self, row):
        what = f"{row['failure'] or 'unstable'}" if row["diverged"] else row["verdict"]
        trial = f" (trial {row['trial']})" if row.get("trial") else ""
        return f"  {row['controller']} at {row['value']:g}{trial}: {what}" + (
            f" at t = {row['diverged_at']:.3f} s" if row["diverged"] else ""
        )

    def report(self, rows, out_dir, session):
        from ...reporting.tables import rows_to_markdown
        from .report import margin_rows, write_report

        spec, log, wall = self.spec, session.log, session.wall
        by_key = {(r["sample"], r["controller"]): r for r in rows}
        margins = margin_rows(spec, self.searches(by_key), by_key)
        paths = write_report(spec, margins, rows, out_dir, wall, *self.figures, session.reused)
        log(rows_to_markdown(margins), flush=True)  # the margins, one line per search
        log(f"wrote {', '.join(paths)}", flush=True)
        log(
            f"margin {spec.name}: {len(rows)} runs ({session.reused} reused) in {wall:.1f} s wall",
            flush=True,
        )
        return margins, rows


def run_margin(spec, out_dir, *, figures=True, figure_format="png", dpi=300, **run):
    """Runs (or resumes) ``spec`` into ``out_dir``, holding the folder's lock; returns (margin
    rows, every run's row). ``run``: ``driver.run_study``'s ``workers``, ``scheduler``,
    ``log`` and ``first_run_check``."""
    return run_study(MarginStudy(spec, figures, figure_format, dpi), out_dir, **run)
