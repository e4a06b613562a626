"""The one driver of every study kind (reproduce, campaign, margin, tune): what they share is
here, once; a kind says only what is its own (a ``Study``). See docs/campaigns.md.

``run_study(study, out_dir, workers=..., scheduler=..., log=..., first_run_check=...)``
probes the scheduler (before the folder is claimed), takes the folder's lock
(``files.FolderLock``), opens and verifies the study's store (``store.StudyStore``), runs the
first-run integrator check (``loop.first_run``) when asked, asks the study for tasks round by
round (``ask(done)``: every missing task once for a plan, the next round for a search, None when
finished) and runs them on the ``Runner``, storing the rows in whole parts of ``BATCH_ROWS``
rows or every ``BATCH_SECONDS`` s (a SIGINT or SIGTERM keeps every finished row) with a
progress line per row, then hands every row to ``study.report``, within the lock. A resume
replays the same path: only what is missing runs.
"""

import contextlib
import os
import sys
import time
from typing import Protocol

from ..errors import ConfigError
from ..files import FolderLock
from .execution import Interrupted
from .store import StudyStore

BATCH_ROWS = 16  # a part file at least every this many finished rows ...
BATCH_SECONDS = 20.0  # ... or this often


class Study(Protocol):
    """What a study kind is to the driver: ``kind`` (one of ``store.KINDS``), ``name`` (for
    messages), ``table`` (the records' dataset folder), ``keys`` (the columns of a record's
    key), ``total`` (how many runs, when known ahead: a progress line counts them; None: a
    search, one line per run); ``identity()``: (hash, canonical text, {input file: SHA-256});
    ``first_runs()``: the RunSpecs of the first-run integrator check; ``opened(store, done,
    log)``: called once the folder is claimed, with the rows stored (the heading line);
    ``ask(done, workers)``: the next tasks (none of them in ``done``, {key: row}), or None
    when finished; ``progress(row)``: what the progress line says of a finished row ("":
    nothing); ``report(rows, out_dir, session)``: writes the outputs from every row, returns
    what the caller gets back. What it may add is ``OPTIONAL``."""

    kind: str
    name: str
    table: str
    keys: tuple
    total: int | None

    def identity(self) -> tuple: ...
    def first_runs(self) -> list: ...
    def opened(self, store, done, log): ...
    def ask(self, done, workers): ...
    def progress(self, row) -> str: ...
    def report(self, rows, out_dir, session): ...


# What a study may add, and the driver's default: the store's ``shared``, ``stamp_column``,
# ``infer``; ``schema`` (every part's pyarrow schema), ``expected`` ({key tuple} a stored
# record may have), ``required`` ((columns, why) every part must hold); ``checked(store)``
# (the study's own checks and heading, before the folder is claimed); ``order(row)`` (the
# rows merged into one part in this order); ``worker`` (what a worker runs of a task);
# ``record(task, result)`` (the row stored of a result); ``write_part(store, rows)`` (how a
# batch is stored); ``batch_rows``; ``progress_file`` (None: stdout; default sys.stderr);
# ``interrupted(err, tasks)`` (sets ``err.report`` before a SIGINT or SIGTERM is raised on).
OPTIONAL = dict.fromkeys(
    ("stamp_column", "schema", "expected", "required", "checked", "order", "worker", "record")
    + ("write_part", "interrupted")
)
OPTIONAL.update(shared=False, infer=True, batch_rows=BATCH_ROWS)


def _hook(study, name):
    return getattr(study, name, OPTIONAL[name])


def capped_workers(asked, work=None, log=None, flag="--workers"):
    """How many local workers run ``work`` tasks (None: any number) when ``asked`` for (None:
    one per CPU): at most one per CPU and one per task; ``log`` gets a note when that is fewer
    than ``asked``."""
    cpus = os.cpu_count() or 1
    workers = max(1, min(asked or cpus, cpus, work or asked or cpus))
    if asked is not None and workers < asked and log:
        log(
            f"{flag} {asked}: using {workers} (at most one per CPU, {cpus}, and one per run to "
            f"do{f', {work}' if work else ''})",
            flush=True,
        )
    return workers


class Runner:
    """Runs tasks (``evaluate.Task`` or ``evaluate.RunTask``, resolved here first: a worker
    gets a whole ``RunSpec``) and returns their rows in order.

    ``workers`` spawned processes (1: this process), or the Dask cluster at ``scheduler``
    (an address, a ``distributed.Client`` or a cluster). A context manager; leaving it (also
    on SIGINT/SIGTERM) ends every local worker::

        with Runner(workers=2) as runner:
            rows = runner.map([RunTask(text, "sm_sta", {"k1": [2.0]}, 0), ...])

    ``work``: how many tasks there are at most at once (the pool is no larger); ``log``: where
    a note goes when ``workers`` is capped (by the work or the CPUs).
    """

    def __init__(self, workers=None, scheduler=None, work=None, log=None):
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise ConfigError(
                f"--workers {workers!r} is not allowed: must be a whole number >= 1",
                path="--workers",
            )
        self.asked, self.scheduler, self._pool = workers, scheduler, None
        self.workers = capped_workers(workers, work, log if scheduler is None else None)

    def __enter__(self):
        if self.scheduler is not None:
            from .execution_dask import DaskPool

            self._pool = DaskPool(self.scheduler).__enter__()
            self.workers = self._pool.workers
        else:
            from .execution import TaskPool

            self._pool = TaskPool(self.workers).__enter__()
        return self

    def __exit__(self, *exc):
        pool, self._pool = self._pool, None
        return pool.__exit__(*exc) if pool is not None else False

    def map(self, tasks, on_row=None, fn=None):
        """The results of ``fn(task)`` (default: each task's row, ``evaluate_task``) in order;
        ``on_row(index, result)`` as each finishes."""
        from . import evaluate

        if fn is None:
            tasks = [evaluate.resolved_task(task, f"tasks[{i}]") for i, task in enumerate(tasks)]
            fn = evaluate.evaluate_task  # looked up now: a test may stand in for it
        return self._pool.map(fn, [(task,) for task in tasks], on_row)


