"""The local process pool (``studies.execution.TaskPool``) on tasks that hold until they are
ended (tests/held.py), not simulations: when a signal or a lost worker stops ``map``, which
tasks are under way is known, so what it reports is checked exactly.

The workers import ``held`` through this process's sys.path, which multiprocessing hands them
(pytest puts tests/ on it); a command's workers get it from PYTHONPATH (``holding_env``).
"""

import os
import signal
import subprocess
import sys
import textwrap
import threading

import pytest

from drake_cable_arm.errors import ConfigError, RunStopped
from drake_cable_arm.studies.execution import Interrupted, TaskPool, start_methods
from held import holders, holding_env, task
from waiting import Lines, running, wait_for


def four_tasks(folder):
    """Task 0 returns at once; 1 and 2 hold, one in each of two workers (a worker that holds
    takes nothing more); 3 is never started."""
    return [(str(folder), holds) for holds in (False, True, True, False)]


class OnceBothHold:
    """Calls ``act(pids)`` in a thread once task 0's result is in (``on_result``) and both
    workers hold; ``check()`` re-raises here what failed there."""

    def __init__(self, folder, act):
        self.first, self.pids, self.error = threading.Event(), [], None
        self._thread = threading.Thread(target=self._run, args=(folder, act), daemon=True)
        self._thread.start()

    def on_result(self, index, pid):
        self.first.set()

    def _run(self, folder, act):
        try:
            wait_for(self.first.is_set, "task 0's result")
            self.pids = wait_for(lambda: len(holders(folder)) == 2 and holders(folder), "2 holds")
            act(self.pids)
        except BaseException as err:  # noqa: BLE001 - re-raised by check()
            self.error = err

    def check(self):
        self._thread.join(60)
        if self.error is not None:
            raise self.error


@pytest.mark.parametrize("method", start_methods())
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_map_ends_the_workers_and_names_the_tasks(tmp_path, signum, method):
    helper = OnceBothHold(tmp_path, lambda pids: os.kill(os.getpid(), signum))
    with pytest.raises(Interrupted) as info:
        with TaskPool(2, method) as pool:
            pool.map(task, four_tasks(tmp_path), on_result=helper.on_result)
    helper.check()
    assert info.value.signum == signum and info.value.exit_code == 128 + signum
    assert (info.value.finished, info.value.unfinished) == ([0], [1, 2, 3])
    assert not [p for p in helper.pids if running(p)]  # ended and reaped by the pool


@pytest.mark.parametrize("method", start_methods())
def test_a_worker_killed_during_map_is_named_with_the_tasks_finished(tmp_path, method):
    helper = OnceBothHold(tmp_path, lambda pids: os.kill(pids[0], signal.SIGKILL))
    with pytest.raises(RunStopped) as info:
        with TaskPool(2, method) as pool:
            pool.map(task, four_tasks(tmp_path), on_result=helper.on_result)
    helper.check()
    killed, other = helper.pids
    assert (
        f"a worker process (pid {killed}) was killed by SIGKILL while running; 1 of 4 tasks "
        "had finished (what they wrote is kept): run the same command again to resume"
    ) == str(info.value)
    assert not running(other)  # the other worker, still holding, was ended with the pool


class Ended:
    """A dead worker as ``_lost_workers`` reads it: its exit code, known from the ``known``-th
    look on (a worker's pipe closes a moment before its exit status exists)."""

    def __init__(self, pid, code, known=1):
        self.pid, self._code, self._known, self._looks = pid, code, known, 0

    def is_alive(self):
        self._looks += 1
        return self._looks < self._known

    @property
    def exitcode(self):
        return self._code if self._looks >= self._known else None


