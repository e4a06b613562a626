"""The real-time LCM bridge: messages, watchdog, latency figures, the controller node against
the TdeController, and both commands closing the loop over loopback multicast.

These tests guard against a wire format that loses or reorders a field, a decoder that crashes
on (rather than refuses) a foreign or wrong-sized message, a watchdog that applies a stale
command or forgets to report, latency figures computed wrongly, a controller node whose
commands differ from the simulated controller's, a bridged loop that does not close or adds
more than one sample of delay, a controller that does not stop cleanly on SIGINT, and bad LCM
URLs that open a dead LCM instead of failing in one line.

The end-to-end test runs ``hardware-sim`` and ``controller`` as subprocesses in their own
process groups, on a multicast port of its own, killed in a ``finally``. The machine is shared,
so nothing is asserted on timing: the driver runs with ``--wait-ms`` (it waits for a late
answer instead of applying an older command), which keeps exactly one sample of delay however
loaded the machine is, and the arm's motion is then compared with the in-process run with one
sample of delay.
"""

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_command
from numpy.testing import assert_allclose
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from drake_cable_arm.bridge.controller_node import (
    DiagramControllerNode,
    DirectControllerNode,
)
from drake_cable_arm.bridge.hardware_sim import HardwareSim
from drake_cable_arm.bridge.latency import LatencyLog
from drake_cable_arm.bridge.messages import (
    COMMAND_CHANNEL,
    STATUS_CHANNEL,
    MessageError,
    check_lcm_url,
    decode_command,
    decode_status,
    encode_command,
    encode_status,
)
from drake_cable_arm.bridge.watchdog import Watchdog, WatchdogConfig
from drake_cable_arm.cli import main
from drake_cable_arm.controllers import make_controller
from drake_cable_arm.scenario import load_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_messages_round_trip_and_refuse_foreign_or_wrong_sized_data():
    data = encode_status(1234, [0.1, -0.2], [1.5, 2.5], [3.0, -4.0], [5.0, 6.0])
    s = decode_status(data, 2)
    assert s.utime == 1234 and s.t == pytest.approx(1.234e-3)
    for got, want in (
        (s.q, [0.1, -0.2]),
        (s.v, [1.5, 2.5]),
        (s.tau_applied, [3.0, -4.0]),
        (s.tau_s, [5.0, 6.0]),
    ):
        assert_allclose(got, want, rtol=0, atol=0)
    c = decode_command(encode_command(1234, [7.0, -8.0]), 2)
    assert c.utime == 1234
    assert_allclose(c.tau, [7.0, -8.0], rtol=0, atol=0)
    with pytest.raises(MessageError, match="num_joints = 2, expected 3"):
        decode_status(data, 3)
    with pytest.raises(MessageError, match="not a lcmt_iiwa_command"):
        decode_command(data, 2)  # a status on the command channel
    with pytest.raises(MessageError, match="not a lcmt_iiwa_status"):
        decode_status(b"\x00" * 7, 2)
    with pytest.raises(MessageError, match="num_torques = 3, expected 2"):
        decode_command(encode_command(0, [1.0, 2.0, 3.0]), 2)
    with pytest.raises(MessageError, match="joint_torque is not finite"):
        decode_command(encode_command(0, [1.0, float("nan")]), 2)
    lying = lcmt_iiwa_command()  # num_torques disagrees with data
    lying.num_torques, lying.joint_torque = 2, [1.0, 2.0]
    with pytest.raises(MessageError):
        decode_command(lying.encode()[:-8], 2)


def test_watchdog_applies_fresh_commands_and_the_safe_behaviour_beyond_the_timeout():
    class Cmd:
        def __init__(self, utime, tau):
            self.utime, self.tau = utime, np.array(tau)

    dog = Watchdog(
        WatchdogConfig(timeout=5e-3, behaviour="damping", damping=2.0), 1e-3, tau_max=[10.0, 1.0]
    )
    theta_dot = np.array([1.0, -3.0])
    tau, engaged = dog.torque(0.0, None, theta_dot)  # nothing yet: safe, no event
    assert engaged and dog.events == []
    assert_allclose(tau, [-2.0, 1.0])  # -2 theta_dot, clamped to 1 N m
    command = Cmd(1000, [20.0, 0.5])
    for t in (0.002, 0.006):  # ages 1 ms and 5 ms: fresh
        tau, engaged = dog.torque(t, command, theta_dot)
        assert not engaged
        assert_allclose(tau, [10.0, 0.5])  # clamped to tau_max
    tau, engaged = dog.torque(0.0061, command, theta_dot)  # 5.1 ms: engaged
    assert engaged and [e.kind for e in dog.events] == ["engaged"]
    assert dog.events[0].age == pytest.approx(5.1e-3)
    assert_allclose(tau, [-2.0, 1.0])
    tau, engaged = dog.torque(0.008, Cmd(7000, [1.0, 0.2]), theta_dot)
    assert not engaged and [e.kind for e in dog.events] == ["engaged", "released"]
    assert "engaged at t = 0.006 s: newest command 5.1 ms old" in dog.events[0].describe()
    zero = Watchdog(WatchdogConfig(timeout=5e-3), 1e-3)
    assert_allclose(zero.torque(1.0, command, theta_dot)[0], [0.0, 0.0], atol=0)
    with pytest.raises(ValueError, match="timeout"):
        WatchdogConfig(timeout=1e-4).validate(1e-3)
    with pytest.raises(ValueError, match="behaviour = 'brake' is unknown"):
        WatchdogConfig(behaviour="brake").validate(1e-3)


