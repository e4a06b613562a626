"""Faults tried as a robot user would, on each bridge node in-process over LCM's in-process
provider (memq), the other side scripted here: NaN, inf and 1e6 N m commands; a robot with no
controller yet; several messages pending at once; a status from the future; a second driver,
a restarted driver, a second controller; the first command after a hold; a law that gives NaN.

These tests guard against a torque that reaches the motor non-finite or beyond its limit, a
simulated arm that falls before its controller connects or runs on with a state out of
bounds, a node that acts on an older message than one it holds, a stray message (a future
clock, another driver's status, another controller's command) mixed into the loop, a restarted
driver or controller that is not followed, and a restart that steps the torque.
"""

import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from conftest import planar_2r
from drake_cable_arm.bridge.controller_node import ControllerNode
from drake_cable_arm.bridge.hardware_sim import HardwareSim
from drake_cable_arm.bridge.limits import DEFAULT_TAU_MAX, STEP_FRACTION
from drake_cable_arm.bridge.messages import (
    COMMAND_CHANNEL,
    HELD,
    RUNNING,
    STATUS_CHANNEL,
    WAITING,
    decode_command,
    decode_status,
    encode_command,
    encode_status,
)
from drake_cable_arm.bridge.transport import LcmBus
from drake_cable_arm.cli.hardware_sim import STATION_CONTROLLER
from drake_cable_arm.controllers import make_controller
from drake_cable_arm.errors import SimulationDiverged
from drake_cable_arm.scenario import load_scenario, resolve_run

TAU_MAX = np.array([DEFAULT_TAU_MAX] * 2)


class Script:
    """A scripted controller for the driver: at every call answers the newest status it has
    seen with ``torque(status, k)`` (k counts its answers), as controller ``ident``."""

    def __init__(self, bus, torque, ident=5):
        self.bus, self.torque, self.ident = bus, torque, ident
        self.statuses = bus.subscribe(STATUS_CHANNEL)
        self.k = 0
        self.on = True

    def __call__(self):
        pending = [decode_status(d, 2) for _, d in self.statuses.take()]
        if self.on and pending:
            s = pending[-1]
            tau = self.torque(s, self.k)
            self.bus.publish(COMMAND_CHANNEL, encode_command(s.utime, tau, s.run, self.ident))
            self.k += 1
        return False


def _driver(bus, tau_max=TAU_MAX, scenario="paper-simulation"):
    lines = []
    run = resolve_run(load_scenario(scenario), STATION_CONTROLLER, {})
    sim = HardwareSim(run, bus, tau_max=tau_max, report=lines.append)
    return sim, lines


def test_nan_inf_and_1e6_commands_never_reach_the_motors_and_the_state_stays_finite():
    """Answers carry the cable torque (the arm roughly holds itself) except NaN at answer 40,
    inf at 60 and 1e6 N m at 80: the non-finite two are refused and counted and the brake
    holds at once; 1e6 is clamped to 41.9 N m and reached by at most one step of 10.5 N m for
    the sample it is the newest."""
    bus = LcmBus("memq://")
    sim, lines = _driver(bus)
    bad = {40: np.nan, 60: np.inf, 80: 1e6}
    script = Script(bus, lambda s, k: s.tau_s + [bad.get(k, 0.0), 0.0])
    logs = sim.run(0.15, stop=script)
    s = sim.summary(logs)
    assert s["non_finite"] == 2 and s["clamped_samples"] == 1, s
    assert np.all(np.isfinite(logs["tau_m"])) and np.all(np.abs(logs["tau_m"]) <= TAU_MAX)
    steps = np.abs(np.diff(logs["tau_m"], axis=0))
    assert np.all(steps <= STEP_FRACTION * TAU_MAX + 1e-12)  # 1e6 N m: one step up, no more
    assert sum("command not finite: refused" in line for line in lines) == 2, lines
    held = logs["watchdog"].astype(bool)
    assert held.sum() == 2  # each NaN / inf held one sample, until the next finite command
    for name in ("q", "theta", "q_meas"):
        assert np.all(np.isfinite(logs[name]))
    assert sim.stopped is None


