"""The bridge's parts, each against numbers computed here: the wire format and its header, the
watchdog's safe behaviours (the brake hold against the arm's gravity torque in closed form),
the limits, the bumpless blend, the latency figures, the controller node's answers against the
TdeController's own update, the realtime request, and the command line's bounds.

These tests guard against a wire format that loses or reorders a field or its run and
controller ids, a decoder that crashes on (rather than refuses) a foreign or wrong-sized
message, a watchdog that applies a stale or non-finite command or holds the arm with the wrong
torque, a limit that lets a non-finite or oversized torque through, a restart that steps the
torque, latency figures computed wrongly, a controller node whose commands differ from the
simulated controller's, and options (URL, --wait-ms, --duration, --torque-limit) accepted out
of range, a port held by another program or a missing multicast route, instead of refused in
one line before anything runs.
"""

import json
import math
import os
import random
import shutil
import socket
import subprocess
import sys

import numpy as np
import pytest
from drake import lcmt_iiwa_command
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator

from conftest import planar_2r
from drake_cable_arm.bridge.blend import ReferenceBlend, rejoin_limits, rejoin_time
from drake_cable_arm.bridge.controller_node import ControllerNode
from drake_cable_arm.bridge.latency import LatencyLog
from drake_cable_arm.bridge.limits import (
    DEFAULT_TAU_MAX,
    limit_command,
    parse_torque_limit,
    torque_limit,
)
from drake_cable_arm.bridge.log_stream import MAGIC, LogStream, load_log
from drake_cable_arm.bridge.messages import (
    COMMAND_CHANNEL,
    HELD,
    STATUS_CHANNEL,
    WAITING,
    Command,
    MessageError,
    check_lcm_url,
    decode_command,
    decode_status,
    encode_command,
    encode_status,
)
from drake_cable_arm.bridge.realtime import request_realtime
from drake_cable_arm.bridge.transport import LcmBus
from drake_cable_arm.bridge.watchdog import Watchdog, WatchdogConfig, hold_torque
from drake_cable_arm.cli import main
from drake_cable_arm.controllers import make_controller
from drake_cable_arm.scenario import load_scenario


def test_messages_round_trip_with_their_header_and_refuse_foreign_or_wrong_sized_data():
    data = encode_status(1234, [0.1, -0.2], [1.5, 2.5], [3.0, -4.0], [5.0, 6.0], 77, HELD)
    s = decode_status(data, 2)
    assert (s.utime, s.run, s.state) == (1234, 77, HELD) and s.t == pytest.approx(1.234e-3)
    for got, want in (
        (s.q, [0.1, -0.2]),
        (s.v, [1.5, 2.5]),
        (s.tau_applied, [3.0, -4.0]),
        (s.tau_s, [5.0, 6.0]),
    ):
        assert_allclose(got, want, rtol=0, atol=0)
    c = decode_command(encode_command(1234, [7.0, -8.0], 77, 2**31 - 1), 2)
    assert (c.utime, c.run, c.controller, c.finite) == (1234, 77, 2**31 - 1, True)
    assert_allclose(c.tau, [7.0, -8.0], rtol=0, atol=0)
    for bad in (float("nan"), float("inf"), -float("inf")):
        c = decode_command(encode_command(0, [1.0, bad], 77, 5), 2)
        assert not c.finite and np.all(np.isnan(c.tau))  # decoded to be counted, never applied
    with pytest.raises(MessageError, match="num_joints = 2, expected 3"):
        decode_status(data, 3)
    with pytest.raises(MessageError, match="not a lcmt_iiwa_command"):
        decode_command(data, 2)  # a status on the command channel
    with pytest.raises(MessageError, match="not a lcmt_iiwa_status"):
        decode_status(b"\x00" * 7, 2)
    with pytest.raises(MessageError, match="num_torques = 3, expected 2"):
        decode_command(encode_command(0, [1.0, 2.0, 3.0]), 2)
    with pytest.raises(MessageError, match="run id = 0.5 is not an id"):
        decode_command(encode_command(0, [1.0, 2.0], run=0.5), 2)
    with pytest.raises(MessageError, match="status state = 7 is unknown"):
        decode_status(encode_status(0, [0, 0], [0, 0], [0, 0], [0, 0], 1, 7), 2)
    plain = lcmt_iiwa_command()  # a command without the header (num_joints 0)
    plain.num_torques, plain.joint_torque = 2, [1.0, 2.0]
    with pytest.raises(MessageError, match="num_joints = 0, expected 2"):
        decode_command(plain.encode(), 2)
    with pytest.raises(MessageError):
        decode_command(plain.encode()[:-8], 2)
    with pytest.raises(ValueError, match="2 joints or more"):
        encode_status(0, [0.0], [0.0], [0.0], [0.0])