def test_latency_summary_figures():
    log = LatencyLog(1e-3)
    for k, lat in enumerate([100e-6, 200e-6, 300e-6, 1500e-6]):
        log.add(k * 1e-3, 10.0 + k * 2e-3, 10.0 + k * 2e-3 + lat)
    log.skipped = 1
    s = log.summary()
    assert s["commands"] == 4
    assert s["median_us"] == pytest.approx(250.0)
    assert s["p99_us"] == pytest.approx(300 + 0.97 * 1200)  # numpy's linear interpolation
    assert s["max_us"] == pytest.approx(1500.0)
    assert s["missed_deadlines"] == 2  # one over 1 ms, one skipped
    publish = np.array([10.0001, 10.0022, 10.0043, 10.0075])
    assert s["rate_hz"] == pytest.approx(3 / (publish[-1] - publish[0]))


def test_direct_node_answers_each_status_as_the_simulated_controller_does():
    """Statuses over in-process LCM (memq) against the TdeController's own periodic update in
    a Drake Simulator fed the same samples; malformed, wrong-sized and stale statuses are
    counted and ignored."""
    scenario = load_scenario("paper-simulation")
    lcm = DrakeLcm("memq://")
    node = DirectControllerNode(
        scenario, make_controller("cnftsm_sta", "paper-simulation", num_joints=2), lcm, 2
    )
    commands = []
    lcm.Subscribe(COMMAND_CHANNEL, lambda data: commands.append(decode_command(data, 2)))
    rng = np.random.default_rng(3)
    q = np.cumsum(rng.normal(0.0, 1e-3, (8, 2)), axis=0)
    v = rng.normal(0.0, 0.1, (8, 2))
    for k in range(8):
        lcm.Publish(STATUS_CHANNEL, encode_status(k * 1000, q[k], v[k], [0, 0], [0, 0]))
        if k == 3:
            lcm.Publish(STATUS_CHANNEL, b"junk")
            lcm.Publish(
                STATUS_CHANNEL, encode_status(k * 1000 + 1000, [0] * 3, [0] * 3, [0] * 3, [0] * 3)
            )
            lcm.Publish(STATUS_CHANNEL, encode_status(1000, q[1], v[1], [0, 0], [0, 0]))
        lcm.HandleSubscriptions(0)
    assert [c.utime for c in commands] == [k * 1000 for k in range(8)]
    assert node.record.latency.rejected == 2 and node.record.latency.stale == 1

    ctrl = make_controller("cnftsm_sta", "paper-simulation", num_joints=2)
    context = ctrl.CreateDefaultContext()
    simulator = Simulator(ctrl, context)
    simulator.Initialize()
    reference = node.reference
    for k in range(8):
        ctrl.GetInputPort("estimated_state").FixValue(context, np.concatenate([q[k], v[k]]))
        ref = reference(k * 1e-3)
        ctrl.GetInputPort("desired_state").FixValue(context, ref[:4])
        ctrl.GetInputPort("desired_acceleration").FixValue(context, ref[4:])
        simulator.AdvanceTo(k * 1e-3 + 1e-4)  # the update at t_k has happened
        assert_allclose(
            commands[k].tau, ctrl.GetOutputPort("control").Eval(context), rtol=1e-14, atol=1e-12
        )