def test_without_a_limit_1e6_n_m_leaves_the_bounds_and_the_robot_stops_safely_its_log_finite():
    bus = LcmBus("memq://")
    sim, lines = _driver(bus, tau_max=None)
    logs = sim.run(1.0, stop=Script(bus, lambda s, k: np.array([1e6 if k >= 20 else 0.0, 0.0])))
    assert sim.stopped is not None and "exceeds +-50 rad/s" in sim.stopped, sim.stopped
    assert any(line.startswith("safety stop at t = ") for line in lines), lines
    assert logs["t"].size < 100  # stopped within a few samples of the first 1e6 N m
    for name in ("q", "theta", "tau_m"):
        assert np.all(np.isfinite(logs[name])), name
    assert sim.summary(logs)["safety_stop"] == sim.stopped


def test_the_robot_waits_with_its_brakes_on_then_its_clock_starts_at_the_first_command():
    bus = LcmBus("memq://")
    sim, lines = _driver(bus)
    seen = bus.subscribe(STATUS_CHANNEL)
    script = Script(bus, lambda s, k: s.tau_s)
    script.on = False
    calls = [0]

    def stop():
        calls[0] += 1
        script.on = calls[0] > 100  # the controller appears after 100 samples
        return script()

    logs = sim.run(0.02, stop=stop)
    bus.poll()
    statuses = [decode_status(d, 2) for _, d in seen.take()]
    waiting = [s for s in statuses if s.state == WAITING]
    assert len(waiting) == sim.counters.waiting >= 100
    q0 = np.zeros(2)  # the scenario's initial state: at rest, cable unstretched
    for s in waiting:
        assert s.utime == 0 and s.run == sim.run_id
        assert_allclose(s.q, q0, atol=0) and assert_allclose(s.v, 0.0, atol=0)
    assert "waiting for the first command (brakes on" in lines[0]
    assert lines[1].startswith("first command (controller 5): clock starts")
    running = [s for s in statuses if s.state != WAITING]
    assert [s.utime for s in running[:3]] == [1000, 2000, 3000]
    assert_allclose(logs["t"][:3], [1e-3, 2e-3, 3e-3])


def test_each_node_acts_on_the_newest_of_several_pending_messages():
    """A busy subscriber: the driver handed three commands at once applies the newest; the
    controller handed five statuses at once answers only the newest (the rest counted)."""
    bus = LcmBus("memq://")
    sim, _ = _driver(bus)
    statuses = bus.subscribe(STATUS_CHANNEL)
    plan = {}

    def stop():
        pending = [decode_status(d, 2) for _, d in statuses.take()]
        if not pending:
            return False
        s = pending[-1]
        if s.utime == 20000:  # three answers in one go, the newest in the middle
            for u, x in ((19000, 1.0), (20000, 3.0), (18000, 2.0)):
                bus.publish(COMMAND_CHANNEL, encode_command(u, [x, 0.0], s.run, 5))
            plan[s.utime] = True
        else:
            bus.publish(COMMAND_CHANNEL, encode_command(s.utime, s.tau_s, s.run, 5))
        return False

    logs = sim.run(0.03, stop=stop)
    k = int(np.flatnonzero(np.isclose(logs["t"], 0.021))[0])  # the sample that took them
    assert_allclose(logs["tau_m"][k], [3.0, 0.0], atol=0)
    assert sim.counters.stale >= 1 and sim.counters.superseded >= 1

    bus = LcmBus("memq://")
    node = ControllerNode(
        load_scenario("paper-simulation"), make_controller("cnftsm_sta", "paper-simulation", 2),
        bus, 2, TAU_MAX, listen=0.0,
    )  # fmt: skip
    commands = bus.subscribe(COMMAND_CHANNEL)
    for u in range(5):
        bus.publish(STATUS_CHANNEL, encode_status(u * 1000, [0, 0], [0, 0], [0, 0], [0, 0], 3))
    node.cycle(0)
    bus.poll()
    got = [decode_command(d, 2) for _, d in commands.take()]
    assert [c.utime for c in got] == [4000]
    assert node.record.counts["superseded"] == 4