def test_the_brake_hold_carries_the_gravity_torque_and_servos_the_motor_to_where_it_stopped():
    """hold: tau = tau_s + J w^2 (theta_h - theta) - 2 J w theta_dot, theta_h the motor angle at
    engagement; at rest on the held angle that is the cable torque, which for an arm at rest is
    its gravity torque G(q) (model card, closed form)."""
    J = np.array([0.5, 0.2])
    q = np.array([0.3, -0.4])
    G = planar_2r(q, np.zeros(2))[2]
    w = 2 * math.pi * 10.0
    assert_allclose(hold_torque(q, q, np.zeros(2), G, J), G, rtol=1e-15)
    got = hold_torque(q, q + [0.01, -0.02], np.array([0.1, 0.3]), G, J)
    assert_allclose(got, G + J * w * w * np.array([-0.01, 0.02]) - 2 * J * w * [0.1, 0.3])

    dog = Watchdog(WatchdogConfig(timeout=5e-3), 1e-3, tau_max=[10.0, 1.0], inertia=J)
    command = Command(1000, np.array([20.0, 0.5]))
    theta, theta_dot, tau_s = np.array([0.3, -0.4]), np.array([0.0, 0.0]), np.array([8.0, 0.9])
    for t in (0.002, 0.006):  # ages 1 ms and 5 ms: fresh, clamped to tau_max
        tau, engaged = dog.torque(t, command, theta, theta_dot, tau_s)
        assert not engaged and dog.events == []
        assert_allclose(tau, [10.0, 0.5])
    tau, engaged = dog.torque(0.0061, command, theta, theta_dot, tau_s)  # 5.1 ms: engaged
    assert engaged and [e.kind for e in dog.events] == ["engaged"]
    assert_allclose(tau, [8.0, 0.9])  # held where it is: the cable torque, within the limit
    assert "engaged at t = 0.006 s: newest command 5.1 ms old" in dog.events[0].describe()
    stepped = Watchdog(WatchdogConfig(), 1e-3, [10.0, 1.0], J, step=[2.5, 0.25])
    stepped.previous = np.zeros(2)
    assert_allclose(stepped.torque(0.002, command, theta, theta_dot, tau_s)[0], [2.5, 0.25])
    assert_allclose(stepped.torque(0.003, command, theta, theta_dot, tau_s)[0], [5.0, 0.5])
    tau, _ = dog.torque(0.007, command, theta + [0.001, 0.0], theta_dot, tau_s)
    assert_allclose(tau, [8.0 - 0.5 * w * w * 1e-3, 0.9])  # servoed back to theta_h
    tau, engaged = dog.torque(0.008, Command(7000, np.array([1.0, 0.2])), theta, theta_dot, tau_s)
    assert not engaged and [e.kind for e in dog.events] == ["engaged", "released"]
    nan = Command(8000, np.full(2, np.nan), finite=False)
    tau, engaged = dog.torque(0.009, nan, theta, theta_dot, tau_s)  # fresh, but not finite
    assert engaged and "command not finite: refused" in dog.events[-1].describe()
    assert np.all(np.isfinite(tau))
    for behaviour, want in (("zero", [0.0, 0.0]), ("damping", [-2.0, 1.0])):
        other = Watchdog(WatchdogConfig(5e-3, behaviour, 2.0), 1e-3, [10.0, 1.0], J)
        assert_allclose(other.torque(1.0, command, theta, [1.0, -3.0], tau_s)[0], want, atol=0)
    with pytest.raises(ValueError, match="timeout"):
        WatchdogConfig(timeout=1e-4).validate(1e-3)
    with pytest.raises(ValueError, match="timeout = 2 is outside"):
        WatchdogConfig(timeout=2.0).validate(1e-3)
    with pytest.raises(ValueError, match="behaviour = 'brake' is unknown"):
        WatchdogConfig(behaviour="brake").validate(1e-3)


