"""Running a margin study on the campaign engine: every run a campaign task (``evaluate``),
on the same workers (local processes or Dask), its rows stored as they finish in the same
resumable folder layout; the searches themselves are ``search.run_searches``.

    DIR/campaign.json               the study's hash and canonical text (written first)
    DIR/runs.parquet/part-*.parquet every run: sample (= (trial * grid points + search) *
                                    stride + position), controller, search, value, trial,
                                    the grid values, the campaign row's columns (its verdict)
    DIR/margins.csv, DIR/summary.md, DIR/figures/margins.<format>

A re-run of the same study into DIR re-uses every stored run (the searches replay the same
path), so an interrupted study completes what was missing; one that only judges them otherwise
(``fail_on``, ``rmse_ceiling_deg``) re-uses them too. A folder written before runs had
verdicts (a part lacking the ``verdict`` column) is refused by name: its rows cannot be judged.

After the searches, each decisive point (the two sides of a boundary, or the range's ends) is
run again in the trials the spec asks for (``replicates`` seeds, ``confirm_duration``), and
``report`` says whether its verdict held.
"""

import math
import sys
import time

from ...files import FolderLock
from ...reporting.stability import COLUMNS as VERDICT_COLUMNS
from ..campaign.sampling import columns as grid_columns
from ..driver import Runner
from ..evaluate import RunTask, scenario_text
from ..store import StudyStore
from .search import Search, run_searches

BATCH_ROWS = 16  # a part file at least every this many finished rows ...
BATCH_SECONDS = 20.0  # ... or this often


def stride(spec):
    """Sample indices of one search: search * stride + position."""
    return spec.top + 1


def unstable_by(spec, row):
    """The criteria of ``spec.fail_on`` that hold for ``row``, in FAIL_ON's order: a failed
    run is ``diverged``; ``growing``, ``limit_cycle`` and ``saturated`` are its verdicts
    (``reporting.stability``); ``rmse_ceiling``: any joint's RMSE in metrics window 0 above
    ``rmse_ceiling_deg``."""
    if row["diverged"]:
        return ["diverged"]
    held = set(str(row.get("verdicts") or "").split())
    out = [c for c in spec.fail_on if c in held]
    if "rmse_ceiling" in spec.fail_on:
        rmse = [v for k, v in row.items() if k.startswith("rmse_deg_w0_j")]
        if not all(math.isfinite(v) and v <= spec.rmse_ceiling_deg for v in rmse):
            out.append("rmse_ceiling")
    return out


def is_stable(spec, row):
    """A run counts as stable unless a criterion of ``spec.fail_on`` holds for it."""
    return not unstable_by(spec, row)


def criterion(spec, row):
    """The criterion that makes a run unstable (the first of ``unstable_by``), or ""."""
    found = unstable_by(spec, row)
    return found[0] if found else ""


def failure_cause(spec, row):
    """Why a run counts as unstable: its verified failure cause, or the criterion."""
    if row["diverged"]:
        return row["failure"] or "diverged"
    return criterion(spec, row)


def sample_of(spec, search, position, trial=0):
    """The sample index of a run: (trial * grid points + search) * stride + position."""
    return (trial * len(spec.grid_points) + search) * stride(spec) + position


def decisive(search):
    """The positions a search's answer rests on: the two sides of its boundary, or the
    range's two ends when it found none."""
    if search.outcome == "boundary":
        return [search.stable, search.unstable]
    return [0, search.top]


class _Store:
    """The rows of the study: those stored, and new ones written in parts as they finish."""

    def __init__(self, spec, out_dir):
        self.store = StudyStore.of(out_dir, "margin", spec)
        self.resumed = self.store.open()
        if self.resumed:
            self.store.verify()  # a damaged or foreign part is named before anything runs
            self.store.require(VERDICT_COLUMNS[:2], "written before runs had verdicts")
        self.rows = {(r["sample"], r["controller"]): r for r in self.store.read()}
        self.batch, self.flushed = [], time.monotonic()

    def add(self, row):
        self.rows[(row["sample"], row["controller"])] = row
        self.batch.append(row)
        if len(self.batch) >= BATCH_ROWS or time.monotonic() - self.flushed >= BATCH_SECONDS:
            self.flush()

    def flush(self):
        self.store.write_part(self.batch)
        self.batch, self.flushed = [], time.monotonic()


