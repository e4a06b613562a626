"""The one driver of every study kind (reproduce, campaign, margin, tune): what they share is
here, once; a kind says only what is its own (a ``Study``).

``run_study(study, out_dir, workers=..., scheduler=..., log=..., first_run_check=...)``:

1. probes the scheduler (an unreachable one is refused before the folder is claimed);
2. takes the folder's lock (``files.FolderLock``: a symbolic link, or a folder another
   process holds, is refused) and opens the study's store (``store.StudyStore``: the manifest
   with the study's identity, its hash and the SHA-256 of every input file; a folder of
   another kind or study, an edited input, a damaged manifest are refused by name);
3. verifies every stored part (damaged, foreign, lacking a column, outside the plan: refused
   by name) and reads the rows done;
4. runs the first-run integrator check (``loop.first_run``) when asked;
5. asks the study for tasks round by round (``ask(done)``: a plan-only study returns every
   missing task once, a search the next round from the rows done so far, None when it is
   finished) and runs them on the ``Runner`` (a spawned pool, or Dask), storing each row in
   batches of ``BATCH_ROWS`` rows or ``BATCH_SECONDS`` s (whole parts only: a SIGINT or SIGTERM
   keeps every finished row), with a progress line per row;
6. hands every row to ``study.report``, within the lock.

A resume replays the same path: the study asks again from the rows stored, and only what is
missing runs.
"""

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
    """What a study kind is to the driver.

    Attributes:
        kind: one of ``store.KINDS`` (names the manifest ``<kind>.json``).
        name: the study's name, for messages.
        table: the records' dataset folder; keys: the columns that identify a record.
        total: how many runs the study makes when it is known ahead (a progress line counts
            them), else None (a search: one line per run).
    """

    kind: str
    name: str
    table: str
    keys: tuple
    total: int | None

    def identity(self) -> tuple:
        """(hash, canonical text, {input file: SHA-256})."""

    def schema(self):
        """The pyarrow schema of every part (without it: each part typed by its rows)."""

    def expected(self):
        """{key tuple} a stored record may have (without it: any); another is refused."""

    def first_runs(self) -> list:
        """The RunSpecs the first-run integrator check runs."""

    def opened(self, store, done, log):
        """Called once the folder is claimed (``store``), with the rows stored: the heading
        line."""

    def ask(self, done, workers):
        """The next tasks (none of them in ``done``, {key: row}), or None when finished."""

    def progress(self, row) -> str:
        """What the progress line says of a finished row ("": nothing, for a study whose
        ``total`` is None)."""

    def report(self, rows, out_dir, session):
        """Writes the study's outputs from every row; returns what the caller gets back."""


# What a study may add (the driver's default in brackets): ``shared``, ``stamp_column``,
# ``infer`` (the store's; [False, None, True]); ``required`` ((columns, why) every part must
# hold [none]); ``order(row)`` (the rows merged into one part in this order [not merged]);
# ``worker`` (what a worker runs of a task [``evaluate.evaluate_task``]); ``record(task,
# result)`` (the row stored of a worker's result [the result]); ``write_part(store, rows)``
# (how a batch is stored [one part]); ``batch_rows`` [BATCH_ROWS]; ``progress_file`` (where
# the progress lines go [sys.stderr]; None: stdout); ``interrupted(err, tasks)`` (says what
# a SIGINT or SIGTERM left done, ``err.report``, before it is raised on).


class Runner:
    """Runs tasks (``evaluate.Task`` or ``evaluate.RunTask``, resolved here first: a worker
    gets a whole ``RunSpec``) and returns their rows in order.

    ``workers`` spawned processes (1: this process), or the Dask cluster at ``scheduler``
    (an address, a ``distributed.Client`` or a cluster). A context manager; leaving it (also
    on SIGINT/SIGTERM) ends every local worker::

        with Runner(workers=2) as runner:
            rows = runner.map([RunTask(text, "sm_sta", {"k1": [2.0]}, 0), ...])
    """

    def __init__(self, workers=None, scheduler=None, work=None, log=None):
        """``work``: how many tasks there are at most at once (the pool is no larger);
        ``log``: where a note goes when ``workers`` is capped (by the work or the CPUs)."""
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise ConfigError(
                f"--workers {workers!r} is not allowed: must be a whole number >= 1",
                path="--workers",
            )
        cpus = os.cpu_count() or 1
        wanted = workers or cpus
        self.workers = max(1, min(wanted, cpus, work or wanted))
        if workers is not None and self.workers < workers and scheduler is None and log:
            log(
                f"--workers {workers}: using {self.workers} (at most one per CPU, {cpus}, "
                f"and one per run to do{f', {work}' if work else ''})",
                flush=True,
            )
        self.scheduler = scheduler
        self._pool = None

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


