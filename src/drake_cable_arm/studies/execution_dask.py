"""Running tasks on an existing Dask distributed cluster, with the interface of the local
process pool (``studies.execution``)::

    with DaskPool("tcp://HOST:PORT") as pool:        # or a distributed.Client / LocalCluster
        results = pool.map(fn, tasks, on_result=None)  # fn(*task) per task, in task order

Dask is an optional extra, imported only here. Tasks are plain data pickled to the cluster's
workers; ``on_result(index, result)`` runs here as each finishes. Nothing waits for ever
(``timeout`` s: the handshake, the first worker, a cluster left without workers; a finished
task's result ``RESULT_WAIT_S`` per poll): see docs/campaigns.md ("Engines that never wait for
ever"). On SIGINT/SIGTERM, or when a task raises, the queued and running tasks are cancelled on
the cluster (the user's, which keeps running) and the exception is raised here.
"""

import contextlib
import re
import socket
import threading
import time
from dataclasses import dataclass

from ..errors import ConfigError, RunStopped
from ..files import signals_held
from .execution import Caught, hand_on, interrupt_signals, kept, raise_stopped, take_results

DEFAULT_TIMEOUT_S = 30.0
POLL_S = 0.2
DEFAULT_PORT = 8786  # Dask's, where an address gives none
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")  # Dask's protocols (inproc: in-process)
_ADDRESS = re.compile(
    r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)"
    r"(?::(?P<port>\d{1,5}))?"
)


def parse_address(address):
    """(scheme, host, port) of a Dask scheduler address ``[tcp://]HOST[:PORT]`` (or
    ``inproc://...``, a cluster in this process); ConfigError
    naming ``--scheduler`` for anything else (an http:// URL, spaces, a port beyond 65535)."""
    if isinstance(address, str) and address.startswith("inproc://"):
        return "inproc", address[len("inproc://") :], 0  # a cluster in this process
    found = _ADDRESS.fullmatch(address) if isinstance(address, str) else None
    scheme = (found.group("scheme") or "tcp").lower() if found else ""
    port = int(found.group("port") or DEFAULT_PORT) if found else 0
    if found is None or scheme not in SCHEMES or not 0 < port < 65536:
        shown = " ".join(str(address).split())[:80]
        why = (
            f"{scheme}:// is not a Dask protocol (use {', '.join(s + '://' for s in SCHEMES[:4])})"
            if found is not None and scheme not in SCHEMES
            else "a port is a whole number in [1, 65535]"
            if found is not None
            else "give tcp://HOST:PORT (a host name or IP address and a port)"
        )
        raise ConfigError(
            f"--scheduler {shown!r} is not a Dask scheduler address: {why}", path="--scheduler"
        )
    return scheme, found.group("host").strip("[]"), port


RESULT_WAIT_S = 1.0  # how long a finished task's result may take to arrive, per poll


@dataclass(frozen=True)
class Scheduler:
    """A Dask scheduler's address and how long to wait for it (the handshake, its first
    worker, a worker after all were lost), s."""

    address: str
    timeout: float = DEFAULT_TIMEOUT_S

    def __post_init__(self):
        parse_address(self.address)  # refused here, before anything runs

    def __str__(self):
        return self.address

    def probe(self):
        """Refuses (ConfigError naming ``--scheduler``, within ``timeout`` s) an address where
        nothing accepts a connection, or (tcp://) where what accepts it sends no handshake, as
        a Dask scheduler does at once: before a study claims its folder and before a Dask
        Client exists (whose teardown after a failed connection would wait a minute)."""
        scheme, host, port = parse_address(self.address)
        if scheme in ("inproc", "ucx"):
            return
        try:
            with socket.create_connection((host, port), timeout=min(self.timeout, 10.0)) as conn:
                if scheme == "tcp":  # a scheduler sends its handshake first, unasked
                    conn.settimeout(self.timeout)
                    try:
                        greeting = conn.recv(1)
                    except TimeoutError:
                        greeting = None
                    if not greeting:
                        raise _silent(self.address, self.timeout, greeting is not None)
        except OSError as err:
            reason = err.strerror or type(err).__name__
            raise ConfigError(
                f"--scheduler {self.address}: cannot connect to a Dask scheduler ({reason}): "
                "check the address and that the scheduler runs",
                path="--scheduler",
            ) from None


def _silent(address, timeout, closed=False):
    """The refusal of an address where something accepts connections but no Dask scheduler
    answers within ``timeout`` s (``closed``: it closed the connection)."""
    how = (
        "accepted the connection and closed it"
        if closed
        else "accepts connections there but does not reply"
    )
    return ConfigError(
        f"--scheduler {address}: no Dask scheduler answered within {timeout:g} s (something "
        f"{how} as a scheduler): check the address and port",
        path="--scheduler",
    )