def _controller_node(bus, controller="cnftsm_sta", gains="paper-simulation"):
    lines = []
    node = ControllerNode(
        load_scenario("paper-simulation"),
        make_controller(controller, gains, 2),
        bus,
        2,
        TAU_MAX,
        report=lines.append,
        listen=0.0,
    )
    return node, lines, bus.subscribe(COMMAND_CHANNEL)


def _status(bus, utime, run, state=RUNNING, q=(0.0, 0.0), tau=(0.0, 0.0)):
    bus.publish(STATUS_CHANNEL, encode_status(utime, q, [0, 0], tau, tau, run, state))


def _answers(bus, inbox):
    bus.poll()
    return [decode_command(d, 2) for _, d in inbox.take()]


def test_the_controller_refuses_a_status_from_the_future_and_a_second_driver():
    bus = LcmBus("memq://")
    node, lines, commands = _controller_node(bus)
    for k in range(10):
        _status(bus, k * 1000, run=7, state=WAITING if k == 0 else RUNNING)
        node.cycle(0)
        if k == 4:
            _status(bus, 10**12, run=7)  # one status from the future
            node.cycle(0)
        if k in (5, 6):
            _status(bus, 0, run=8, state=WAITING)  # a second driver on the channel
            node.cycle(0)
    got = _answers(bus, commands)
    assert [c.utime for c in got] == [k * 1000 for k in range(10)]
    assert {c.run for c in got} == {7}
    assert node.record.counts["future"] == 1 and node.drivers.refused == 2
    assert sum("status from the future refused: utime 1000000000000" in x for x in lines) == 1
    assert sum(x.startswith("second driver run 8 on CABLE_ARM_STATUS") for x in lines) == 1


def test_the_controller_follows_a_restarted_driver_once_the_old_one_is_silent():
    bus = LcmBus("memq://")
    node, lines, commands = _controller_node(bus)
    for k in range(5):
        _status(bus, 2_000_000 + k * 1000, run=7, q=(0.2, -0.1), tau=(8.0, 1.0))
        node.cycle(0)
    # The old run silent longer than HANDOVER_SILENCE (0.1 s) on the clock receipts are taken
    # on (perf_counter, the monotonic clock sleep counts on): a sleep is at least this long,
    # and longer only lengthens the silence, so it decides no race.
    time.sleep(0.15)
    _status(bus, 0, run=11, state=WAITING)
    node.cycle(0)
    got = _answers(bus, commands)
    assert [(c.run, c.utime) for c in got[-2:]] == [(7, 2_004_000), (11, 0)]
    assert any(
        x.startswith("new driver run 11 on CABLE_ARM_STATUS (driver run 7 silent") for x in lines
    )
    assert node.record.reinits[-1][1] == "start"  # a new run from its start: a fresh controller


def test_the_driver_refuses_a_second_controller_until_the_first_falls_silent():
    bus = LcmBus("memq://")
    sim, lines = _driver(bus)
    first = Script(bus, lambda s, k: s.tau_s, ident=5)
    second = Script(bus, lambda s, k: np.array([30.0, -30.0]), ident=6)
    calls = [0]

    def stop():
        calls[0] += 1
        first.on = calls[0] < 150
        second.on = calls[0] > 50
        first()
        second()
        return False

    logs = sim.run(0.4, stop=stop)
    s = sim.summary(logs)
    intruding = (logs["t"] > 0.06) & (logs["t"] < 0.14)
    assert not np.any(np.isclose(logs["tau_m"][intruding], 30.0))  # never applied
    assert s["controllers"]["refused"] >= 50 and s["controllers"]["intruders"] == {
        "6": s["controllers"]["refused"]
    }
    assert any(
        x.startswith("second controller 6 on CABLE_ARM_COMMAND while controller 5") for x in lines
    )
    assert any(
        x.startswith("new controller 6 on CABLE_ARM_COMMAND (controller 5 silent") for x in lines
    )
    assert_allclose(logs["tau_m"][-1], [30.0, -30.0])  # after the handover, the new one