@pytest.mark.xfail(
    reason="the diagram design starts its clock from the wall time since the status arrived, "
    "so under load it answers at 1 ms with that sample's reference (issue 19 replaces it)",
    strict=False,
)
def test_diagram_node_answers_the_status_it_sampled():
    """Design ``diagram`` over in-process LCM: one status queued, 20 ms of its realtime
    Simulator: exactly one command answers it (later samples find nothing new and are counted
    as repeats), equal to the direct node's answer to the same status."""
    scenario = load_scenario("paper-simulation")
    status = encode_status(0, [0.01, -0.02], [0.3, 0.1], [0.0, 0.0], [0.0, 0.0])
    answers = {}
    for design in ("direct", "diagram"):
        lcm = DrakeLcm("memq://")
        node = (DirectControllerNode if design == "direct" else DiagramControllerNode)(
            scenario, make_controller("cnftsm_sta", "paper-simulation", num_joints=2), lcm, 2
        )
        commands = []
        lcm.Subscribe(COMMAND_CHANNEL, lambda data, c=commands: c.append(decode_command(data, 2)))
        lcm.Publish(STATUS_CHANNEL, status)
        node.run(duration=0.02)
        lcm.HandleSubscriptions(0)
        answers[design] = commands
        assert node.record.latency.summary()["commands"] == 1
    assert answers["diagram"][0].utime == 0
    assert_allclose(answers["diagram"][0].tau, answers["direct"][0].tau, rtol=1e-14, atol=0)
    assert len(answers["diagram"]) >= 10 and node.record.latency.repeated >= 9


def test_driver_clamps_to_tau_max_reports_what_it_applied_and_quantises():
    """The driver on in-process LCM with the realistic experiment scenario (41.9 N m limit,
    0.045 deg encoders with noise): a 100 N m command is applied as 41.9 N m, each status
    reports the torque applied over the period before it, and q_meas is whole encoder counts."""
    scenario = load_scenario(str(EXAMPLES / "experiment-1-realistic.yaml"))
    lcm = DrakeLcm("memq://")
    sim = HardwareSim(scenario, lcm)
    statuses = []
    lcm.Subscribe(STATUS_CHANNEL, lambda data: statuses.append(decode_status(data, 2)))

    def answer():  # called at every sample: answers the newest status it has seen
        if statuses:
            lcm.Publish(COMMAND_CHANNEL, encode_command(statuses[-1].utime, [100.0, -100.0]))
        return False

    logs = sim.run(0.019, stop=answer)
    lcm.HandleSubscriptions(0)
    assert len(statuses) == 20 and sim.counters.received == 19  # the last after the run
    assert_allclose(logs["tau_m"][:2], 0.0, atol=0)  # no command yet
    assert_allclose(logs["tau_m"][2:], np.tile([41.9, -41.9], (18, 1)), rtol=0, atol=0)
    assert_allclose(logs["command_age"][2:], 2e-3, rtol=1e-9)  # answers come a sample late
    for k in range(1, 20):
        assert_allclose(statuses[k].tau_applied, logs["tau_m"][k - 1], rtol=0, atol=0)
    counts = np.array([s.q for s in statuses]) / np.radians(0.045)
    assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    assert not np.any(logs["watchdog"][2:])


