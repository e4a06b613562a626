"""Where many runs execute: a pool of worker processes, or this process, that a SIGINT or
SIGTERM stops within seconds.

Workers are never forked from this process: pydrake (pybind11) and CPython both document
deadlocks when a threaded parent forks. Where the platform has it (Linux, macOS) they are
forked from a ``multiprocessing`` **forkserver**: one server process, spawned at this process's
first pool and kept for the next ones, that imported ``PRELOAD`` (pydrake's systems and
multibody, the closed loop, ``studies.evaluate``) before it forks, so that a worker starts in
milliseconds instead of paying a fresh interpreter and the pydrake import (about 1-1.5 s CPU
each). The server runs no Python thread; its only other threads are OpenBLAS's pools (NumPy's,
SciPy's), which OpenBLAS stops before a fork (``pthread_atfork``), and it computes nothing
itself. Elsewhere the workers are spawned (``start_method="spawn"`` asks for that anywhere).

A forked worker is what a spawned one would be: multiprocessing hands it this process's
``sys.path``, ``sys.argv``, working directory and ``__main__`` (as ``__mp_main__``), and the
pool's initializer the rest of what a spawned worker inherits and the server may have had
otherwise when it started: the environment (``os.environ``), the umask, stdout and stderr; all
as they are when the pool starts. (What a preloaded module or library read from the
environment as it loaded, e.g. OPENBLAS_NUM_THREADS, is the server's; none of this package's
modules reads it then.)

API (everything a backend needs; a Dask backend can reuse ``interrupt_signals`` and
``Interrupted`` and offer the same ``map``)::

    with TaskPool(jobs) as pool:                       # jobs == 1: runs in this process
        results = pool.map(fn, tasks, on_result=None)  # fn(*task) per task, in task order

* ``on_result(index, result)`` runs in this process as each task finishes (completion order);
  use it to report progress or to save.
* The first task that raises cancels the queued tasks, ends the workers, and its exception
  is re-raised here.
* SIGINT or SIGTERM (to this process, or Ctrl-C to its process group) raises
  ``Interrupted`` from ``map`` after the queued tasks are cancelled and every worker is
  ended: each gets SIGTERM (a worker raises inside its task, so ``finally`` blocks and the
  temporary-file cleanup of ``files.write_together`` run), then SIGKILL after
  ``GRACE_S``. ``Interrupted.finished`` and ``.unfinished`` hold the task indices.
  Workers start with SIGINT and SIGTERM blocked (a spawned one inherits this process's mask
  while the pool starts, a forked one the server's, which was started under the same mask)
  and ignore SIGINT themselves (the parent decides). A signal while the pool starts stops it
  once the worker being started is (for the first pool, once the server has imported
  ``PRELOAD``, about a second).
* A worker dies with this process should it be killed outright (SIGKILL): it watches the
  pipe that multiprocessing keeps open from this process to it (``parent_process().sentinel``)
  and sends itself SIGTERM when it closes, so its cleanup runs; on Linux it also dies with its
  OS parent (PR_SET_PDEATHSIG: this process for a spawned worker, the server for a forked
  one). The server itself ends once this process and every worker are gone (each holds its
  "alive" pipe), so nothing of a killed study is left running.
"""

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import ConfigError, RunStopped
from ..files import defer_if_held, note_stop, signals_held, stop_scope

_HELD = {signal.SIGINT, signal.SIGTERM}

GRACE_S = 1.0  # how long an ended worker may take to clean up before SIGKILL