class Session(Runner):
    """A study's run under way, as ``report`` sees it: its store, the rows stored when it
    began (``reused``), its wall time so far, and ``map`` (a Runner whose pool starts when
    first needed; ``workers`` is 1 until then)."""

    def __init__(self, store, workers, scheduler, log):
        super().__init__(workers, scheduler)
        self.store, self.log, self.reused, self.start = store, log, 0, time.perf_counter()
        self.workers = 1

    @property
    def wall(self):
        return time.perf_counter() - self.start

    def runner(self, work=None):
        if self._pool is None:
            local = self.scheduler is None  # Dask's workers are the cluster's
            self.workers = capped_workers(self.asked, work, self.log if local else None)
            self.__enter__()
            where = "" if local else f"Dask at {self.scheduler} ("
            self.log(
                f"running {f'{work} runs ' if work else ''}on {where}{self.workers} "
                f"worker{'s' if self.workers > 1 else ''}{')' if where else ''}",
                flush=True,
            )
        return self

    def map(self, tasks, on_row=None, fn=None):
        return Runner.map(self.runner(), tasks, on_row, fn)


def make_store(study, out_dir):
    """The study's store in ``out_dir``, not opened yet (``check`` refuses what ``open``
    would, writing nothing)."""
    digest, canonical, inputs = study.identity()
    names = ("shared", "stamp_column", "infer")
    store = StudyStore(
        out_dir,
        study.kind,
        digest,
        name=study.name,
        inputs=inputs,
        canonical=canonical,
        table=study.table,
        keys=study.keys,
        **{n: _hook(study, n) for n in names},
    )
    store.schema = _hook(study, "schema")
    return store


def check_store(study, out_dir):
    """The study's store in ``out_dir``, checked and verified (what ``open_store`` refuses,
    refused: see the module docstring), not opened: nothing is written."""
    store = make_store(study, out_dir)
    store.check()
    store.verify(_hook(study, "expected"), _hook(study, "required"))
    return store


def open_store(study, out_dir):
    """The study's store in ``out_dir``, checked, verified (and by the study's ``checked``),
    then claimed."""
    store = check_store(study, out_dir)
    if checked := _hook(study, "checked"):
        checked(store)
    store.open()
    return store


@contextlib.contextmanager
def claimed(study, out_dir, scheduler=None):
    """``study``'s folder held for the block: the scheduler probed (an unreachable one is
    refused before the folder is claimed), the folder locked (``files.FolderLock``) and the
    store opened (``open_store``); yields the store."""
    if hasattr(scheduler, "probe"):
        scheduler.probe()
    with FolderLock(out_dir, "--out"):
        yield open_store(study, out_dir)


def run_study(study, out_dir, *, workers=None, scheduler=None, log=print, first_run_check=False):
    """Runs (or resumes) ``study`` into ``out_dir`` (see the module docstring); returns what
    ``study.report`` returns."""
    with claimed(study, out_dir, scheduler) as store:
        session = Session(store, workers, scheduler, log)
        try:
            if first_run_check:
                from ..loop.first_run import first_run_check as check

                for run in study.first_runs():
                    check(run, log=log)
            done = {store.key(r): r for r in store.read()}
            session.reused = len(done)
            study.opened(store, done, log)
            _run_rounds(study, session, done)
            order = _hook(study, "order")
            return study.report(store.merge(order) if order else store.read(), out_dir, session)
        finally:
            session.__exit__(*sys.exc_info())


def _run_rounds(study, session, done):
    store, log, total, already = session.store, session.log, study.total, len(done)
    where = getattr(study, "progress_file", sys.stderr)
    record, write = _hook(study, "record"), _hook(study, "write_part") or StudyStore.write_part
    batch, start = [], time.monotonic()
    state = {"flushed": start, "shown": 0.0}

    def flush():
        write(store, batch)
        batch.clear()
        state["flushed"] = time.monotonic()

    def on_row(index, result):
        row = record(tasks[index], result) if record else result
        done[store.key(row)] = row
        batch.append(row)
        now = time.monotonic()
        if len(batch) >= _hook(study, "batch_rows") or now - state["flushed"] >= BATCH_SECONDS:
            flush()
        if total is None:
            if line := study.progress(row):
                log(line, file=where, flush=True)
        elif now - state["shown"] >= 1.0 or len(done) == total:
            state["shown"] = now
            rate = (len(done) - already) / max(now - start, 1e-9)
            eta = (total - len(done)) / rate if rate > 0 else float("inf")
            log(
                f"[{len(done)}/{total}] {rate:.2f} runs/s, ETA {_clock(eta)}{study.progress(row)}",
                file=where,
                flush=True,
            )

    while (tasks := study.ask(done, session.workers)) is not None:
        if not tasks:
            raise RuntimeError(f"the {study.kind} asked for no task and is not finished")  # a bug
        session.runner(work=len(tasks) if total is not None else None)
        try:
            session.map(tasks, on_row, _hook(study, "worker"))
        except Interrupted as err:
            if interrupted := _hook(study, "interrupted"):
                interrupted(err, tasks)
            raise
        finally:
            flush()  # the finished rows are kept, interrupted or not


def _clock(seconds):
    if seconds == float("inf"):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"
