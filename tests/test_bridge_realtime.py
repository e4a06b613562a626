"""The bridge in real time, with nothing wrong and then a paused controller (issue 27): both
nodes at ``--realtime`` (every thread SCHED_FIFO, pinned: ``bridge.realtime``; the tests skip
where the system refuses it), the driver in strict real time (no ``--wait-ms``), each the
``drake-cable-arm`` program in a process of its own over loopback multicast LCM
(tests/bridge_nodes.py). These
are the suite's deadline tests: ``make test`` runs this file alone, after the parallel suite.

One run serves both tests (the nodes start once per module): the robot started first (its
brakes on for at least WAITED samples, the test has seen them), its controller then; over
TRACK (1-2 s) the bridged loop is the in-process loop with one sample of delay but for the
samples a datagram misses; at PAUSE_AT the controller is stopped (SIGSTOP) for PAUSE_S; the
driver is stopped (SIGINT) once the rejoin that follows has been over for SETTLE_S, so that
the run's last second starts after it.

These tests guard against a bridged loop that misses its deadlines (holds, re-initialisations,
stale torques: its RMSE over TRACK beyond 3x + 0.02 deg of the in-process loop's), and against
a robot-first start or a paused controller that does not end on the reference in real time.
"""

import signal
import time

import numpy as np
import pytest

from bridge_nodes import (
    Bridge,
    assert_rejoin_within_its_speed_limit,
    hold_from,
    holds,
    in_process,
    rmse_deg,
    wait_for_rejoin,
    window,
)
from drake_cable_arm.bridge.limits import DEFAULT_TAU_MAX

pytestmark = pytest.mark.slow

# Measured on this 2-core machine (load average 4-5 from other jobs), over 1-3 s of a run with
# the controller first: RMSE [0.0052, 0.0008] deg against [0.0053, 0.0008] in process, 99.4 %
# of the samples on time; over TRACK of this run (load 7-14): [0.0073, 0.0006-0.0011] deg
# against [0.0074, 0.0009], 99.2-99.9 % on time. The bound is the issue's: 3x + 0.02 deg.
IDLE_FACTOR, IDLE_SLACK_DEG = 3.0, 0.02
TRACK = (1.0, 2.0)  # s: after the start's transient, before the pause
PAUSE_AT, PAUSE_S = 2.0, 0.15  # the fault: the controller stopped at t = 2 s for 150 ms
WAITED = 200  # statuses of the arm held before its controller starts
SETTLE_S = 1.5  # s from the rejoin's end to the driver's stop: the last second starts 0.5 s in
LONGEST_S = 20.0  # the driver's --duration, a bound only: the test stops it


def _skip_unless_real_time(node):
    """Skips the module's tests at once where the system refused ``node`` SCHED_FIFO (no
    CAP_SYS_NICE; the line it prints before its log opens): the claim is about real-time
    nodes."""
    line = node.wait_for("realtime:")
    if "scheduler SCHED_FIFO" not in line:
        pytest.skip(f"SCHED_FIFO not granted: {line}")


def _stop(node):
    """Stops ``node`` (SIGINT: exit 0, its log saved); returns what it printed."""
    node.signal(signal.SIGINT)
    code, out = node.finish()
    assert code == 0, out
    return out


@pytest.fixture(scope="module")
def paused_run(tmp_path_factory):
    """(the driver's logs, its summary, its output, the controller's output, its summary) of
    the module's one run."""
    bridge = Bridge(tmp_path_factory.mktemp("realtime"))
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", LONGEST_S, "--realtime")
        _skip_unless_real_time(driver)
        driver.wait_for("waiting for the first command")
        bridge.wait_for_waiting(WAITED)
        control = bridge.start("controller", "c", "--realtime")
        _skip_unless_real_time(control)
        control.wait_for("first status")
        bridge.mark("controller's first status")
        bridge.wait_for_time(PAUSE_AT)
        control.signal(signal.SIGSTOP)
        time.sleep(PAUSE_S)  # the fault's length, not a race: at least this long (a hold over
        # 20 ms re-initialises), longer only lengthens the hold
        control.signal(signal.SIGCONT)
        at, rejoin = wait_for_rejoin(control, PAUSE_AT)
        bridge.wait_for_time(at + rejoin + SETTLE_S)
        out, out_c = _stop(driver), _stop(control)
        bridge.mark("both ended")
    finally:
        bridge.kill_all()
    print(f"real-time run: {bridge.timeline()}")
    logs, summary = bridge.logs("d", "hardware_sim")
    return logs, summary, out, out_c, bridge.logs("c", "controller")[1]