class DaskPool:
    """Tasks on the Dask cluster at ``address`` (a ``tcp://`` address, a ``Scheduler``, or a
    Client or cluster object, e.g. ``distributed.LocalCluster``)."""

    def __init__(self, address, timeout=None):
        if isinstance(address, Scheduler):
            timeout = address.timeout if timeout is None else timeout
            address = address.address
        self.address = address
        self.timeout = DEFAULT_TIMEOUT_S if timeout is None else float(timeout)
        self.client = None
        self._own = False

    def __enter__(self):
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError(
                "--scheduler needs Dask, an optional extra: pip install 'drake-cable-arm[cluster]' "
                "(or dask[distributed])",
                path="--scheduler",
            ) from None
        if isinstance(self.address, Client):
            self.client = self.address
        elif isinstance(self.address, str):
            Scheduler(self.address, self.timeout).probe()  # no Client for a dead address
            self.client = self._connect(Client)
            self._own = True  # closed on exit: left open, it would retry a lost scheduler
        else:
            self.client = self._connect(Client)
            self._own = True
        try:
            self._wait_for_workers()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _connect(self, Client):
        """A Client of ``address``, in a helper thread that this one waits on for at most
        ``timeout`` (+ 2 s): distributed's own ``timeout`` bounds the TCP connect, not a
        server that accepts and then says nothing."""
        done = {}

        def connect():
            try:
                done["client"] = Client(self.address, timeout=self.timeout, set_as_default=False)
            except BaseException as err:  # noqa: BLE001 - handed to the waiting thread
                done["error"] = err

        helper = threading.Thread(target=connect, name="dask-connect", daemon=True)
        helper.start()
        deadline = time.monotonic() + self.timeout + 2.0
        while helper.is_alive() and time.monotonic() < deadline:
            helper.join(0.2)  # short waits: a signal's handler runs promptly
        if helper.is_alive():
            raise _silent(self.address, self.timeout)
        if "error" in done:
            err = done["error"]
            if isinstance(err, (OSError, TimeoutError, ValueError, TypeError)):
                message = " ".join(str(err).split())[:160] or type(err).__name__
                raise ConfigError(
                    f"--scheduler {self.address}: cannot connect to a Dask scheduler ({message})",
                    path="--scheduler",
                ) from None
            raise err
        return done["client"]

    def _count(self):
        with contextlib.suppress(Exception):
            return len(self.client.scheduler_info().get("workers", {}))
        return 0

    def _wait_for_workers(self):
        deadline = time.monotonic() + self.timeout
        while self._count() == 0:
            if time.monotonic() >= deadline:
                raise ConfigError(
                    f"--scheduler {self.address}: no worker joined the scheduler within "
                    f"{self.timeout:g} s (0 arrived): start some (dask worker "
                    f"{self.address}) or raise --scheduler-timeout",
                    path="--scheduler",
                )
            time.sleep(0.2)

    def __exit__(self, exc_type, exc, tb):
        if self._own and self.client is not None:
            with contextlib.suppress(Exception):
                self.client.close(timeout=2)
        self.client = None
        return False

    @property
    def workers(self):
        """The cluster's worker thread count (its parallelism)."""
        info = self.client.scheduler_info()
        return sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()) or 1

    def map(self, fn, tasks, on_result=None):
        """``[fn(*task) for task in tasks]`` on the cluster, in task order. SIGINT/SIGTERM
        cancel every task on the cluster and raise ``Interrupted`` (as ``TaskPool.map``); a
        cluster left without workers for ``timeout`` s stops the run (``RunStopped``)."""

        try:
            from distributed.scheduler import KilledWorker
        except ImportError:  # pragma: no cover - older distributed
            from distributed import KilledWorker

        tasks = [tuple(t) for t in tasks]
        results, finished = [None] * len(tasks), []
        futures = [self.client.submit(fn, *task, pure=False) for task in tasks]
        index = {f.key: i for i, f in enumerate(futures)}

        def position(future):
            return index[future.key]

        pending = set(futures)
        caught = Caught()
        try:
            with interrupt_signals() as caught:
                alone_since = None
                while pending:
                    # The client's futures are read with signals held (a signal is handled
                    # between the polls, never inside the client's locks; execution.py).
                    with signals_held():
                        done = sorted((f for f in pending if f.done()), key=position)
                        pending -= set(done)
                        ready, failed = take_results(done, position, timeout=RESULT_WAIT_S)
                    if isinstance(failed, TimeoutError) and done[len(ready)].status != "error":
                        # Its result did not come: the worker that held it was lost while it
                        # was fetched (Dask computes it again) or it is slow; read it later.
                        pending |= set(done[len(ready) :])
                        failed = None
                    if not done:
                        time.sleep(POLL_S)
                    hand_on(ready, results, finished, on_result)
                    if isinstance(failed, KilledWorker):
                        raise RunStopped(
                            f"--scheduler {self.address}: a task killed every worker it "
                            f"ran on ({' '.join(str(failed).split())[:100]}); "
                            + kept(finished, len(tasks))
                        ) from None
                    if failed is not None:
                        raise failed
                    if done or not pending or self._count():  # not left without workers
                        alone_since = None
                    elif alone_since is None:
                        alone_since = time.monotonic()
                    elif time.monotonic() - alone_since > self.timeout:
                        raise RunStopped(
                            f"--scheduler {self.address}: every worker left and none joined "
                            f"within {self.timeout:g} s; "
                            + kept(
                                finished,
                                len(tasks),
                                "start workers and run the same command again to resume",
                            )
                        )
        except BaseException as err:
            with contextlib.suppress(Exception):
                self.client.cancel(futures, force=True)
            raise_stopped(caught, err, finished, len(tasks))
        return results
