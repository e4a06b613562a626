"""Both bridge commands as a user runs them (the program's code, forked from a preloaded
server: tests/bridge_nodes.py), over loopback multicast LCM (ttl=0, a port and a channel pair
of each test's own), with the faults of issue 19 done to them: a robot started before its
controller, a controller paused for 150 ms, a controller replaced once it stopped, bad
commands, no torque limit, a second driver and a second controller on the channels, a status
from the future, a restarted driver, and nodes killed with SIGKILL (their streamed logs).

These tests guard against an arm that falls before its controller connects or while it is
replaced, a watchdog that does not engage and release, a restart that steps the torque or does
not track again, a torque beyond its limit or non-finite reaching the arm, a state out of bounds
that does not stop the robot, and a stray driver, controller or clock mixed into the loop.

Each process runs in its own process group and is killed in a ``finally``; every wait is for
an event the test observes (a line, a status, a log), bounded only against a hang. Nothing is
asserted on timing, so these tests run in the parallel step: the driver runs with
``--wait-ms`` (it waits for a late answer rather than apply an older one), which keeps one
sample of delay however loaded the machine is; the motion is then compared with the in-process
loop with one sample of delay, to the first sample (if any) where a datagram was late anyway.
The real-time claim (strict real time, both nodes ``--realtime``) is
tests/test_bridge_realtime.py's, run alone.
"""

import signal
import threading
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bridge_nodes import (
    TRACKING_DEG,
    Bridge,
    assert_rejoin_within_its_speed_limit,
    error_deg,
    hold_from,
    holds,
    in_process,
    rmse_deg,
    wait_for_rejoin,
)
from drake_cable_arm.bridge.limits import DEFAULT_TAU_MAX, STEP_FRACTION
from drake_cable_arm.bridge.log_stream import load_log
from drake_cable_arm.bridge.messages import decode_status, encode_command, encode_status
from drake_cable_arm.bridge.transport import LcmBus
from waiting import wait_for

pytestmark = pytest.mark.slow
WAITED = 200  # statuses of the arm held (brakes on) before its controller starts
PAUSE_S = 0.15  # the controller stopped this long: a fault's length (over 20 ms re-initialises)


