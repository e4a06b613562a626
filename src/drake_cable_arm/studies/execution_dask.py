"""Running tasks on an existing Dask distributed cluster, with the interface of the local
process pool (``studies.execution``)::

    with DaskPool("tcp://HOST:PORT") as pool:        # or a distributed.Client / LocalCluster
        results = pool.map(fn, tasks, on_result=None)  # fn(*task) per task, in task order

Tasks are plain data (they are pickled to the cluster's workers, which have this package
installed); ``on_result(index, result)`` runs here as each finishes. On SIGINT/SIGTERM, or
when a task raises, the queued and running tasks are cancelled on the cluster and the
exception is raised here; the cluster itself (the user's) keeps running.
"""

import contextlib

from ..errors import ConfigError
from .execution import Caught, Interrupted, interrupt_signals


class DaskPool:
    """Tasks on the Dask cluster at ``address`` (a ``tcp://`` address, or a Client or
    cluster object, e.g. ``distributed.LocalCluster``)."""

    def __init__(self, address, timeout=10.0):
        self.address = address
        self.timeout = timeout
        self.client = None
        self._own = False

    def __enter__(self):
        from distributed import Client

        if isinstance(self.address, Client):
            self.client = self.address
        else:
            try:
                self.client = Client(self.address, timeout=self.timeout)
            except (OSError, TimeoutError, ValueError) as err:
                raise ConfigError(
                    f"--scheduler {self.address}: cannot connect to a Dask "
                    f"scheduler ({str(err).splitlines()[0]})"
                ) from None
            self._own = True
        return self

    def __exit__(self, exc_type, exc, tb):
        if self._own and self.client is not None:
            with contextlib.suppress(Exception):
                self.client.close()
        self.client = None
        return False

    @property
    def workers(self):
        """The cluster's worker thread count (its parallelism)."""
        info = self.client.scheduler_info()
        return sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()) or 1

    def map(self, fn, tasks, on_result=None):
        """``[fn(*task) for task in tasks]`` on the cluster, in task order. SIGINT/SIGTERM
        cancel every task on the cluster and raise ``Interrupted`` (as ``TaskPool.map``)."""
        from distributed import as_completed

        tasks = [tuple(t) for t in tasks]
        results, finished = [None] * len(tasks), []
        futures = [self.client.submit(fn, *task, pure=False) for task in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        caught = Caught()
        try:
            with interrupt_signals() as caught:
                for future in as_completed(futures):
                    i = index[future.key]
                    results[i] = future.result()
                    finished.append(i)
                    if on_result is not None:
                        on_result(i, results[i])
        except BaseException as err:
            with contextlib.suppress(Exception):
                self.client.cancel(futures, force=True)
            if not caught.signum and not isinstance(err, Interrupted):
                raise
            done = set(finished)
            raise Interrupted(
                caught.signum or err.signum,
                sorted(done),
                [i for i in range(len(tasks)) if i not in done],
            ) from None
        return results