def test_limits_never_pass_a_non_finite_or_oversized_torque_nor_a_large_step():
    tau_max, step = np.array([10.0, 1.0]), np.array([2.5, 0.25])
    assert limit_command([np.nan, 0.0], None, tau_max, step) is None
    assert limit_command([np.inf, 0.0], np.zeros(2), tau_max, step) is None
    assert_allclose(limit_command([1e6, -1e6], None, tau_max, step), [10.0, -1.0])
    assert_allclose(limit_command([1e6, -1e6], np.array([1.0, 0.0]), tau_max, step), [3.5, -0.25])
    assert_allclose(limit_command([1.2, 0.1], np.array([1.0, 0.0]), tau_max, step), [1.2, 0.1])
    sc = load_scenario("paper-simulation")  # no plant.tau_max: the motor rating x 33
    limit, source = torque_limit(sc, 2)
    assert_allclose(limit, [DEFAULT_TAU_MAX] * 2) and DEFAULT_TAU_MAX == pytest.approx(
        1.27 * 33, 1e-3
    )
    assert "1.27 N m motor rating x 33" in source
    sc.plant.tau_max = [5.0, 3.0]
    assert_allclose(torque_limit(sc, 2)[0], [5.0, 3.0])
    assert_allclose(torque_limit(sc, 2, parse_torque_limit("7"))[0], [7.0, 7.0])
    assert torque_limit(sc, 2, parse_torque_limit("none"))[0] is None
    with pytest.raises(ValueError, match="'none' is not allowed here"):
        torque_limit(sc, 2, "none", allow_none=False)
    with pytest.raises(ValueError, match="has 3 values: give 1 or 2"):
        torque_limit(sc, 2, [1.0, 2.0, 3.0])
    for text, says in (("nan", "outside the allowed range"), ("-1", "outside"), ("x", "number")):
        with pytest.raises(ValueError, match=says):
            parse_torque_limit(text)


def _sinusoid(t, n=2):
    """[q_r; q_r_d; q_r_dd] of q_r = 0.5 sin(3 t + j) per joint j (peaks 1.5 rad/s, 4.5 rad/s^2)."""
    j = np.arange(n)
    return np.concatenate(
        [0.5 * np.sin(3 * t + j), 1.5 * np.cos(3 * t + j), -4.5 * np.sin(3 * t + j)]
    )


def test_the_rejoin_starts_on_the_held_arm_and_ends_on_the_reference_within_its_limits():
    """The rejoin reference against finite differences of itself, at its ends against the held
    arm and the reference, and sampled every 1 ms against its speed and acceleration limits
    for offsets up to 2 rad and a held arm still moving; its duration grows with the distance;
    a limit below the reference's own peak is refused, naming the option."""
    limits = rejoin_limits(_sinusoid, 10.0, 2, speed=[3.0, 2.5], accel=[12.0, 9.0])
    assert_allclose(limits.ref_speed, 1.5, rtol=1e-3)
    assert_allclose(limits.ref_span, 1.0, rtol=1e-3)
    rng = np.random.default_rng(5)
    times = []
    t0, v0, sign = rng.uniform(0, 5), rng.normal(0.0, 0.05, 2), rng.choice([-1, 1], 2)
    for scale in (0.01, 0.3, 1.0, 2.0):  # the same restart, ever farther from the reference
        q0 = _sinusoid(t0)[:2] + scale * sign
        T = rejoin_time(limits, t0, q0, v0)
        times.append(T)
        blend = ReferenceBlend(t0, q0, v0, T)
        assert_allclose(blend(t0, _sinusoid(t0)), np.r_[q0, v0, 0.0, 0.0], atol=1e-12)
        assert_allclose(blend(t0 + T, _sinusoid(t0 + T)), _sinusoid(t0 + T), atol=1e-12)
        tt = t0 + np.arange(0.0, T, 1e-3)
        r = np.array([blend(t, _sinusoid(t)) for t in tt])
        assert np.all(np.abs(r[:, 2:4]) <= limits.speed) and np.all(
            np.abs(r[:, 4:]) <= limits.accel
        )
        d = 1e-6
        t = t0 + 0.37 * T
        num = (blend(t + d, _sinusoid(t + d)) - blend(t - d, _sinusoid(t - d))) / (2 * d)
        assert_allclose(num[:4], blend(t, _sinusoid(t))[2:], rtol=1e-5, atol=1e-6)
    assert times == sorted(times) and times[0] < times[-1] / 2, times
    with pytest.raises(ValueError, match=r"--rejoin-speed = 1.2 is not allowed for joint 1"):
        rejoin_limits(_sinusoid, 10.0, 2, speed=[1.2, 3.0])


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


