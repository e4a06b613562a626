"""Both bridge commands as a user runs them, over loopback multicast LCM (ttl=0, a port and a
channel pair of each test's own), with the faults of issue 19 done to them: a robot started
before its controller, a controller paused for 150 ms, a controller replaced 0.3 s after it
stopped, bad commands, no torque limit, a second driver and a second controller on the
channels, a status from the future, a restarted driver, and nodes killed with SIGKILL (their
streamed logs).

These tests guard against an arm that falls before its controller connects or while it is
replaced, a watchdog that does not engage and release, a restart that steps the torque or does
not track again, a torque beyond its limit or non-finite reaching the arm, a state out of bounds
that does not stop the robot, and a stray driver, controller or clock mixed into the loop.

Each process runs in its own process group and is killed in a ``finally``; every wait is
bounded. The machine is shared, so nothing is asserted on timing: the driver runs with
``--wait-ms`` (it waits for a late answer rather than apply an older one), which keeps one
sample of delay however loaded the machine is; the motion is then compared with the in-process
loop with one sample of delay, to the first sample (if any) where a datagram was late anyway.
The two real-time tests at the end are the exception, and the issue's claim: with both nodes
at ``--realtime`` (SCHED_FIFO granted, else skipped) and the driver in strict real time, the
loop tracks as the in-process one and ends on the reference after a robot-first start and a
pause (``make test`` runs this file alone, after the parallel suite).
"""

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drake_cable_arm.bridge.limits import DEFAULT_TAU_MAX, STEP_FRACTION
from drake_cable_arm.bridge.log_stream import load_log
from drake_cable_arm.bridge.messages import decode_status, encode_command, encode_status
from drake_cable_arm.bridge.transport import LcmBus
from drake_cable_arm.scenario import load_scenario

pytestmark = pytest.mark.slow
TRACKING_DEG = 0.3  # max |e| of the in-process loop after its first 0.2 s: 0.21 deg (joint 1)