def test_the_lost_worker_is_told_apart_from_those_the_pool_ended():
    """When a worker dies the executor ends the others with SIGTERM (they exit 143): the
    message names the lost one, even when its exit status is known last."""
    from drake_cable_arm.studies.execution import _lost_workers

    term = 128 + signal.SIGTERM
    assert _lost_workers([Ended(11, term), Ended(12, -9, known=4)]) == (
        "(pid 12) was killed by SIGKILL"
    )
    assert _lost_workers([Ended(11, -signal.SIGTERM), Ended(12, 1)]) == (
        "(pid 12) exited with status 1"
    )
    # Only SIGTERM-ended workers: one of them is named once the wait is over.
    assert _lost_workers([Ended(11, term)], wait_s=0.1) == f"(pid 11) exited with status {term}"
    assert _lost_workers([Ended(11, None)], wait_s=0.1) == ""


@pytest.mark.parametrize("method", start_methods())
def test_a_worker_sees_this_process_as_it_is_when_the_pool_starts(
    tmp_path, monkeypatch, capfd, method
):
    """Working directory, environment, umask and stderr are this process's at the pool's
    start, as for a spawned worker, also when the forkserver started earlier, elsewhere."""
    with TaskPool(2, method) as pool:  # the server runs from here on (if not already)
        pool.map(os.getpid, [()])
    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("HOME", raising=False)
    old_umask = os.umask(0o027)
    try:
        with TaskPool(2, method) as pool:
            cwd = pool.map(os.getcwd, [(), ()])
            cache = pool.map(os.getenv, [("DRAKE_CABLE_ARM_CACHE",), ("HOME",)])
            umask = pool.map(os.umask, [(0o022,)])  # answers the worker's umask before
            pool.map(os.write, [(2, f"said by a {method} worker\n".encode())])
    finally:
        os.umask(old_umask)
    assert cwd == [str(tmp_path / "here")] * 2
    assert cache == [str(tmp_path / "cache"), None]
    assert umask == [0o027]
    assert f"said by a {method} worker\n" in capfd.readouterr().err


def os_parent(pid):
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("method", start_methods())
def test_the_workers_end_when_the_process_that_started_them_is_killed(tmp_path, method):
    """SIGKILL to a study process: its workers end, and so does the forkserver they were
    forked from (their OS parent, which is not signalled), though each holds on regardless of
    its parent (``orphaned``)."""
    script = tmp_path / "study.py"
    script.write_text(
        textwrap.dedent(
            f"""\
            from drake_cable_arm.studies.execution import TaskPool
            from held import hold
            if __name__ == "__main__":
                with TaskPool(2, {method!r}) as pool:
                    pool.map(hold, [({str(tmp_path)!r}, True)] * 2)
            """
        )
    )
    study = subprocess.Popen(
        [sys.executable, str(script)],
        stderr=subprocess.PIPE,
        text=True,
        env=holding_env(tmp_path / "h"),
    )
    said = Lines(study.stderr)  # shared by the study's every process: read until all are gone
    workers = []
    try:
        workers = wait_for(lambda: len(holders(tmp_path)) == 2 and holders(tmp_path), "2 holds")
        parents = {os_parent(p) for p in workers}
        if method == "forkserver":
            assert len(parents) == 1 and study.pid not in parents
            server = parents.pop()
            assert os_parent(server) == study.pid
        else:
            assert parents == {study.pid}
            server = None
        study.kill()
        assert study.wait(timeout=60) == -signal.SIGKILL
        ended = [p for p in (*workers, server) if p is not None]
        wait_for(lambda: not [p for p in ended if running(p)], "the end of the workers")
        said.text()  # and of its resource tracker (it says what the killed study left)
    finally:
        for pid in workers:  # only when the test failed
            if running(pid):
                os.kill(pid, signal.SIGKILL)
        if study.poll() is None:
            study.kill()
            study.wait()
        study.stderr.close()


def test_a_start_method_other_than_forkserver_or_spawn_is_refused():
    with pytest.raises(ConfigError, match="start_method = 'fork' is not allowed: must be one of"):
        TaskPool(2, "fork")
