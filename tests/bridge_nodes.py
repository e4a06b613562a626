"""The bridge's two commands as a user runs them, for the end-to-end tests
(tests/test_bridge_e2e.py, in the parallel step, and tests/test_bridge_realtime.py, alone in
``make test``'s second step): each node the ``drake-cable-arm`` program (``python -m
drake_cable_arm``'s code: its signal handlers, its exit codes) in a process and a process group
of its own, on loopback multicast LCM (ttl=0) with a port and a channel pair of each test's
own; what the tests compare its logs with (the in-process loop with one sample of delay) and
the statistics they take of them.

A node's process is forked from a multiprocessing forkserver that has imported what a node
imports (PRELOAD), started by a test process's first node: a fresh interpreter took 3 s to
reach "waiting for the first command" on the loaded 2-core machine, a forked node 0.5 s, and
the e2e and real-time files start 15 nodes. What the start-up itself does (its imports, its
one-line errors) is tests/test_bridge.py's, through real subprocesses.

Every wait is for something the test observes (a line a node printed, a status on the bus, a
log on disk), bounded only against a hang; ``Bridge.phases`` records when each came, for a
test to print where its time went (nothing is asserted on it).

    bridge = Bridge(tmp_path)
    driver = bridge.start("hardware-sim", "d", "--duration", 4, "--wait-ms", 50)
    driver.wait_for("waiting for the first command")
    bridge.wait_for_waiting(200)   # 200 statuses of the arm held before any controller
"""

import contextlib
import json
import multiprocessing
import os
import random
import runpy
import signal
import sys
import time

import numpy as np

from drake_cable_arm.bridge.messages import WAITING, decode_status
from drake_cable_arm.bridge.transport import LcmBus
from drake_cable_arm.scenario import load_scenario
from waiting import Lines

TRACKING_DEG = 0.3  # max |e| of the in-process loop after its first 0.2 s: 0.21 deg (joint 1)
REJOIN_SPEED = 1.5  # rad/s: blend.DEFAULT_SPEED (the packaged URDF gives no velocity limit)
HANG_S = 120  # a bound on a hang of a node on a loaded machine, never a time something takes
PERIOD = 1e-3  # paper-simulation's sample period, s


# What a node imports, imported once in the forkserver its processes are forked from.
PRELOAD = (
    "drake_cable_arm.cli",
    "drake_cable_arm.cli.controller",
    "drake_cable_arm.cli.hardware_sim",
    "drake_cable_arm.bridge.controller_node",
    "drake_cable_arm.bridge.hardware_sim",
    "drake_cable_arm.bridge.log_stream",
    "drake_cable_arm.bridge.realtime",
    "drake_cable_arm.loop.closed_loop",
    "drake_cable_arm.scenario",
)
_server = {}


def _forkserver():
    """The multiprocessing forkserver context of this test process, its server preloaded
    with PRELOAD (started by the first node: its import is paid once, not by each node)."""
    if "context" not in _server:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(PRELOAD))
        _server["context"] = context
    return _server["context"]


def _program(args, writer):
    """In a node's process: a session of its own, stdout and stderr to ``writer`` (a pipe
    end), then the program as ``python -m drake_cable_arm args`` runs it (its signal handlers,
    its exit code)."""
    os.setsid()
    for fd in (1, 2):
        os.dup2(writer.fileno(), fd)
    writer.close()
    sys.argv = ["drake-cable-arm", *args]
    runpy.run_module("drake_cable_arm", run_name="__main__", alter_sys=True)