class Process:
    """A ``drake-cable-arm`` subprocess in its own process group, its output collected by a
    thread so that the test can wait for a line."""

    def __init__(self, *args):
        self.popen = subprocess.Popen(
            [sys.executable, "-m", "drake_cable_arm", *map(str, args)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self.lines = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.popen.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, text, timeout=90):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for line in list(self.lines):
                if text in line:
                    return line
            if self.popen.poll() is not None:
                break
            time.sleep(0.02)
        raise AssertionError(f"no line with {text!r} in {timeout} s: {self.lines}")

    def signal(self, sig):
        self.popen.send_signal(sig)

    def finish(self, timeout=60):
        code = self.popen.wait(timeout=timeout)
        self._close()
        return code, "\n".join(self.lines)

    def kill(self):
        if self.popen.poll() is None:
            os.killpg(self.popen.pid, signal.SIGKILL)
            self.popen.wait()
        self._close()

    def _close(self):
        self._reader.join(timeout=5)  # at the end of the output: then its pipe can close
        if not self._reader.is_alive():
            self.popen.stdout.close()


class Bridge:
    """A port and a channel pair of one test's own, and the processes it started."""

    def __init__(self, tmp_path):
        tag = f"T{os.getpid()}_{random.randint(0, 10**9)}"
        self.url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
        self.channels = ["--status-channel", f"{tag}_STATUS", "--command-channel", f"{tag}_CMD"]
        self.status, self.command = f"{tag}_STATUS", f"{tag}_CMD"
        self.tmp, self.processes = tmp_path, []

    def start(self, kind, out, *extra):
        common = ["--scenario", "paper-simulation", "--lcm", self.url, *self.channels]
        args = ["controller", "--controller", "cnftsm_sta"] if kind == "controller" else [kind]
        p = Process(*args, *common, "--out", self.tmp / out, *extra)
        self.processes.append(p)
        return p

    def wait_for_time(self, t, timeout=120):
        """Blocks until a driver's status reports its run clock at t s or later (the driver
        may run slower than real time on a loaded machine)."""
        if not hasattr(self, "_bus"):
            self._bus = LcmBus(self.url)
            self._inbox = self._bus.subscribe(self.status)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self._bus.poll(0.01)
            if any(decode_status(d, 2).utime >= t * 1e6 for _, d in self._inbox.take()):
                return
        raise AssertionError(f"no status of t >= {t} s in {timeout} s")

    def kill_all(self):
        for p in self.processes:
            p.kill()

    def logs(self, out, name):
        arrays = dict(np.load(self.tmp / out / f"{name}.npz"))
        return arrays, json.loads((self.tmp / out / f"{name}.json").read_text())


def _in_process(duration):
    """The paper-simulation loop with cnftsm_sta and ``delay_samples = 1`` in one Simulator,
    its TDE on the commanded history as the bridge's controller has it."""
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
    return run_loop(loop, duration, sc.simulator)[0]


def _error_deg(logs, mask):
    return np.abs(np.rad2deg(logs["q_ref"] - logs["q"]))[mask].max(axis=0)


REJOIN_SPEED = 1.5  # rad/s: blend.DEFAULT_SPEED (the packaged URDF gives no velocity limit)


def _assert_rejoin_within_its_speed_limit(logs, start, out):
    """The arm's peak joint speed (backward differences of the true q at 1 kHz) from the sample
    a rejoin starts to its end (the controller says how long), under the rejoin's limit;
    returns the rejoin's duration, s."""
    assert f"rejoin within [{REJOIN_SPEED:g}, {REJOIN_SPEED:g}] rad/s" in out, out
    line = [x for x in out.splitlines() if "rejoining the reference over" in x][-1]
    T = float(line.split("rejoining the reference over ")[1].split()[0])
    end = start + round(T / 1e-3) + 1
    speed = np.abs(np.diff(logs["q"][start - 1 : end], axis=0)) / 1e-3
    assert speed.max() < REJOIN_SPEED, (speed.max(axis=0), T, line)
    print(f"rejoin over {T:.2f} s: peak joint speed {speed.max(axis=0).round(3)} rad/s")
    return T


def _rmse_deg(logs, mask):
    return np.sqrt(np.mean(np.rad2deg(logs["q_ref"] - logs["q"])[mask] ** 2, axis=0))


def _holds(logs):
    """(engage, release) sample indices of each watchdog hold."""
    w = logs["watchdog"].astype(bool)
    edges = np.flatnonzero(np.diff(w.astype(int)))
    starts = [i + 1 for i in edges if not w[i]]
    ends = [i + 1 for i in edges if w[i]]
    return list(zip(starts, ends + [len(w)] * (len(starts) - len(ends))))


def test_robot_first_then_a_paused_controller_then_a_replaced_one(tmp_path):
    """The driver waits 1 s (and a controller's start-up) brakes on; the controller then
    tracks as the in-process loop does, is stopped (SIGSTOP) for 150 ms (the watchdog holds
    the arm and releases it on its first fresh command, within a bounded step of the hold
    torque; the rejoin within its speed limit; tracking back 0.5 s after it, RMSE under 0.1
    deg), is stopped for good (SIGTERM) and another started 0.3 s later (the arm held
    meanwhile; the same, and the run's last second too)."""
    bridge = Bridge(tmp_path)
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", 60, "--wait-ms", 50)
        driver.wait_for("waiting for the first command")
        time.sleep(1.0)
        first = bridge.start("controller", "c1")
        first.wait_for("first status")
        bridge.wait_for_time(1.0)
        first.signal(signal.SIGSTOP)
        time.sleep(0.15)
        first.signal(signal.SIGCONT)
        bridge.wait_for_time(3.0)
        first.signal(signal.SIGTERM)
        code, out1 = first.finish()
        assert code == 0, out1
        time.sleep(0.3)
        second = bridge.start("controller", "c2")
        second.wait_for("first status")
        time.sleep(0.2)
        bridge.wait_for_time(float(second.wait_for("first status").split()[-2]) + 2.5)
        second.signal(signal.SIGINT)
        driver.signal(signal.SIGINT)
        code, out2 = second.finish()
        assert code == 0, out2
        code, out = driver.finish()
        assert code == 0, out
    finally:
        bridge.kill_all()
    logs, summary = bridge.logs("d", "hardware_sim")
    t, tau = logs["t"], logs["tau_m"]
    holds = _holds(logs)
    assert len(holds) >= 2, (holds, out)
    (pause, release), (stop, handover) = holds[0], holds[-1]

    # Until the pause: the in-process loop with one sample of delay, from the initial state
    # the arm was held in (no fall while it waited), to the first late datagram if any.
    age = logs["command_age"]
    irregular = np.flatnonzero(np.abs(age[:pause] - 1e-3) > 1e-9)
    clean = pause if irregular.size == 0 else int(irregular[0])
    assert clean >= 200, (clean, pause, out)
    local = _in_process(t[clean])
    assert_allclose(logs["q"][:clean], local["q"][1 : clean + 1], rtol=0, atol=1e-9)
    assert summary["waiting"] >= 900, summary  # 1 s and the controller's start-up

    # The pause: engaged, held where it was, released bumplessly, tracking again in 1 s.
    assert "watchdog engaged" in out and "watchdog released" in out
    drift = np.rad2deg(np.abs(logs["q"][pause:release] - logs["q"][pause])).max()
    assert drift < 1.0, drift  # degrees, the motor braked while the link moved on
    step = np.abs(tau[release] - tau[release - 1])
    assert np.all(np.abs(tau[release]) <= DEFAULT_TAU_MAX)
    assert np.all(step <= STEP_FRACTION * DEFAULT_TAU_MAX + 1e-9), step
    assert "re-initialised" in out1 and "bumpless restart" in out1
    rejoin = _assert_rejoin_within_its_speed_limit(logs, release, out1)
    back = (t > t[release] + rejoin + 0.5) & (t < min(t[release] + rejoin + 1.0, t[stop]))
    assert back.sum() >= 300, ([(t[a], t[min(b, len(t) - 1)]) for a, b in holds], out)
    assert np.all(_error_deg(logs, back) < TRACKING_DEG) and np.all(_rmse_deg(logs, back) < 0.1)

    # The replacement: held from the stop to the new controller's first command, then back.
    assert handover < len(t), out
    assert np.all(
        np.abs(tau[handover] - tau[handover - 1]) <= STEP_FRACTION * DEFAULT_TAU_MAX + 1e-9
    )
    rejoin = _assert_rejoin_within_its_speed_limit(logs, handover, out2)
    back = t > t[handover] + rejoin + 0.5
    assert back.sum() >= 300 and np.all(_error_deg(logs, back) < TRACKING_DEG)
    assert np.all(_rmse_deg(logs, t > t[-1] - 1.0) < 0.1)  # the run's last second
    assert np.all(np.abs(tau) <= DEFAULT_TAU_MAX) and np.all(np.isfinite(logs["q"]))
    print(
        f"pause: held {t[release] - t[pause]:.3f} s, drift {drift:.3f} deg, release step "
        f"{step.round(3)} N m; replaced: held {t[handover] - t[stop]:.3f} s; tracking after "
        f"1 s {_error_deg(logs, back).round(3)} deg"
    )


def _wait_for_log(out, name, ready, timeout=60):
    """Loads the (streamed) log ``name`` in ``out`` until ``ready(arrays, summary)``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            arrays, summary = load_log(out, name)
        except FileNotFoundError:
            arrays, summary = None, None
        if arrays is not None and ready(arrays, summary):
            return arrays, summary
        time.sleep(0.02)
    raise AssertionError(f"the log {name} in {out} was not ready in {timeout} s")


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
    bridge = Bridge(tmp_path)
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", 0.8, "--wait-ms", 50)
        driver.wait_for("waiting for the first command")
        script = ScriptedController(bridge, lambda s, k: s.tau_s + [bad.get(k, 0.0), 0.0])
        code, out = driver.finish(120)
        script.stop()
        assert code == 0, out
        unlimited = bridge.start(
            "hardware-sim", "u", "--torque-limit", "none", "--duration", 5, "--wait-ms", 50
        )
        unlimited.wait_for("waiting for the first command")
        script = ScriptedController(bridge, lambda s, k: np.array([1e6 if k > 100 else 0, 0]))
        code_u, out_u = unlimited.finish(120)
        script.stop()
    finally:
        bridge.kill_all()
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
            time.sleep(0.01)
        control.wait_for("status from the future refused")
        first.wait_for("second controller 777 on")
        for p in (second, rival):
            p.signal(signal.SIGINT)
            assert p.finish()[0] == 0
        time.sleep(0.5)
        first.signal(signal.SIGTERM)
        code, out1 = first.finish()
        assert code == 0, out1
        time.sleep(0.3)
        third = bridge.start("hardware-sim", "d3", "--duration", 1.5, "--wait-ms", 200)
        code, out3 = third.finish(120)
        assert code == 0, out3
        control.signal(signal.SIGINT)
        code, out_c = control.finish()
        assert code == 0, out_c
    finally:
        bridge.kill_all()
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
    assert np.all(_error_deg(logs1, steady) < TRACKING_DEG), _error_deg(logs1, steady)
    # The restarted driver: followed as a new run from its initial state, tracking.
    assert f"new driver run {s3['run']} on" in out_c
    local = _in_process(0.2)
    age = logs3["command_age"]
    irregular = np.flatnonzero(np.abs(age - 1e-3) > 1e-9)
    clean = 199 if irregular.size == 0 else min(199, int(irregular[0]))
    assert_allclose(logs3["q"][:clean], local["q"][1 : clean + 1], rtol=0, atol=1e-9)
    steady = logs3["t"] > 0.2
    assert np.all(_error_deg(logs3, steady) < TRACKING_DEG)
    print(
        f"second driver: {s2['statuses']} statuses all waiting, {s2['received']} commands; "
        f"controller refused {sc['drivers']['refused']} of its statuses; second controller "
        f"yielded {sc2['yielded']} times, sent {sc2['commands']}; foreign command refused "
        f"{s1['controllers']['intruders'].get('777')} times; future statuses refused "
        f"{sc['future']}; driver 1 max |e| after 0.2 s {_error_deg(logs1, logs1['t'] > 0.2)} "
        f"deg; restarted driver max |e| after 0.2 s {_error_deg(logs3, steady)} deg"
    )


# --- Real time, with nothing wrong (issue 27) ------------------------------------------------
# Both nodes at --realtime (every thread SCHED_FIFO, pinned: ``bridge.realtime``), the driver in
# strict real time (no --wait-ms): the bridged loop is then the in-process loop with one sample
# of delay except for the samples a datagram misses. Measured on this 2-core machine (load
# average 4-5 from other jobs): RMSE over 1-3 s [0.0052, 0.0008] deg against [0.0053, 0.0008] in
# process, 99.4 % of the samples on time. The bound is the issue's: 3x + 0.02 deg.
IDLE_FACTOR, IDLE_SLACK_DEG = 3.0, 0.02


def _end_real_time_pair(driver, control):
    """Waits for the driver's run to end (exit 0), then stops the controller (SIGINT, exit 0);
    returns both outputs. Skips the test where the system refused SCHED_FIFO (no
    CAP_SYS_NICE): the claim is about real-time nodes."""
    code, out = driver.finish(120)
    assert code == 0, out
    control.signal(signal.SIGINT)
    code, out_c = control.finish()
    assert code == 0, out_c
    for said in (out, out_c):
        line = next((x for x in said.splitlines() if x.startswith("realtime:")), "")
        if "scheduler SCHED_FIFO" not in line:
            pytest.skip(f"SCHED_FIFO not granted: {line or said[-300:]}")
    return out, out_c


def _window(logs, start, stop):
    t = logs["t"]
    return (t >= start - 1e-9) & (t <= stop + 1e-9)


def test_real_time_bridged_loop_tracks_as_the_in_process_loop(tmp_path):
    """The controller started first, then the driver in strict real time for 3 s of the
    simulation study, both --realtime: over 1-3 s each joint's RMSE is within 3x + 0.02 deg of
    the in-process loop's with one sample of delay, and every applied torque is finite and
    within the limit."""
    bridge = Bridge(tmp_path)
    try:
        control = bridge.start("controller", "c", "--realtime")
        control.wait_for("waiting for statuses")
        driver = bridge.start("hardware-sim", "d", "--duration", 3.0, "--realtime")
        out, out_c = _end_real_time_pair(driver, control)
    finally:
        bridge.kill_all()
    logs, summary = bridge.logs("d", "hardware_sim")
    local = _in_process(3.0)
    window = _window(logs, 1.0, 3.0)
    bridged, alone = _rmse_deg(logs, window), _rmse_deg(local, _window(local, 1.0, 3.0))
    on_time = np.mean(logs["command_age"] <= 1.001e-3)
    print(
        f"RMSE 1-3 s: bridged {bridged.round(4)} deg, in process {alone.round(4)} deg; "
        f"{100 * on_time:.1f} % of samples on time, {summary['samples_on_watchdog']} on the "
        "watchdog"
    )
    assert window.sum() >= 1990, window.sum()
    _, controller = bridge.logs("c", "controller")
    assert np.all(bridged <= IDLE_FACTOR * alone + IDLE_SLACK_DEG), (
        bridged,
        alone,
        controller["reinits"],
        out,
    )
    assert np.all(np.isfinite(logs["tau_m"])) and np.all(np.abs(logs["tau_m"]) <= DEFAULT_TAU_MAX)


def test_real_time_robot_first_and_a_paused_controller_end_on_the_reference(tmp_path):
    """Strict real time, both --realtime: the robot started 1 s before its controller (brakes
    on), the controller then stopped (SIGSTOP) for 150 ms at t = 1 s: the watchdog holds the
    arm, the controller re-initialises and rejoins within its speed limit, and over the run's
    last second (3-4 s) each joint's RMSE is under 0.1 deg."""
    bridge = Bridge(tmp_path)
    try:
        driver = bridge.start("hardware-sim", "d", "--duration", 4.0, "--realtime")
        driver.wait_for("waiting for the first command")
        time.sleep(1.0)
        control = bridge.start("controller", "c", "--realtime")
        control.wait_for("first status")
        bridge.wait_for_time(1.0)
        control.signal(signal.SIGSTOP)
        time.sleep(0.15)
        control.signal(signal.SIGCONT)
        out, out_c = _end_real_time_pair(driver, control)
    finally:
        bridge.kill_all()
    logs, summary = bridge.logs("d", "hardware_sim")
    assert summary["waiting"] >= 900, summary  # held 1 s and the controller's start-up
    holds = _holds(logs)
    assert holds and "watchdog engaged" in out and "watchdog released" in out, (holds, out)
    pause, release = holds[0]
    assert logs["t"][release] - logs["t"][pause] >= 0.1, (holds, out)
    assert "re-initialised" in out_c and "bumpless restart" in out_c, out_c
    _assert_rejoin_within_its_speed_limit(logs, release, out_c)
    last = _window(logs, 3.0, 4.0)
    rmse = _rmse_deg(logs, last)
    print(
        f"paused {logs['t'][release] - logs['t'][pause]:.3f} s from t = {logs['t'][pause]:.3f}"
        f" s; RMSE over the last second {rmse.round(4)} deg"
    )
    assert last.sum() >= 990 and np.all(rmse < 0.1), (rmse, holds, out, out_c)
    assert np.all(np.isfinite(logs["tau_m"])) and np.all(np.abs(logs["tau_m"]) <= DEFAULT_TAU_MAX)