def _node(bus, controller="cnftsm_sta", gains="paper-simulation", tau_max=(41.9, 41.9)):
    scenario = load_scenario("paper-simulation")
    return ControllerNode(
        scenario, make_controller(controller, gains, 2), bus, 2, tau_max, listen=0
    )


def test_node_answers_each_status_as_the_simulated_controller_does():
    """Statuses over in-process LCM (memq), one per cycle, against the TdeController's own
    periodic update in a Drake Simulator fed the same samples (a torque limit too high to bind:
    the random samples ask for up to 190 N m); malformed, wrong-sized and stale statuses are
    counted and refused."""
    bus = LcmBus("memq://")
    node = _node(bus, tau_max=(1e4, 1e4))
    commands = bus.subscribe(COMMAND_CHANNEL)
    rng = np.random.default_rng(3)
    q = np.cumsum(rng.normal(0.0, 1e-3, (8, 2)), axis=0)
    v = rng.normal(0.0, 0.1, (8, 2))
    for k in range(8):
        state = WAITING if k == 0 else 0
        bus.publish(STATUS_CHANNEL, encode_status(k * 1000, q[k], v[k], [0, 0], [0, 0], 9, state))
        if k == 3:
            bus.publish(STATUS_CHANNEL, b"junk")
            bus.publish(STATUS_CHANNEL, encode_status(4000, [0] * 3, [0] * 3, [0] * 3, [0] * 3))
        node.cycle(0)
        if k == 3:
            bus.publish(STATUS_CHANNEL, encode_status(1000, q[1], v[1], [0, 0], [0, 0], 9))
            node.cycle(0)
    bus.poll()
    got = [decode_command(data, 2) for _, data in commands.take()]
    assert [c.utime for c in got] == [k * 1000 for k in range(8)]
    assert {(c.run, c.controller) for c in got} == {(9, node.id)}
    assert node.record.latency.rejected == 2 and node.record.latency.stale == 1

    ctrl = make_controller("cnftsm_sta", "paper-simulation", 2)
    context = ctrl.CreateDefaultContext()
    simulator = Simulator(ctrl, context)
    simulator.Initialize()
    for k in range(8):
        ctrl.GetInputPort("estimated_state").FixValue(context, np.concatenate([q[k], v[k]]))
        ref = node.reference(k * 1e-3)
        ctrl.GetInputPort("desired_state").FixValue(context, ref[:4])
        ctrl.GetInputPort("desired_acceleration").FixValue(context, ref[4:])
        simulator.AdvanceTo(k * 1e-3 + 1e-4)  # the update at t_k has happened
        assert_allclose(
            got[k].tau, ctrl.GetOutputPort("control").Eval(context), rtol=1e-14, atol=1e-12
        )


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


@pytest.mark.parametrize(
    "option, says",
    [
        (["--wait-ms", "inf"], "--wait-ms: inf is outside the allowed range [0, 1000]"),
        (["--wait-ms", "nan"], "--wait-ms: nan is outside"),
        (["--wait-ms", "1001"], "--wait-ms: 1001 is outside"),
        (["--duration", "1e9"], "--duration: 1e9 s is not allowed: at most 10000 s"),
        (["--watchdog-ms", "2000"], "--watchdog-ms: 2000 is not allowed: give a number in (0,"),
        (["--torque-limit", "nan"], "--torque-limit = 'nan': nan is outside the allowed range"),
        (["--torque-limit", "1,2,3"], "--torque-limit has 3 values: give 1 or 2"),
        (["--status-channel", "A B"], "'A B' is not allowed"),
    ],
)
def test_hardware_sim_refuses_unbounded_options_in_one_line(option, says, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["hardware-sim", "--scenario", "paper-simulation", "--out", str(out), *option])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.strip().count("\n") == 0 and says in err, err
    assert not out.exists()


def test_controller_refuses_no_torque_limit_and_an_unbounded_duration(tmp_path, capsys):
    base = ["controller", "--controller", "cnftsm_sta", "--scenario", "paper-simulation"]
    for option, says in (
        (["--torque-limit", "none"], "--torque-limit = 'none' is not allowed here"),
        (["--duration", "inf"], "--duration: inf is not allowed"),
    ):
        code = main(base + ["--out", str(tmp_path / "o"), *option])
        err = capsys.readouterr().err
        assert code == 2 and says in err and err.strip().count("\n") == 0, err
    assert not (tmp_path / "o").exists()