class Process:
    """A ``drake-cable-arm`` program in a process of its own and its own process group,
    forked from a server that has imported what it imports (PRELOAD): ``python -m
    drake_cable_arm`` but for the interpreter's start-up. Its output is read by a thread
    (``waiting.Lines``) so that the test can wait for a line."""

    def __init__(self, *args):
        reader, writer = multiprocessing.Pipe(duplex=False)
        self.process = _forkserver().Process(target=_program, args=(list(map(str, args)), writer))
        self.process.start()
        writer.close()
        self.pid = self.process.pid
        self._stream = os.fdopen(os.dup(reader.fileno()), "r")
        reader.close()
        self.output = Lines(self._stream)

    def wait_for(self, text, timeout=HANG_S):
        """The first line that holds ``text`` (AssertionError with the output if the node ends
        first or nothing comes in ``timeout`` s)."""
        return self.output.wait_for(lambda line: text in line, repr(text), timeout)

    def signal(self, sig):
        os.kill(self.pid, sig)

    def finish(self, timeout=HANG_S):
        """(exit code, everything the node printed) once it ends by itself or on a signal."""
        self.process.join(timeout)
        assert self.process.exitcode is not None, f"node {self.pid} still runs after {timeout} s"
        return self.process.exitcode, self._close().rstrip("\n")

    def kill(self):
        if self.process.exitcode is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.pid, signal.SIGKILL)
            self.process.join()
        self._close()

    def _close(self):
        """Everything the node printed, once the reader is at the pipe's end; the pipe closed."""
        said = self.output.text(timeout=5)
        self._stream.close()
        return said


class Bridge:
    """A port and a channel pair of one test's own, the processes started on them, and a bus
    of the test's own on them to see the driver's statuses."""

    def __init__(self, tmp_path):
        tag = f"T{os.getpid()}_{random.randint(0, 10**9)}"
        self.url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
        self.status, self.command = f"{tag}_STATUS", f"{tag}_CMD"
        self.channels = ["--status-channel", self.status, "--command-channel", self.command]
        self.tmp, self.processes = tmp_path, []
        self.phases = [("begin", time.monotonic())]
        self._bus = None

    def start(self, kind, out, *extra):
        common = ["--scenario", "paper-simulation", "--lcm", self.url, *self.channels]
        args = ["controller", "--controller", "cnftsm_sta"] if kind == "controller" else [kind]
        p = Process(*args, *common, "--out", self.tmp / out, *extra)
        self.processes.append(p)
        self.mark(f"start {out}")
        return p

    def mark(self, what):
        """Notes that ``what`` happened now (``phases``)."""
        self.phases.append((what, time.monotonic()))

    def timeline(self):
        """'what +s' for each phase, the seconds since the one before."""
        return ", ".join(
            f"{what} +{t - before:.2f} s"
            for (_, before), (what, t) in zip(self.phases, self.phases[1:])
        )

    def _statuses(self, timeout):
        """The driver's statuses as they come on the test's bus, for at most ``timeout`` s."""
        if self._bus is None:
            self._bus = LcmBus(self.url)
            self._inbox = self._bus.subscribe(self.status)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self._bus.poll(0.01)
            yield from (decode_status(d, 2) for _, d in self._inbox.take())

    def wait_for_time(self, t, timeout=HANG_S, run=None):
        """Blocks until a driver's status (of the driver run ``run``, if given) reports its run
        clock at t s or later (the driver may run slower than real time on a loaded
        machine)."""
        statuses = self._statuses(timeout)
        if any(s.utime >= t * 1e6 and run in (None, s.run) for s in statuses):
            self.mark(f"t = {t:.2f} s")
            return
        raise AssertionError(f"no status of t >= {t} s in {timeout} s")

    def wait_for_waiting(self, count, timeout=HANG_S):
        """Blocks until the test has seen ``count`` statuses of a driver waiting for its first
        command (brakes on): the arm has been held that many samples at least."""
        seen = 0
        for s in self._statuses(timeout):
            seen += s.state == WAITING
            if seen >= count:
                self.mark(f"{count} waiting statuses")
                return
        raise AssertionError(f"{seen} waiting statuses in {timeout} s, not {count}")

    def kill_all(self):
        for p in self.processes:
            p.kill()

    def logs(self, out, name):
        arrays = dict(np.load(self.tmp / out / f"{name}.npz"))
        return arrays, json.loads((self.tmp / out / f"{name}.json").read_text())


_loop = {}  # the longest in-process run made so far in this process