# What the forkserver imports once, before it forks any worker: what every run needs (pydrake,
# the closed loop, a study's task and its metrics and verdict) and, when this process imported
# them before its first pool (a study that uses them, e.g. reproduce), its replicate
# statistics (SciPy) and figures (Matplotlib). Never pyarrow: its allocator starts a thread.
PRELOAD = (
    "pydrake.systems.framework",
    "pydrake.systems.analysis",
    "pydrake.multibody.plant",
    "drake_cable_arm.loop.simulate",
    "drake_cable_arm.studies.evaluate",
    "drake_cable_arm.reporting.metrics",
    "drake_cable_arm.reporting.stability",
)
PRELOAD_IF_IMPORTED = ("drake_cable_arm.reporting.replicates", "drake_cable_arm.reporting.figures")


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a job.

    Attributes:
        signum: the signal; finished, unfinished: indices of the tasks that did and did not
        finish (``map``'s); exit_code: 128 + signum, the shell's convention; report: what
        a caller sets to say what was and was not done (one line).
    """

    report = ""

    def __init__(self, signum, finished=(), unfinished=()):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.finished = list(finished)
        self.unfinished = list(unfinished)

    @property
    def signame(self):
        return signal.Signals(self.signum).name

    @property
    def exit_code(self):
        return 128 + self.signum


class Caught:
    """What ``interrupt_signals`` saw: ``signum`` of the first signal, or 0."""

    signum = 0

    def interrupted(self, finished=(), unfinished=()):
        return Interrupted(self.signum, finished, unfinished)


@contextlib.contextmanager
def interrupt_signals():
    """Within the block, SIGINT and SIGTERM raise ``Interrupted`` in the main thread (a no-op
    elsewhere, where Python cannot install handlers); the previous handlers come back on
    exit. Yields a ``Caught``: pybind11 can turn an exception raised inside a Drake callback
    into another one (a TypeError of an argument conversion), so a caller that sees any
    exception checks ``caught.signum`` to know it was a signal."""
    caught = Caught()
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return

    def handler(signum, frame):
        if defer_if_held(signum):  # handled when the held block ends
            return
        if not caught.signum:
            caught.signum = signum
        note_stop(signum)
        raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with stop_scope():
            yield caught
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


# --- worker side -------------------------------------------------------------------------

_in_task = False
_terminating = False


class _Terminated(BaseException):
    """Raised inside a worker's task by SIGTERM so that its cleanup runs."""


def _worker_sigterm(signum, frame):
    global _terminating
    _terminating = True
    if _in_task:
        raise _Terminated()
    os._exit(128 + signum)


def _worker_init(parent=None):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_sigterm)
    if parent is not None:  # a forked worker: what a spawned one would have inherited
        parent.apply()
    # Started with SIGINT and SIGTERM blocked (see the module docstring): a Ctrl-C that came
    # meanwhile is dropped (ignored), a SIGTERM runs the handler now.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _HELD)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):  # die with the OS parent, even on its SIGKILL
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the OS parent died before prctl
            os._exit(1)
    _watch_parent()


def _watch_parent():
    """Sends this worker SIGTERM once the process that started the pool is gone (the pipe
    multiprocessing keeps from it to this worker closes): a forked worker's OS parent is the
    server, not that process, so PR_SET_PDEATHSIG alone would not see it die."""
    parent = multiprocessing.parent_process()
    sentinel = getattr(parent, "sentinel", None)
    if sentinel is None:
        return

    def watch():
        from multiprocessing.connection import wait as wait_ready

        wait_ready([sentinel])
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


class _ParentState:
    """What a spawned worker inherits from this process and a forked one gets from the
    server instead: the environment, the umask, stdout and stderr (as they are when the
    pool starts). Pickled for the worker as it starts (``reduction.DupFd`` hands it the
    two descriptors through the server)."""

    def __init__(self):
        self.environ = dict(os.environ)
        self.umask = _umask()
        self.fds = {}

    def __reduce__(self):
        from multiprocessing import reduction

        open_fds = [fd for fd in (1, 2) if _is_open(fd)]
        fds = {fd: reduction.DupFd(fd) for fd in open_fds}
        return _ParentState._rebuild, (self.environ, self.umask, fds)

    @staticmethod
    def _rebuild(environ, umask, fds):
        state = _ParentState.__new__(_ParentState)
        state.environ, state.umask, state.fds = environ, umask, fds
        return state

    def apply(self):
        os.environ.clear()
        os.environ.update(self.environ)
        if self.umask is not None:
            os.umask(self.umask)
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        for target, wrapped in self.fds.items():
            fd = wrapped.detach()
            os.dup2(fd, target)
            os.close(fd)