def test_robot_first_then_a_paused_controller_then_a_replaced_one(tmp_path):
    """The driver waits brakes on (WAITED statuses seen, and a controller's start-up); the
    controller then tracks as the in-process loop does, is stopped (SIGSTOP) for 150 ms (the
    watchdog holds the arm and releases it on its first fresh command, within a bounded step
    of the hold torque; the rejoin within its speed limit; tracking back 0.5 s after it, RMSE
    under 0.1 deg over 0.5 s), is stopped for good (SIGTERM) and another started (the arm held
    meanwhile; the same, and the run's last second, from 0.5 s after its rejoin, too)."""
    bridge = Bridge(tmp_path)
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", 60, "--wait-ms", 50)
        driver.wait_for("waiting for the first command")
        bridge.wait_for_waiting(WAITED)
        first = bridge.start("controller", "c1")
        first.wait_for("first status")
        bridge.wait_for_time(1.0)
        first.signal(signal.SIGSTOP)
        time.sleep(PAUSE_S)  # the fault's length, not a race: at least this long, longer only
        # lengthens the hold (held 45 ms of the driver's clock here: --wait-ms slows it)
        first.signal(signal.SIGCONT)
        at, rejoin = wait_for_rejoin(first, 1.0)
        stop_at = at + rejoin + 1.1  # 0.5 s of tracking back, from 0.5 s after the rejoin
        bridge.wait_for_time(stop_at)
        first.signal(signal.SIGTERM)
        code, out1 = first.finish()
        assert code == 0, out1
        second = bridge.start("controller", "c2")  # its start-up: the arm held meanwhile
        at, rejoin = wait_for_rejoin(second, 0.0)
        bridge.wait_for_time(at + rejoin + 1.5)  # the last second from 0.5 s after its rejoin
        driver.signal(signal.SIGINT)  # first: no hold at the end for a controller gone
        code, out = driver.finish()
        assert code == 0, out
        second.signal(signal.SIGINT)
        code, out2 = second.finish()
        assert code == 0, out2
    finally:
        bridge.kill_all()
    print(f"nodes: {bridge.timeline()}")
    logs, summary = bridge.logs("d", "hardware_sim")
    t, tau = logs["t"], logs["tau_m"]
    runs = holds(logs)  # those of the pause and the replacement found by when they began
    (pause, release), (stop, handover) = hold_from(logs, 1.0), hold_from(logs, stop_at)
    assert pause is not None and stop is not None and stop > release, (runs, out)

    # Until the pause: the in-process loop with one sample of delay, from the initial state
    # the arm was held in (no fall while it waited), to the first late datagram if any.
    age = logs["command_age"]
    irregular = np.flatnonzero(np.abs(age[:pause] - 1e-3) > 1e-9)
    clean = pause if irregular.size == 0 else int(irregular[0])
    assert clean >= 200, (clean, pause, out)
    local = in_process(t[clean])
    assert_allclose(logs["q"][:clean], local["q"][1 : clean + 1], rtol=0, atol=1e-9)
    assert summary["waiting"] >= WAITED, summary  # and the controller's start-up

    # The pause: engaged, held where it was, released bumplessly, tracking again in 1 s.
    assert "watchdog engaged" in out and "watchdog released" in out
    drift = np.rad2deg(np.abs(logs["q"][pause:release] - logs["q"][pause])).max()
    assert drift < 1.0, drift  # degrees, the motor braked while the link moved on
    step = np.abs(tau[release] - tau[release - 1])
    assert np.all(np.abs(tau[release]) <= DEFAULT_TAU_MAX)
    assert np.all(step <= STEP_FRACTION * DEFAULT_TAU_MAX + 1e-9), step
    assert "re-initialised" in out1 and "bumpless restart" in out1
    rejoin = assert_rejoin_within_its_speed_limit(logs, release, out1)
    back = (t > t[release] + rejoin + 0.5) & (t < min(t[release] + rejoin + 1.0, t[stop]))
    assert back.sum() >= 300, ([(t[a], t[min(b, len(t) - 1)]) for a, b in runs], out)
    assert np.all(error_deg(logs, back) < TRACKING_DEG) and np.all(rmse_deg(logs, back) < 0.1)

    # The replacement: held from the stop to the new controller's first command, then back.
    assert handover < len(t), out
    assert np.all(
        np.abs(tau[handover] - tau[handover - 1]) <= STEP_FRACTION * DEFAULT_TAU_MAX + 1e-9
    )
    rejoin = assert_rejoin_within_its_speed_limit(logs, handover, out2)
    back = t > t[handover] + rejoin + 0.5
    assert back.sum() >= 300 and np.all(error_deg(logs, back) < TRACKING_DEG)
    assert np.all(rmse_deg(logs, t > t[-1] - 1.0) < 0.1)  # the run's last second
    assert np.all(np.abs(tau) <= DEFAULT_TAU_MAX) and np.all(np.isfinite(logs["q"]))
    print(
        f"pause: held {t[release] - t[pause]:.3f} s, drift {drift:.3f} deg, release step "
        f"{step.round(3)} N m; replaced: held {t[handover] - t[stop]:.3f} s; tracking after "
        f"1 s {error_deg(logs, back).round(3)} deg"
    )


def _wait_for_log(out, name, ready):
    """The (streamed) log ``name`` in ``out`` (``load_log``) once ``ready(arrays, summary)``."""

    def loaded():
        try:
            arrays, summary = load_log(out, name)
        except FileNotFoundError:
            return None
        return (arrays, summary) if ready(arrays, summary) else None

    return wait_for(loaded, f"the log {name} in {out} ready")


