"""Work that holds until it is ended, for the tests that stop a pool or a command mid-run (a
signal, a killed worker): what they act on is then under way whatever the machine's speed,
and they wait for the file it writes instead of sleeping.

* ``hold(folder)`` writes ``folder/held-<pid>`` (atomically: it names the process that
  holds) and waits there until the process is ended; it gives up after ``HOLD_S`` (or when
  its parent is gone, unless ``orphaned=True``: a test of what ends an orphaned worker) so
  that a failed test leaves nothing running.
* ``task(folder, holds)`` is a pool task: it holds, or returns its worker's pid at once.
* ``HELD_REF`` names the controller plug-in tests/data/held_controller.py:HELD for a real
  command: with ``HOLD_ENV`` set to a folder in its environment (``holding_env``) the first
  law call of a run holds, in the worker that runs it; without it the run goes to its end,
  so that the same command run again completes the study.
* ``held_in_transit(folder)`` is a task whose result holds when it is pickled: a Dask worker
  pickles a result when it is fetched from it.
* ``holders(folder)``: the pids holding there, what a test waits for.

Standard library only (a process being spawned imports it in a moment). Tests import it as
``from held import ...`` (pytest puts tests/ on sys.path); the processes of a command find it
through PYTHONPATH (``holding_env``), and pool workers through the parent's sys.path, which
multiprocessing hands them (spawned or forked from the forkserver alike).
"""

import os
import time

HOLD_ENV = "DRAKE_CABLE_ARM_TEST_HOLD"
TESTS = os.path.dirname(os.path.abspath(__file__))
HELD_REF = os.path.join(TESTS, "data", "held_controller.py") + ":HELD"
HOLD_S = 120.0
PREFIX = "held-"


def hold(folder, orphaned=False):
    """Says that this process holds (``folder/held-<pid>``) and waits until it is ended (with
    ``orphaned``, also after its parent is gone)."""
    parent = None if orphaned else os.getppid()
    name, temporary = (os.path.join(folder, f"{p}{PREFIX}{os.getpid()}") for p in ("", "."))
    with open(temporary, "w") as f:
        f.write(str(os.getpid()))
    os.replace(temporary, name)
    deadline = time.monotonic() + HOLD_S
    while time.monotonic() < deadline and parent in (None, os.getppid()):
        time.sleep(0.05)  # nothing to wait for but the end of this process
    raise RuntimeError(f"held {HOLD_S:g} s (or orphaned) and never ended: the test failed")


def task(folder, holds):
    """A pool task: holds in ``folder`` when ``holds``, else returns this process's pid."""
    if holds:
        hold(folder)
    return os.getpid()


class HoldsWhenPickled:
    def __init__(self, folder):
        self.folder = folder

    def __reduce__(self):
        hold(self.folder)


def held_in_transit(folder):
    """A task that returns at once; its result holds in ``folder`` when it is pickled."""
    return HoldsWhenPickled(folder)


def holding_env(folder):
    """The environment of a command whose HELD runs hold in ``folder`` (made here), with
    tests/ on PYTHONPATH for what its processes import from here."""
    os.makedirs(folder, exist_ok=True)
    env = dict(os.environ, **{HOLD_ENV: str(folder)})
    env["PYTHONPATH"] = os.pathsep.join(p for p in (TESTS, env.get("PYTHONPATH")) if p)
    return env


def holders(folder):
    """The pids that hold in ``folder`` (written by ``hold``), sorted."""
    names = os.listdir(folder) if os.path.isdir(folder) else []
    return sorted(int(n[len(PREFIX) :]) for n in names if n.startswith(PREFIX))