@pytest.mark.parametrize(
    "url, says",
    [
        (
            "udpm://239.255.76.67:99999?ttl=0",
            "port '99999' is outside the allowed range [1, 65535]",
        ),
        ("udpm://239.255.76.67:0", "port '0' is outside"),
        ("udpm://10.1.2.3:7667", "is not an IPv4 multicast address"),
        ("tcp://239.255.76.67:7667", "is not allowed: give udpm://GROUP:PORT"),
        ("udpm://239.255.76.67:7667?ttl=300", "ttl = '300' is outside the allowed range [0, 255]"),
        ("udpm://239.255.76.67:7667?tll=0", "option 'tll' is unknown"),
    ],
)
def test_bad_lcm_urls_are_one_line_errors(url, says, tmp_path, capsys):
    with pytest.raises(ValueError, match="--lcm"):
        check_lcm_url(url)
    for command in (["hardware-sim"], ["controller", "--controller", "cnftsm_sta"]):
        out = tmp_path / "out"
        code = main(command + ["--scenario", "paper-simulation", "--lcm", url, "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2
        assert err.count("\n") == 1 and says in err and "--lcm" in err
        assert not out.exists()  # refused before anything ran


# ---------------------------------------------------------------------------------------------
# Both processes over loopback multicast.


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

    def wait_for(self, text, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if any(text in line for line in self.lines):
                return
            if self.popen.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"no line with {text!r} in {timeout} s: {self.lines}")

    def finish(self, timeout):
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


SENT = 5


def _in_process_run(duration):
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


def test_bridged_loop_closes_then_sigint_stops_the_controller_and_the_watchdog_engages(tmp_path):
    """The loop over LCM tracks as the in-process run does; malformed and wrong-sized messages
    sent to each side are counted and ignored; SIGINT stops the controller cleanly
    (exit 0, log saved) and the driver's watchdog engages 5 ms later, says so, and holds zero
    torque to the end."""
    url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
    duration = 3.0
    controller = driver = None
    try:
        controller = Process(
            "controller",
            "--controller",
            "cnftsm_sta",
            "--scenario",
            "paper-simulation",
            "--lcm",
            url,
            "--out",
            tmp_path / "c",
        )
        controller.wait_for("waiting for statuses", 60)
        lcm = DrakeLcm(url)
        for _ in range(SENT):  # UDP on a loaded machine may drop one: send several
            lcm.Publish(STATUS_CHANNEL, b"not a status")
            lcm.Publish(
                STATUS_CHANNEL, encode_status(0, [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3)
            )  # 3 joints, not 2
            time.sleep(0.02)
        driver = Process(
            "hardware-sim",
            "--scenario",
            "paper-simulation",
            "--lcm",
            url,
            "--duration",
            duration,
            "--wait-ms",
            1000,
            "--out",
            tmp_path / "d",
        )
        controller.wait_for("first status", 60)
        time.sleep(1.5)
        controller.popen.send_signal(signal.SIGINT)
        code, out = controller.finish(30)
        assert code == 0, out
        assert "stopped by SIGINT" in out and "latency status receipt -> command publish" in out
        for _ in range(SENT):  # while the watchdog holds: ignored, and it stays engaged
            lcm.Publish(COMMAND_CHANNEL, b"not a command")
            lcm.Publish(COMMAND_CHANNEL, encode_command(0, [1.0, 2.0, 3.0]))  # 3 torques
            time.sleep(0.02)
        code, sim_out = driver.finish(120)
        assert code == 0, sim_out
    finally:
        for p in (controller, driver):
            if p is not None:
                p.kill()

    ctrl_summary = json.loads((tmp_path / "c" / "controller.json").read_text())
    sim_summary = json.loads((tmp_path / "d" / "hardware_sim.json").read_text())
    assert 1 <= ctrl_summary["rejected"] <= 2 * SENT, ctrl_summary
    assert 1 <= sim_summary["rejected"] <= 2 * SENT, sim_out
    logs = dict(np.load(tmp_path / "d" / "hardware_sim.npz"))
    ctrl_logs = dict(np.load(tmp_path / "c" / "controller.npz"))

    # Until SIGINT every sample applied the answer to the previous status; the last answer
    # (to status j) was then held for 2, 3, 4, 5 ms and the watchdog engaged at 6 ms (j + 6).
    watchdog = logs["watchdog"].astype(bool)
    age = logs["command_age"]
    first_command = int(np.argmax(~watchdog))
    stop = first_command + int(np.argmax(watchdog[first_command:]))
    held = stop - 4
    assert first_command == 1, sim_out
    assert_allclose(age[held:stop], [2e-3, 3e-3, 4e-3, 5e-3], rtol=1e-9)
    # A UDP datagram lost on a loaded machine would hold one command a sample longer (the
    # driver then stops waiting): the comparison runs to the first such sample, if any.
    irregular = np.flatnonzero(np.abs(age[1:held] - 1e-3) > 1e-9)
    clean = held if irregular.size == 0 else 1 + int(irregular[0])
    assert clean >= 200, (clean, held, sim_out)
    # ... so the bridged loop is the in-process one with one sample of delay (tau_m,k applied
    # on [t_k+1, t_k+2)), to rounding.
    local = _in_process_run(logs["t"][clean])
    assert_allclose(logs["q"][:clean], local["q"][:clean], rtol=0, atol=1e-9)
    e_bridge = np.rad2deg(logs["q_ref"] - logs["q"])[:held]
    rms_b = np.sqrt(np.mean(e_bridge**2, axis=0))
    assert np.all(rms_b < [0.2, 0.01]), rms_b  # degrees, over the first second or so
    # The controller answered exactly the statuses the driver applied, with what it computed.
    assert_allclose(ctrl_logs["t"][: clean - 1], logs["t"][: clean - 1], rtol=0, atol=1e-12)
    assert_allclose(logs["tau_m"][1:clean], ctrl_logs["tau_m"][: clean - 1], rtol=0, atol=0)

    # After SIGINT: the watchdog engaged once, reported it, and held zero torque.
    assert f"watchdog engaged at t = {logs['t'][stop]:.3f} s" in sim_out
    assert sim_summary["watchdog_events"][-1].startswith("watchdog engaged")
    assert np.all(watchdog[stop:]) and np.all(logs["tau_m"][stop:] == 0.0)
    assert logs["t"][-1] == pytest.approx(duration)