def test_sigkilled_nodes_leave_readable_logs_marked_incomplete_with_the_handovers(tmp_path):
    """A controller killed with SIGKILL once its streamed log holds rows, then a second one
    that the driver follows, then the driver killed once its log records that hand-over: both
    logs load (``log_stream.load_log``), marked incomplete, with their rows up to the last
    flush; the driver's names both hand-overs with their wall-clock times."""
    bridge = Bridge(tmp_path)
    began = time.time()
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", 60, "--wait-ms", 50)
        driver.wait_for("streaming the log")
        first = bridge.start("controller", "c1")
        ids = [int(first.wait_for("controller cnftsm_sta ").split()[2])]
        first.wait_for("first status")
        _wait_for_log(tmp_path / "c1", "controller", lambda a, s: len(a.get("t", ())) >= 100)
        first.kill()  # SIGKILL: no handler runs, nothing is saved at the end
        logs, summary = load_log(tmp_path / "c1", "controller")
        assert summary["complete"] is False and summary["frames"] >= 2, summary
        assert logs["t"].size >= 100 and np.all(np.isfinite(logs["tau_m"]))
        assert logs["tau_m"].shape == (logs["t"].size, 2)
        assert summary["events"]["reinits"][0] == [0.0, "start", 0.0]
        assert summary["commands"] >= logs["t"].size - 100  # counters of about the last flush

        second = bridge.start("controller", "c2")
        ids.append(int(second.wait_for("controller cnftsm_sta ").split()[2]))
        driver.wait_for(f"new controller {ids[1]}")
        logs, summary = _wait_for_log(
            tmp_path / "d",
            "hardware_sim",
            lambda a, s: len(s["events"].get("handovers", [])) >= 2,
        )
        driver.kill()
    finally:
        bridge.kill_all()
    logs, summary = load_log(tmp_path / "d", "hardware_sim")
    assert summary["complete"] is False and summary["run"] > 0, summary
    assert logs["t"].size >= 100 and np.all(np.isfinite(logs["q"]))
    assert np.all(np.abs(logs["tau_m"]) <= DEFAULT_TAU_MAX)
    handovers = summary["events"]["handovers"]
    assert [(h["from"], h["to"]) for h in handovers] == [(None, ids[0]), (ids[0], ids[1])]
    walls = [h["wall_time"] for h in handovers]
    assert began < walls[0] < walls[1] < time.time()
    assert handovers[1]["silent_ms"] >= 100  # HANDOVER_SILENCE: the killed one went quiet


class ScriptedController:
    """The test itself answering the driver's statuses over LCM in a thread, with
    ``torque(status, k)``."""

    def __init__(self, bridge, torque):
        self.bus = LcmBus(bridge.url)
        self.inbox = self.bus.subscribe(bridge.status)
        self.channel, self.torque, self.k, self.done = bridge.command, torque, 0, False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.done:
            self.bus.poll(0.01)
            pending = [decode_status(d, 2) for _, d in self.inbox.take()]
            if pending:
                s = pending[-1]
                data = encode_command(s.utime, self.torque(s, self.k), s.run, 4242)
                self.bus.publish(self.channel, data)
                self.k += 1

    def stop(self):
        self.done = True
        self.thread.join(timeout=5)


def test_bad_commands_never_reach_the_arm_and_without_a_limit_the_robot_stops_safely(tmp_path):
    bad = {300: np.nan, 400: np.inf, 500: 1e6}
    bridge, other = Bridge(tmp_path), Bridge(tmp_path)  # the two drivers at once, apart
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", 0.8, "--wait-ms", 50)
        unlimited = other.start(
            "hardware-sim", "u", "--torque-limit", "none", "--duration", 5, "--wait-ms", 50
        )
        driver.wait_for("waiting for the first command")
        script = ScriptedController(bridge, lambda s, k: s.tau_s + [bad.get(k, 0.0), 0.0])
        unlimited.wait_for("waiting for the first command")
        push = ScriptedController(other, lambda s, k: np.array([1e6 if k > 100 else 0, 0]))
        code, out = driver.finish()
        code_u, out_u = unlimited.finish()
        script.stop()
        push.stop()
        assert code == 0, out
    finally:
        bridge.kill_all()
        other.kill_all()
    logs, summary = bridge.logs("d", "hardware_sim")
    assert "torque limit [41.9, 41.9] N m (the default: 1.27 N m motor rating x 33" in out
    assert summary["non_finite"] == 2 and summary["clamped_samples"] >= 1, summary
    assert out.count("command not finite: refused") == 2, out
    assert np.all(np.isfinite(logs["tau_m"])) and np.abs(logs["tau_m"]).max() <= DEFAULT_TAU_MAX
    assert np.abs(np.diff(logs["tau_m"], axis=0)).max() <= STEP_FRACTION * DEFAULT_TAU_MAX + 1e-9
    assert np.all(np.isfinite(logs["q"])) and np.all(np.isfinite(logs["theta"]))
    assert code_u == 3, out_u  # a safety stop, its log kept
    assert "torque limit none (asked for with --torque-limit none)" in out_u
    assert "safety stop at t = " in out_u and "the robot stopped" in out_u, out_u
    logs_u, summary_u = bridge.logs("u", "hardware_sim")
    assert summary_u["safety_stop"] and np.all(np.isfinite(logs_u["q"]))
    assert logs_u["t"][-1] < 1.0
    print(
        f"limited: non-finite refused {summary['non_finite']}, clamped samples "
        f"{summary['clamped_samples']}, max |tau| {np.abs(logs['tau_m']).max(axis=0)} N m, "
        f"max |q| {np.abs(logs['q']).max(axis=0)} rad; unlimited: exit {code_u}, "
        f"{[x for x in out_u.splitlines() if 'safety stop' in x]}"
    )