def _umask():
    """This process's umask, read without changing it (os.umask would, for every thread
    meanwhile), or None where /proc does not say."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    return None


def _is_open(fd):
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True


def _call(fn, args):
    """Runs ``fn(*args)`` in a worker; SIGTERM inside ends the worker once cleanup ran."""
    global _in_task
    _in_task = True
    try:
        result = fn(*args)
    except BaseException:
        # pybind11 may have turned _Terminated into another exception: the flag tells.
        if _terminating:
            os._exit(128 + signal.SIGTERM)
        raise
    finally:
        _in_task = False
    if _terminating:
        os._exit(128 + signal.SIGTERM)
    return result


def _noop():
    return None


# --- parent side -------------------------------------------------------------------------


def start_methods():
    """The start methods a TaskPool may use here, the default first: forkserver where the
    platform has it, and spawn (never fork)."""
    available = multiprocessing.get_all_start_methods()
    return [m for m in ("forkserver", "spawn") if m in available]


class TaskPool:
    """``jobs`` worker processes (this process when ``jobs`` is 1) that run tasks with ``map``
    and stop on SIGINT/SIGTERM; a context manager (see the module docstring).
    ``start_method``: "forkserver" or "spawn" (default: the first of ``start_methods()``)."""

    def __init__(self, jobs: int = 1, start_method: str | None = None):
        if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
            raise ConfigError(
                f"jobs = {jobs!r} is not allowed: must be a whole number >= 1", path="jobs"
            )
        allowed = start_methods()
        if start_method is None:
            start_method = allowed[0]
        if start_method not in allowed:
            raise ConfigError(
                f"start_method = {start_method!r} is not allowed: must be one of "
                f"{', '.join(allowed)}",
                path="start_method",
            )
        self.jobs = jobs
        self.start_method = start_method
        self._executor = None
        self._workers = []  # the worker processes, kept to say how a lost one ended

    def __enter__(self):
        if self.jobs > 1:
            self._start()
        return self

    def __exit__(self, exc_type, exc, tb):
        self.shutdown(cancel=exc_type is not None)
        return False

    def _start(self):
        # The workers start with SIGINT and SIGTERM blocked (a spawned one inherits the mask
        # through exec, a forked one the server's, started under it), so a Ctrl-C in their
        # first moments, before _worker_init, cannot print a traceback; this process checks
        # for a signal between starts and while the workers start, and stops at once (ending
        # the ones started) when one came.
        context = multiprocessing.get_context(self.start_method)
        main = _main_thread()
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD) if main else None
        try:
            initargs = ()
            if self.start_method == "forkserver":
                _ensure_forkserver(context)
                initargs = (_ParentState(),)
            self._executor = ProcessPoolExecutor(
                max_workers=self.jobs,
                mp_context=context,
                initializer=_worker_init,
                initargs=initargs,
            )
            # Start every worker now, from this thread (each submit spawns one while none
            # is idle).
            started = []
            for _ in range(self.jobs):
                if main and _HELD & signal.sigpending():
                    break
                started.append(self._executor.submit(_noop))
            pending = set(started)
            while pending and not (main and _HELD & signal.sigpending()):
                done, pending = wait(pending, timeout=0.1)
                for f in done:
                    f.result()
            self._workers = list(getattr(self._executor, "_processes", {}).values())
            if main and _HELD & signal.sigpending():
                self.shutdown(cancel=True, grace=0.0)  # nothing ran yet: nothing to clean up
        except (BrokenProcessPool, EOFError, ConnectionError):  # EOF: the forkserver died
            lost = _lost_workers(list(getattr(self._executor, "_processes", {}).values()))
            self.shutdown(cancel=True, grace=0.0)
            raise RunStopped(
                f"a worker process {lost or 'died'} while {self.jobs} were starting; nothing "
                "ran: try again, or fewer --workers"
            ) from None
        except BaseException:  # a signal delivered to another thread lands anywhere here
            with _signals_ignored():
                self.shutdown(cancel=True, grace=0.0)
            raise
        finally:
            if old is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a held signal lands now

    def map(self, fn, tasks, on_result=None):
        """``[fn(*task) for task in tasks]``, run on the pool; see the module docstring."""
        tasks = [tuple(t) for t in tasks]
        results, finished = [None] * len(tasks), []
        caught = Caught()
        try:
            with interrupt_signals() as caught:
                if self._executor is None:
                    for i, task in enumerate(tasks):
                        hand_on([(i, fn(*task))], results, finished, on_result)
                else:
                    futures = {
                        self._executor.submit(_call, fn, task): i for i, task in enumerate(tasks)
                    }
                    pending = set(futures)
                    while pending:
                        # The futures' own locks are taken with SIGINT and SIGTERM held back:
                        # the handler raises, and raised inside concurrent.futures' lock
                        # taking it would leave a future's lock held, on which the executor's
                        # manager thread (joined at exit) then waits forever. A signal waits
                        # for the 0.2 s timeout at most, then raises here, between the waits.
                        with signals_held():
                            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                            ready, failed = take_results(sorted(done, key=futures.get), futures.get)
                        hand_on(ready, results, finished, on_result)
                        if failed is not None:
                            raise failed
        except BaseException as err:
            lost = _lost_workers(self._workers) if isinstance(err, BrokenProcessPool) else ""
            with _signals_ignored():
                self.shutdown(cancel=True)
            if isinstance(err, BrokenProcessPool) and not caught.signum:
                raise RunStopped(
                    f"a worker process {lost or 'died'} while running; "
                    + kept(finished, len(tasks))
                ) from None
            raise_stopped(caught, err, finished, len(tasks))
        return results

    def shutdown(self, cancel=False, grace=GRACE_S):
        """Ends the pool: with ``cancel``, queued tasks are dropped and running workers are
        ended (SIGTERM, then SIGKILL after ``grace`` s; at once when it is 0); else it waits
        for them."""
        executor, self._executor = self._executor, None
        if executor is None:
            return
        if not cancel:
            executor.shutdown(wait=True)
            return
        processes = list(getattr(executor, "_processes", {}).values())
        # What the executor forgets on shutdown, kept to end its manager thread afterwards.
        internals = (
            getattr(executor, "_result_queue", None),
            getattr(executor, "_executor_manager_thread", None),
        )
        executor.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            with contextlib.suppress(Exception):
                p.terminate() if grace > 0 else p.kill()
        deadline = time.monotonic() + grace
        for p in processes:
            p.join(max(0.0, deadline - time.monotonic()))
        for p in processes:
            if p.is_alive():
                with contextlib.suppress(Exception):
                    p.kill()
                p.join(1.0)
        _release_manager(*internals, processes)


def take_results(done, position, timeout=None):
    """([(position(future), its result)], the first exception or None) of the futures ``done``,
    in order, up to the first whose result raises: every result before a failure is kept
    (a caller reads them with signals held, and raises the exception after handing them on).
    ``timeout``: how long each result may take to arrive (a Dask result is fetched from its
    worker), else a TimeoutError."""
    ready = []
    for future in done:
        try:
            ready.append((position(future), future.result(timeout=timeout)))
        except BaseException as err:
            return ready, err
    return ready, None


def hand_on(ready, results, finished, on_result):
    """Puts each (index, result) of ``ready`` in ``results``, notes it ``finished`` and hands
    it to ``on_result`` (when given), in order."""
    for i, value in ready:
        results[i] = value
        finished.append(i)
        if on_result is not None:
            on_result(i, value)


def kept(finished, count, then="run the same command again to resume"):
    """What a stopped ``map``'s one line says of its tasks: how many of ``count`` finished,
    that their outputs are kept, and ``then``, how to resume."""
    return f"{len(finished)} of {count} tasks had finished (what they wrote is kept): {then}"


def raise_stopped(caught, err, finished, count):
    """Re-raises ``err`` (handled by a ``map``), as ``Interrupted`` with the indices of the
    ``count`` tasks that did and did not finish when a signal (``caught``) stopped the tasks."""
    if not caught.signum and not isinstance(err, Interrupted):
        raise err
    done = set(finished)
    raise Interrupted(
        caught.signum or err.signum, sorted(done), [i for i in range(count) if i not in done]
    ) from None


def _release_manager(result_queue, thread, processes):
    """Ends the executor's manager thread once every worker is gone. A worker ended while it
    was sending a result leaves part of a message in the result pipe, and the manager thread
    would wait for the rest forever (the interpreter joins it at exit: the job would never
    end). The parent holds the only other end of that pipe; closing it turns the wait into an
    EOF, which the thread takes as a broken pool, and it ends."""
    if any(p.is_alive() for p in processes):
        return
    writer = getattr(result_queue, "_writer", None)
    with contextlib.suppress(Exception):
        writer.close()
    if thread is not None:
        thread.join(1.0)


def _lost_workers(processes, wait_s=1.0):
    """How the pool's lost worker ended ("(pid N) was killed by SIGKILL"), as far as it is
    known within ``wait_s`` (a worker's pipe closes a moment before its exit status exists).

    When one worker dies, the executor ends the others with SIGTERM (they exit with 128 +
    SIGTERM, ``_worker_sigterm``): a worker that ended another way is the one lost, and is
    waited for while only SIGTERM-ended ones are known."""
    deadline = time.monotonic() + wait_s
    while True:
        how = []  # (ended by SIGTERM, what)
        for p in processes:
            code = _exit_code(p)
            if code is not None and code < 0:
                with contextlib.suppress(ValueError):
                    name = signal.Signals(-code).name
                    how.append((-code == signal.SIGTERM, f"(pid {p.pid}) was killed by {name}"))
            elif code not in (None, 0):
                ended = code == 128 + signal.SIGTERM
                how.append((ended, f"(pid {p.pid}) exited with status {code}"))
        if any(not ended for ended, _ in how) or time.monotonic() >= deadline:
            break
        time.sleep(0.05)
    how.sort(key=lambda item: item[0])  # stable: the lost one first
    return how[0][1] if how else ""


def _exit_code(p):
    """The exit code of the worker process ``p``, or None while it is not known. A worker forked
    by the forkserver has its status sent once, over a pipe that the executor's own thread
    reads when it joins the workers; a second reader at that moment reads the pipe's end and
    records 255 instead of the status (multiprocessing's popen_forkserver), so that status is
    only looked at, never read. Another worker is reaped here (a second waitpid reads nothing)."""
    popen = getattr(p, "_popen", None)
    if popen is not None and type(popen).__module__.endswith("popen_forkserver"):
        return popen.returncode
    with contextlib.suppress(Exception):
        p.is_alive()  # reaps a dead worker, so that its exit status is known
    return p.exitcode


def _ensure_forkserver(context):
    """Starts this process's forkserver, with ``PRELOAD``, if it is not running: with SIGINT
    and SIGTERM blocked in this thread (whichever it is), so that the server, and every
    worker it forks, starts with them blocked. (The preload is read only when a server
    starts; one already running keeps its own.)"""
    from multiprocessing import forkserver

    extra = [name for name in PRELOAD_IF_IMPORTED if name in sys.modules]
    context.set_forkserver_preload([*PRELOAD, *extra])
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _main_thread():
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def _signals_ignored():
    """SIGINT and SIGTERM ignored in the block: a second Ctrl-C cannot cut a shutdown that is
    already under way."""
    if not _main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