def test_a_controller_yields_to_another_that_is_commanding_the_run():
    bus = LcmBus("memq://")
    node, lines, commands = _controller_node(bus)
    for k in range(5):
        _status(bus, k * 1000, run=7, state=WAITING if k == 0 else RUNNING)
        bus.publish(COMMAND_CHANNEL, encode_command(k * 1000, [1.0, 1.0], 7, 99))
        node.cycle(0)
    mine = [c for c in _answers(bus, commands) if c.controller == node.id]
    assert mine == [] and node.record.counts["yielded"] >= 4
    assert any(
        "controller 99 is commanding run 7 on CABLE_ARM_COMMAND: yielding" in x for x in lines
    )
    time.sleep(0.15)  # the other one gone: silent over 0.1 s, at least (as above, not a race)
    _status(bus, 200_000, run=7, state=HELD, tau=(8.0, 1.0))
    node.cycle(0)
    mine = [c for c in _answers(bus, commands) if c.controller == node.id]
    assert [c.utime for c in mine] == [200_000]


def test_the_first_command_after_a_hold_is_the_hold_torque_and_steps_stay_bounded():
    """The node tracks a reference-following arm for 0.1 s, then hears nothing for 0.15 s and
    gets a status saying the driver held the arm at q_h with its gravity torque G(q_h)
    (closed form): it re-initialises, its first command is G(q_h) within 1 mN m, and every step
    after it stays within STEP_FRACTION of the limit."""
    bus = LcmBus("memq://")
    node, lines, commands = _controller_node(bus)
    ref = node.reference
    for k in range(100):
        r = ref(k * 1e-3)
        bus.publish(STATUS_CHANNEL, encode_status(k * 1000, r[:2], r[2:4], [0, 0], [0, 0], 7,
                                                  WAITING if k == 0 else RUNNING))  # fmt: skip
        node.cycle(0)
    q_h = ref(0.099)[:2]
    G = planar_2r(q_h, np.zeros(2))[2]
    # As long as the silence, at least: a status 151 ms of utime later received at once would
    # be from the future (ahead of the wall clock by more than FUTURE_SLACK); longer changes
    # nothing (the gap is of utimes), so this sleep decides no race.
    time.sleep(0.15)
    for k in range(250, 400):
        state = HELD if k < 252 else RUNNING
        bus.publish(STATUS_CHANNEL, encode_status(k * 1000, q_h, [0, 0], G, G, 7, state))
        node.cycle(0)
    got = _answers(bus, commands)
    after = [c for c in got if c.utime >= 250_000]
    assert any(
        "re-initialised at t = 0.250 s (gap of 151 ms): bumpless restart" in x for x in lines
    )
    assert_allclose(after[0].tau, G, rtol=0, atol=1e-3)  # the law's u(0, 0, 0) is ~1e-3
    taus = np.array([c.tau for c in after])
    assert np.all(np.abs(np.diff(taus, axis=0)) <= STEP_FRACTION * TAU_MAX + 1e-12)
    assert np.all(np.abs(taus) <= TAU_MAX)