def test_realtime_request_reports_what_was_granted_or_why_not():
    """In a child process (the scheduler, memory lock and affinity are process-wide): each of
    the four is granted or refused with the system's reason, never silently skipped."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1) as pool:
        granted = pool.apply(request_realtime, (0,))  # the first CPU allowed
    assert set(granted) == {"scheduler", "memory", "cpu", "idle"}
    assert granted["scheduler"].startswith(("SCHED_FIFO priority 50", "refused: "))
    assert granted["memory"].startswith(("locked", "refused: "))
    assert granted["cpu"].startswith(("pinned to CPU [", "refused: "))
    assert granted["idle"].startswith(("latency held at 0 us (/dev/cpu_dma_latency)", "refused: "))


def test_the_idle_latency_is_held_while_the_process_lives_and_a_refusal_is_named(tmp_path):
    """The PM QoS request is 0 written as a 32-bit integer to a file kept open (closing it ends
    the request); asked twice, it is written once; an unwritable path is refused by reason."""
    from drake_cable_arm.bridge import realtime

    target = tmp_path / "cpu_dma_latency"
    target.write_bytes(b"")
    held = list(realtime._held)
    realtime._held.clear()
    try:
        assert realtime._hold_idle_latency(str(target)) == f"latency held at 0 us ({target})"
        assert realtime._hold_idle_latency(str(target)).startswith("latency held at 0 us")
        assert target.read_bytes() == (0).to_bytes(4, sys.byteorder, signed=True)
        fd = realtime._held[0]
        assert os.fstat(fd).st_ino == target.stat().st_ino  # still open
    finally:
        for fd in realtime._held:
            os.close(fd)
        realtime._held[:] = held
    with pytest.raises(OSError):
        realtime._hold_idle_latency(str(tmp_path / "missing" / "cpu_dma_latency"))


THREADS_CHILD = """
import json, os
from drake_cable_arm.bridge.realtime import request_realtime
from drake_cable_arm.bridge.transport import LcmBus
bus = LcmBus({url!r})  # opens LCM's receive thread, as a node does before its request
before = sorted(os.listdir("/proc/self/task"))
granted = request_realtime(-1)
threads = {{
    t: [os.sched_getscheduler(int(t)), sorted(os.sched_getaffinity(int(t)))]
    for t in os.listdir("/proc/self/task")
}}
print(json.dumps([granted, before, threads, os.SCHED_FIFO]))
"""


def test_realtime_request_covers_every_thread_of_the_node_the_lcm_receiver_included():
    """In a fresh interpreter with an LcmBus open (its receive thread running): when SCHED_FIFO
    and the CPU are granted, every thread of the process has them, not only the caller."""
    url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
    done = subprocess.run(
        [sys.executable, "-c", THREADS_CHILD.format(url=url)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    granted, before, threads, fifo = json.loads(done.stdout.splitlines()[-1])
    assert len(before) >= 2, before  # the node's thread and LCM's
    if not granted["scheduler"].startswith("SCHED_FIFO") or granted["cpu"].startswith("refused"):
        pytest.skip(f"not granted here: {granted}")
    assert f"({len(threads)} threads)" in granted["scheduler"], granted
    cpus = {tuple(cpu) for _, cpu in threads.values()}
    assert all(policy == fifo for policy, _ in threads.values()), threads
    assert len(cpus) == 1 and len(next(iter(cpus))) == 1, threads


SLICE_CHILD = """
import ctypes, json, os, struct
from drake_cable_arm.bridge.realtime import request_short_slice
from drake_cable_arm.bridge.transport import LcmBus
bus = LcmBus({url!r})
nice = {{t: os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir("/proc/self/task")}}
said = request_short_slice()
libc, attrs = ctypes.CDLL(None), {{}}
for t in os.listdir("/proc/self/task"):
    buf = ctypes.create_string_buffer(56)
    libc.syscall({getattr_number}, int(t), buf, 56, 0)  # sched_getattr
    attrs[t] = struct.unpack("IIQiIQQQII", buf.raw)