def test_second_driver_second_controller_future_clock_and_a_restarted_driver(tmp_path):
    bridge = Bridge(tmp_path)
    try:
        first = bridge.start("hardware-sim", "d1", "--duration", 60, "--wait-ms", 200)
        control = bridge.start("controller", "c")
        run1 = int(first.wait_for("waiting for the first command").split()[1].rstrip(":"))
        control.wait_for("first status")
        second = bridge.start("hardware-sim", "d2", "--duration", 60)
        rival = bridge.start("controller", "c2")
        second.wait_for("another driver (run ")
        rival.wait_for(": yielding")
        control.wait_for("second driver run ")
        first.wait_for("another driver (run ")
        bus = LcmBus(bridge.url)  # a status from the future in run 1, a foreign command
        for _ in range(3):
            bus.publish(bridge.status, encode_status(10**12, [0, 0], [0, 0], [0, 0], [0, 0], run1))
            bus.publish(bridge.command, encode_command(0, [30.0, 30.0], run1, 777))
            time.sleep(0.01)  # three datagrams apart, not a race: the lines awaited below decide
        control.wait_for("status from the future refused")
        first.wait_for("second controller 777 on")
        for p in (second, rival):
            p.signal(signal.SIGINT)
            assert p.finish()[0] == 0
        bridge.wait_for_time(1.0, run=run1)  # 0.8 s of its tracking after 0.2 s, at least
        first.signal(signal.SIGTERM)
        code, out1 = first.finish()
        assert code == 0, out1
        # Its start-up is silence enough (HANDOVER_SILENCE, 0.1 s); were it shorter, the
        # controller would refuse it until then, and the driver wait (--wait-ms) meanwhile.
        third = bridge.start("hardware-sim", "d3", "--duration", 1.5, "--wait-ms", 200)
        code, out3 = third.finish()
        assert code == 0, out3
        control.signal(signal.SIGINT)
        code, out_c = control.finish()
        assert code == 0, out_c
    finally:
        bridge.kill_all()
    print(f"nodes: {bridge.timeline()}")
    logs1, s1 = bridge.logs("d1", "hardware_sim")
    logs2, s2 = bridge.logs("d2", "hardware_sim")
    logs3, s3 = bridge.logs("d3", "hardware_sim")
    _, sc = bridge.logs("c", "controller")
    _, sc2 = bridge.logs("c2", "controller")
    # The second driver: refused by the controller, its arm held (never a command).
    assert s2["received"] == 0 and s2["statuses"] == s2["waiting"] > 0 and logs2["t"].size == 0
    assert sc["drivers"]["refused"] > 0 and str(s2["run"]) in sc["drivers"]["intruders"]
    # The second controller yielded; the foreign command was refused; neither reached arm 1.
    assert sc2["commands"] == 0 and sc2["yielded"] > 0
    assert s1["controllers"]["intruders"].get("777", 0) >= 1
    assert not np.any(np.isclose(logs1["tau_m"], 30.0))
    assert sc["future"] >= 1
    steady = logs1["t"] > 0.2
    assert steady.sum() >= 790, logs1["t"][-1]  # tracked 1 s at least
    assert np.all(error_deg(logs1, steady) < TRACKING_DEG), error_deg(logs1, steady)
    # The restarted driver: followed as a new run from its initial state, tracking.
    assert f"new driver run {s3['run']} on" in out_c
    local = in_process(0.2)
    age = logs3["command_age"]
    irregular = np.flatnonzero(np.abs(age - 1e-3) > 1e-9)
    clean = 199 if irregular.size == 0 else min(199, int(irregular[0]))
    assert_allclose(logs3["q"][:clean], local["q"][1 : clean + 1], rtol=0, atol=1e-9)
    steady = logs3["t"] > 0.2
    assert np.all(error_deg(logs3, steady) < TRACKING_DEG)
    print(
        f"second driver: {s2['statuses']} statuses all waiting, {s2['received']} commands; "
        f"controller refused {sc['drivers']['refused']} of its statuses; second controller "
        f"yielded {sc2['yielded']} times, sent {sc2['commands']}; foreign command refused "
        f"{s1['controllers']['intruders'].get('777')} times; future statuses refused "
        f"{sc['future']}; driver 1 max |e| after 0.2 s {error_deg(logs1, logs1['t'] > 0.2)} "
        f"deg; restarted driver max |e| after 0.2 s {error_deg(logs3, steady)} deg"
    )