def test_real_time_bridged_loop_tracks_as_the_in_process_loop(paused_run):
    """Over TRACK each joint's RMSE is within 3x + 0.02 deg of the in-process loop's with one
    sample of delay, and every applied torque is finite and within the limit. TRACK is 1 s
    (it was 2 s, 1-3 s): the RMSE is a mean over the window, each missed sample weighs 1/N of
    it, so a loop that misses deadlines exceeds the bound with fewer misses than over 2 s;
    what the shorter window gives up is a rare miss that would have come in 2-3 s."""
    logs, summary, out, _, controller = paused_run
    assert TRACK[1] <= PAUSE_AT  # the window ends before the pause (any hold in it counts)
    track = window(logs, *TRACK)
    local = in_process(TRACK[1])
    bridged, alone = rmse_deg(logs, track), rmse_deg(local, window(local, *TRACK))
    on_time = np.mean(logs["command_age"][track] <= 1.001e-3)
    print(
        f"RMSE {TRACK[0]:g}-{TRACK[1]:g} s: bridged {bridged.round(4)} deg, in process "
        f"{alone.round(4)} deg; {100 * on_time:.1f} % of its samples on time, "
        f"{summary['samples_on_watchdog']} on the watchdog in the run"
    )
    assert track.sum() >= 990, track.sum()
    assert np.all(bridged <= IDLE_FACTOR * alone + IDLE_SLACK_DEG), (
        bridged,
        alone,
        controller["reinits"],
        out,
    )
    assert np.all(np.isfinite(logs["tau_m"])) and np.all(np.abs(logs["tau_m"]) <= DEFAULT_TAU_MAX)


def test_real_time_robot_first_and_a_paused_controller_end_on_the_reference(paused_run):
    """The robot held with its brakes on until its controller came; the pause: the watchdog
    holds the arm for 0.1 s at least, the controller re-initialises and rejoins within its
    speed limit, and over the run's last second (from 0.5 s after the rejoin) each joint's RMSE
    is under 0.1 deg."""
    logs, summary, out, out_c, _ = paused_run
    assert summary["waiting"] >= WAITED, summary  # held before its controller started
    runs = holds(logs)
    assert "watchdog engaged" in out and "watchdog released" in out, (runs, out)
    pause, release = hold_from(logs, PAUSE_AT)  # a late datagram's hold before it passed over
    assert pause is not None and release < len(logs["t"]), (runs, out)
    assert logs["t"][release] - logs["t"][pause] >= 0.1, (runs, out)
    assert "re-initialised" in out_c and "bumpless restart" in out_c, out_c
    rejoin = assert_rejoin_within_its_speed_limit(logs, release, out_c)
    last = window(logs, logs["t"][-1] - 1.0, logs["t"][-1])
    assert logs["t"][-1] - 1.0 >= logs["t"][release] + rejoin, (logs["t"][-1], rejoin, out_c)
    rmse = rmse_deg(logs, last)
    print(
        f"paused {logs['t'][release] - logs['t'][pause]:.3f} s from t = {logs['t'][pause]:.3f}"
        f" s; RMSE over the last second {rmse.round(4)} deg"
    )
    assert last.sum() >= 990 and np.all(rmse < 0.1), (rmse, runs, out, out_c)
    assert np.all(np.isfinite(logs["tau_m"])) and np.all(np.abs(logs["tau_m"]) <= DEFAULT_TAU_MAX)