print(json.dumps([said, nice, attrs]))
"""


@pytest.mark.skipif(os.uname().machine != "x86_64", reason="sched_getattr's number: x86_64")
def test_the_short_time_slice_is_asked_for_every_thread_and_keeps_its_nice_value():
    """Unprivileged (the test runs under nice): every thread of a node with its bus open gets
    the 0.1 ms slice (sched_attr.sched_runtime read back with sched_getattr), at its own nice
    value, still SCHED_OTHER."""
    url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
    child = SLICE_CHILD.format(url=url, getattr_number=315)
    done = subprocess.run(
        [sys.executable, "-c", child], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    said, nice, attrs = json.loads(done.stdout.splitlines()[-1])
    if said.startswith("refused"):
        pytest.skip(f"this kernel: {said}")  # before Linux 6.12 the slice is not settable
    assert said == f"time slice 0.1 ms ({len(attrs)} of {len(attrs)} threads)", said
    for tid, (_, policy, _, thread_nice, _, runtime, *_) in attrs.items():
        assert policy == os.SCHED_OTHER and runtime == 100_000, attrs
        assert thread_nice == nice.get(tid, thread_nice), (nice, attrs)


def _one_line_exit_2(args, prefix=()):
    """Runs ``drake-cable-arm args`` (after the command ``prefix``) and returns its stderr,
    which must be one line, with exit code 2 and no traceback."""
    done = subprocess.run(
        [*prefix, sys.executable, "-m", "drake_cable_arm", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    return done.stderr


def test_a_port_held_by_another_program_is_one_line_and_exit_2(tmp_path):
    """A plain UDP socket (no SO_REUSEADDR, as another program may hold it) on the bridge's
    port (it only listens: nothing is sent; a bind to 127.0.0.1 alone does not stop LCM's
    bind to the wildcard address): the LCM library could not bind, which each command says in
    one line naming --lcm, before its --out folder is made."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind(("0.0.0.0", 0))
        port = holder.getsockname()[1]
        url = f"udpm://239.255.76.67:{port}?ttl=0"
        for command in (["hardware-sim"], ["controller", "--controller", "cnftsm_sta"]):
            out = tmp_path / command[0]
            err = _one_line_exit_2(
                command + ["--scenario", "paper-simulation", "--lcm", url, "--out", str(out)]
            )
            assert f"--lcm = '{url}': port {port} is in use by another program" in err, err
            assert "Address already in use" in err and not out.exists()


@pytest.mark.skipif(
    shutil.which("unshare") is None
    or subprocess.run(["unshare", "-rn", "true"], capture_output=True).returncode != 0,
    reason="needs an unprivileged network namespace (unshare -rn)",
)
def test_no_multicast_route_is_one_line_and_exit_2(tmp_path):
    """In a network namespace of its own (only a loopback that is down: no route at all) each
    command says in one line that the multicast group has no route, and how to add one."""
    for command in (["hardware-sim"], ["controller", "--controller", "cnftsm_sta"]):
        out = tmp_path / command[0]
        args = command + ["--scenario", "paper-simulation", "--out", str(out)]
        err = _one_line_exit_2(args, prefix=["unshare", "-rn"])
        assert "--lcm = 'udpm://239.255.76.67:7667?ttl=0'" in err, err
        assert "no route to the multicast group 239.255.76.67" in err
        assert "Network is unreachable" in err and "ip route add" in err and not out.exists()


def test_a_streamed_log_reads_back_to_its_last_whole_frame_and_complete_after_close(tmp_path):
    """Rows and events streamed in frames; a last frame cut short (as a kill mid-write leaves
    it) is dropped, the rest read back bit for bit and marked incomplete; after ``close`` the
    complete log replaces the stream."""
    rows = {"t": [], "q": []}
    events = {"holds": []}
    count = {"n": 0}
    stream = LogStream(tmp_path, "node", rows, events, lambda: dict(count))
    for k in range(250):
        rows["t"].append(k * 1e-3)
        rows["q"].append(np.array([k, -k]) * 0.5)
        count["n"] = k + 1
        if k in (40, 170):
            events["holds"].append([k * 1e-3, "held"])
        if k % 100 == 99:
            stream.flush()
    with open(stream.path, "ab") as f:  # the start of a frame, cut short
        f.write(MAGIC + b"\x10\x00")
    logs, summary = load_log(tmp_path, "node")
    assert summary["complete"] is False and summary["truncated"] is True
    assert summary["frames"] == 3 and summary["n"] == 200  # the opening frame and two flushes
    assert_allclose(logs["t"], np.arange(200) * 1e-3, rtol=0, atol=0)
    assert_allclose(logs["q"][:, 1], -np.arange(200) * 0.5, rtol=0, atol=0)
    assert summary["events"] == {"holds": [[0.04, "held"], [0.17, "held"]]}
    stream.close({"t": np.asarray(rows["t"])}, {"n": 250})
    logs, summary = load_log(tmp_path, "node")
    assert summary == {"n": 250, "complete": True} and logs["t"].size == 250
    assert not os.path.exists(stream.path)