def _track(skip=(), held=()):
    """A node answering statuses of an arm exactly on the paper's reference moving at up to
    0.49 rad/s, one per cycle for 0.3 s, but for the utimes (ms) in ``skip`` (never sent) and
    ``held`` (the driver says it held the arm); returns (commands by ms, node, lines)."""
    bus = LcmBus("memq://")
    node, lines, commands = _controller_node(bus)
    for k in range(300):
        if k in skip:
            continue
        r = node.reference(k * 1e-3)
        state = WAITING if k == 0 else HELD if k in held else RUNNING
        bus.publish(
            STATUS_CHANNEL, encode_status(k * 1000, r[:2], r[2:4], [0, 0], [0, 0], 7, state)
        )
        node.cycle(0)
    return {c.utime // 1000: c.tau for c in _answers(bus, commands)}, node, lines


def test_a_skipped_status_resyncs_and_a_short_hold_changes_nothing_a_long_one_rejoins():
    """Against the same arm answered at every sample: two statuses lost at 150 ms resync the
    TDE (no re-initialisation; the commands after them within 0.3 N m, where the unequal
    spacing in eq. (8) alone would be 500 rad/s^2 x 0.12 kg m^2, 60 N m); a 3 ms hold by the
    driver changes no command at all; a 30 ms hold re-initialises, once, with a rejoin."""
    every, _, _ = _track()
    skipped, node, lines = _track(skip=(150, 151))
    assert node.record.counts["resyncs"] == 1 and len(node.record.reinits) == 1, lines
    after = np.array([skipped[k] - every[k] for k in range(152, 300)])
    assert np.abs(after).max() < 0.3, np.abs(after).max(axis=0)
    short, node, lines = _track(held=(150, 151, 152))
    assert len(node.record.reinits) == 1 and not lines, lines
    assert_allclose(np.array(list(short.values())), np.array(list(every.values())), atol=0)
    _, node, lines = _track(held=range(150, 180))
    assert [why for _, why, _ in node.record.reinits] == ["start", "driver held the arm for 21 ms"]
    assert "rejoining the reference over" in lines[0], lines


def test_a_law_that_gives_nan_never_publishes(tmp_path):
    plugin = tmp_path / "nan_law.py"
    plugin.write_text(
        "import math\n"
        "from drake_cable_arm.controllers import ControlLaw, ControllerSpec\n"
        "from drake_cable_arm.controllers.cnftsm_sta import CnftsmStaGains\n"
        "def law(g, e, e_d, qr_dd, z, h):\n"
        "    return math.nan, 0.0, (0.0, 0.0)\n"
        "NAN = ControllerSpec(law=ControlLaw('nan', law, num_integrals=2),\n"
        "    gains_type=CnftsmStaGains, presets={'paper-simulation': CnftsmStaGains()},\n"
        "    title='NaN')\n"
    )
    bus = LcmBus("memq://")
    node, _, commands = _controller_node(bus, f"{plugin}:NAN")
    _status(bus, 0, run=7, state=WAITING)
    # The law's own check (ControllerError) or the node's (UnsafeOutput): both stop the node
    # (the command line: one line, its log kept, exit 3) before anything is published.
    with pytest.raises(SimulationDiverged, match=r"(non-finite|not finite).* at t = 0.0000 s"):
        node.cycle(0)
    assert _answers(bus, commands) == []


def test_statuses_report_the_torque_applied_before_them_and_whole_encoder_counts():
    """The realistic experiment scenario (41.9 N m limit, 0.045 deg encoders with noise): a
    100 N m answer reaches the motor clamped and stepped (10.5 N m per sample at most), each
    status reports the torque applied over the period before it, and q_meas is whole counts."""
    from pathlib import Path

    bus = LcmBus("memq://")
    example = Path(__file__).resolve().parents[1] / "examples" / "experiment-1-realistic.yaml"
    sim, _ = _driver(bus, scenario=str(example))
    seen = bus.subscribe(STATUS_CHANNEL)
    logs = sim.run(0.03, stop=Script(bus, lambda s, k: np.array([100.0, -100.0])))
    bus.poll()
    statuses = [s for s in (decode_status(d, 2) for _, d in seen.take()) if s.state != WAITING]
    step = STEP_FRACTION * 41.9
    want = np.minimum(step * np.arange(1, 29), 41.9)  # from 0, one step per sample
    assert_allclose(logs["tau_m"][:28, 0], want, rtol=0, atol=1e-9)
    assert_allclose(logs["tau_m"][:28, 1], -want, rtol=0, atol=1e-9)
    for k in range(1, len(statuses)):
        assert_allclose(statuses[k].tau_applied, logs["tau_m"][k - 1], rtol=0, atol=0)
    counts = np.array([s.q for s in statuses]) / np.radians(0.045)
    assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    assert sim.counters.clamped_samples >= 25