def in_process(duration):
    """The paper-simulation loop with cnftsm_sta and ``delay_samples = 1`` in one Simulator, its
    TDE on the commanded history as the bridge's controller has it: its logs over [0,
    duration]. Runs are made once per process and cut: the first samples of a longer run are
    those of a shorter one (equal to the bit, measured: 1.2 s against 3 s)."""
    n = round(duration / PERIOD) + 1
    if "logs" not in _loop or _loop["logs"]["t"].size < n:
        from drake_cable_arm.loop.closed_loop import BuildClosedLoop
        from drake_cable_arm.loop.simulate import run_loop
        from drake_cable_arm.scenario.sources import disturbance_factory, reference_factory

        sc = load_scenario("paper-simulation")
        loop = BuildClosedLoop(
            "cnftsm_sta",
            "paper-simulation",
            reference=reference_factory(sc.reference),
            plant_config=sc.plant,
            disturbance=disturbance_factory(sc.disturbance),
            sensor=sc.sensor,
            period=sc.period,
            delay_samples=1,
            applied_torque_feedback=False,
        )
        _loop["logs"] = run_loop(loop, (n - 1) * PERIOD, sc.simulator)[0]
    return {name: values[:n] for name, values in _loop["logs"].items()}


def error_deg(logs, mask):
    """Each joint's max |q_ref - q| over ``mask``, deg."""
    return np.abs(np.rad2deg(logs["q_ref"] - logs["q"]))[mask].max(axis=0)


def rmse_deg(logs, mask):
    """Each joint's RMSE of q_ref - q over ``mask``, deg."""
    return np.sqrt(np.mean(np.rad2deg(logs["q_ref"] - logs["q"])[mask] ** 2, axis=0))


def window(logs, start, stop):
    """The samples of [start, stop] s."""
    t = logs["t"]
    return (t >= start - 1e-9) & (t <= stop + 1e-9)


def holds(logs):
    """(engage, release) sample indices of each watchdog hold."""
    w = logs["watchdog"].astype(bool)
    edges = np.flatnonzero(np.diff(w.astype(int)))
    starts = [i + 1 for i in edges if not w[i]]
    ends = [i + 1 for i in edges if w[i]]
    return list(zip(starts, ends + [len(w)] * (len(starts) - len(ends))))


def hold_from(logs, start):
    """(engage, release) sample indices of the first watchdog hold that begins at ``start`` s
    or later (one before it, a late datagram's, is passed over); (None, None) if none."""
    t = logs["t"]
    return next(((a, b) for a, b in holds(logs) if t[a] >= start - 1e-9), (None, None))


def rejoin_of(out, after=-np.inf):
    """(t, T) of the controller's first re-initialisation at t >= ``after`` s in its output
    ``out`` (a line or all of them): the run's time it re-initialised at and the rejoin's
    duration, s; None when there is none."""
    for line in out.splitlines():
        if "rejoining the reference over" in line:
            t = float(line.split("re-initialised at t = ")[1].split()[0])
            if t >= after:
                return t, float(line.split("rejoining the reference over ")[1].split()[0])
    return None


def wait_for_rejoin(node, after):
    """(t, T) of ``rejoin_of`` once ``node`` (a controller Process) prints a re-initialisation
    at t >= ``after`` s (one before it, a late datagram's, is passed over)."""
    line = node.output.wait_for(
        lambda x: rejoin_of(x, after) is not None, f"a rejoin from t = {after} s"
    )
    return rejoin_of(line, after)


def assert_rejoin_within_its_speed_limit(logs, start, out):
    """The arm's peak joint speed (backward differences of the true q at 1 kHz) from the sample
    a rejoin starts to its end (the controller says how long), under the rejoin's limit;
    returns the rejoin's duration, s."""
    assert f"rejoin within [{REJOIN_SPEED:g}, {REJOIN_SPEED:g}] rad/s" in out, out
    T = rejoin_of(out, logs["t"][start] - 0.05)[1]  # the re-initialisation of this release
    end = start + round(T / PERIOD) + 1
    speed = np.abs(np.diff(logs["q"][start - 1 : end], axis=0)) / PERIOD
    assert speed.max() < REJOIN_SPEED, (speed.max(axis=0), T, out)
    print(f"rejoin over {T:.2f} s: peak joint speed {speed.max(axis=0).round(3)} rad/s")
    return T