def run_margin(
    spec,
    out_dir,
    workers=None,
    scheduler=None,
    log=print,
    figures=True,
    figure_format="png",
    dpi=300,
    first_run_check=False,
):
    """Runs (or resumes) ``spec`` into ``out_dir``, holding the folder's lock; returns (margin
    rows, every run's row)."""
    if hasattr(scheduler, "probe"):
        scheduler.probe()  # an unreachable scheduler: refused before the folder is claimed
    with FolderLock(out_dir, "--out"):
        return _run_locked(
            spec, out_dir, workers, scheduler, log, figures, figure_format, dpi, first_run_check
        )


def _run_locked(
    spec, out_dir, workers, scheduler, log, figures, figure_format, dpi, first_run_check
):
    from .report import margin_rows, write_report

    start = time.perf_counter()
    store = _Store(spec, out_dir)
    if first_run_check:
        from ...loop.first_run import first_run_check as check
        from ...scenario import resolve_run

        check(resolve_run(spec.scenario, spec.controllers[0]), log=log)
    points = spec.grid_points
    searches = [Search((g, c), spec.top) for g in range(len(points)) for c in spec.controllers]
    base = scenario_text(spec.scenario)
    reused = {"n": 0}
    log(
        f"margin {spec.name} ({spec.hash()}): {spec.parameter} over [{spec.low:g}, "
        f"{spec.high:g}] for {len(spec.controllers)} controllers x {len(points)} grid "
        f"point{'s' if len(points) > 1 else ''}"
        + (f"; resuming from {len(store.rows)} stored runs in {out_dir}" if store.rows else ""),
        flush=True,
    )

    def task(search, position, trial=0):
        g, c = search.key
        values, gains = spec.task(points[g], c, position, trial)
        # A list-valued grid value is stored as columns path[0], path[1], ... (a campaign's).
        columns = {"search": g, "value": spec.value(position), "trial": trial}
        columns.update(grid_columns(points[g]))
        sample = sample_of(spec, g, position, trial)
        return RunTask(base, c, gains, sample, columns, False, values)

    def run_missing(tasks):
        missing = [t for t in tasks if (t.sample, t.controller) not in store.rows]
        reused["n"] += len(tasks) - len(missing)
        if missing:
            try:
                runner.map(missing, lambda i, row: _progress(store, row, log))
            finally:
                store.flush()

    with Runner(workers, scheduler) as runner:
        log(
            f"running on {'Dask at ' + str(scheduler) if scheduler is not None else ''}"
            f"{runner.workers} worker{'s' if runner.workers > 1 else ''}",
            flush=True,
        )

        def evaluate(asks):
            tasks = [task(s, p) for s, p in asks]
            run_missing(tasks)
            return [is_stable(spec, store.rows[(t.sample, t.controller)]) for t in tasks]

        run_searches(searches, evaluate, runner.workers)
        if spec.trials > 1:
            log(
                f"confirming {2 * len(searches)} decisive points in {spec.trials - 1} more "
                f"run{'s' if spec.trials > 2 else ''} each",
                flush=True,
            )
            run_missing(
                [
                    task(s, p, k)
                    for s in searches
                    for p in decisive(s)
                    for k in range(1, spec.trials)
                ]
            )
    rows = store.store.merge(lambda r: (r["sample"], r["controller"]))
    margins = margin_rows(spec, searches, store.rows)
    wall = time.perf_counter() - start
    paths = write_report(
        spec, margins, rows, out_dir, wall, figures, figure_format, dpi, reused["n"]
    )
    log(margins_text(margins), flush=True)
    log(f"wrote {', '.join(paths)}", flush=True)
    log(
        f"margin {spec.name}: {len(rows)} runs ({reused['n']} reused) in {wall:.1f} s wall",
        flush=True,
    )
    return margins, rows


def _progress(store, row, log):
    store.add(row)
    what = f"{row['failure'] or 'unstable'}" if row["diverged"] else row["verdict"]
    trial = f" (trial {row['trial']})" if row.get("trial") else ""
    log(
        f"  {row['controller']} at {row['value']:g}{trial}: {what}"
        + (f" at t = {row['diverged_at']:.3f} s" if row["diverged"] else ""),
        file=sys.stderr,
        flush=True,
    )


def margins_text(margins):
    """The margins as lines, one per search."""
    from ...reporting.tables import rows_to_markdown

    return rows_to_markdown(margins)