class Session:
    """A study's run under way, as ``report`` sees it: its store, the rows stored when it
    began (``reused``), its wall time so far, and ``map`` (the runner, started when first
    needed)."""

    def __init__(self, store, workers, scheduler, log):
        self.store = store
        self.log = log
        self.reused = 0
        self.start = time.perf_counter()
        self._args = (workers, scheduler)
        self._runner = None

    @property
    def wall(self):
        return time.perf_counter() - self.start

    def runner(self, work=None):
        if self._runner is None:
            workers, scheduler = self._args
            self._runner = Runner(workers, scheduler, work=work, log=self.log).__enter__()
            where = f"Dask at {scheduler} (" if scheduler is not None else ""
            plural = "s" if self._runner.workers > 1 else ""
            self.log(
                f"running {f'{work} runs ' if work else ''}on {where}{self._runner.workers} "
                f"worker{plural}{')' if scheduler is not None else ''}",
                flush=True,
            )
        return self._runner

    @property
    def workers(self):
        return self._runner.workers if self._runner is not None else 1

    def map(self, tasks, on_row=None, fn=None):
        return self.runner().map(tasks, on_row, fn)

    def close(self, *exc):
        runner, self._runner = self._runner, None
        if runner is not None:
            runner.__exit__(*exc)


def make_store(study, out_dir):
    """The study's store in ``out_dir``, not opened yet (``check`` refuses what ``open``
    would, writing nothing)."""
    digest, canonical, inputs = study.identity()
    store = StudyStore(
        out_dir,
        study.kind,
        digest,
        name=study.name,
        inputs=inputs,
        canonical=canonical,
        table=study.table,
        keys=study.keys,
        shared=getattr(study, "shared", False),
        stamp_column=getattr(study, "stamp_column", None),
        infer=getattr(study, "infer", True),
    )
    store.schema = study.schema() if hasattr(study, "schema") else None
    return store


def open_store(study, out_dir):
    """The study's store in ``out_dir``, claimed and verified (see the module docstring)."""
    store = make_store(study, out_dir)
    if store.open():
        store.verify(study.expected() if hasattr(study, "expected") else None)
        required = getattr(study, "required", None)
        if required:
            store.require(*required)
    return store


def run_study(study, out_dir, *, workers=None, scheduler=None, log=print, first_run_check=False):
    """Runs (or resumes) ``study`` into ``out_dir`` (see the module docstring); returns what
    ``study.report`` returns."""
    if hasattr(scheduler, "probe"):
        scheduler.probe()  # an unreachable scheduler: refused before the folder is claimed
    with FolderLock(out_dir, "--out"):
        store = open_store(study, out_dir)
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
            order = getattr(study, "order", None)
            rows = store.merge(order) if order is not None else store.read()
            return study.report(rows, out_dir, session)
        finally:
            session.close(*sys.exc_info())


def _run_rounds(study, session, done):
    store, log = session.store, session.log
    total, already = study.total, len(done)
    batch, state = [], {"flushed": time.monotonic(), "shown": 0.0}
    start = time.monotonic()
    where = getattr(study, "progress_file", sys.stderr)
    record = getattr(study, "record", None)
    write = getattr(study, "write_part", None)

    def flush():
        write(store, batch) if write is not None else store.write_part(batch)
        batch.clear()
        state["flushed"] = time.monotonic()

    def on_row(index, result):
        row = record(tasks[index], result) if record is not None else result
        done[store.key(row)] = row
        batch.append(row)
        now = time.monotonic()
        limit = getattr(study, "batch_rows", BATCH_ROWS)
        if len(batch) >= limit or now - state["flushed"] >= BATCH_SECONDS:
            flush()
        if total is None:
            line = study.progress(row)
            if line:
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
        runner = session.runner(work=len(tasks) if total is not None else None)
        try:
            runner.map(tasks, on_row, getattr(study, "worker", None))
        except Interrupted as err:
            if hasattr(study, "interrupted"):
                study.interrupted(err, tasks)
            raise
        finally:
            flush()  # the finished rows are kept, interrupted or not


def _clock(seconds):
    if seconds == float("inf"):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"
