"""The simulated robot as a driver presents it: the scenario's plant and sensor model advanced
in real time, publishing status at every sample and applying the newest valid command.

Before its first command the robot *waits*, brakes on: the simulation is not advanced (the
arm stays exactly in the scenario's initial state) and every status says WAITING at utime 0.
The first command of a controller starts the run's clock: the brakes release over [0, h) (no
motor torque, as the in-process loop's first sample of delay) and the command is applied from
t = h. Then one sample, at t_k = k h of the wall clock:

1. take every message that arrived (``LcmBus``): commands of this run from the followed
   controller are kept, the newest valid one wins; malformed ones, commands of another run
   or answering a status not yet sent, and a second controller's (``Peers``) are refused and
   counted; statuses of another driver on this channel are counted and named;
2. read the sensors at t_k; check the arm's own state (``StateGuard``): out of bounds, the
   robot stops safely (one line, a STOPPED status, its log kept, exit 3 from the command);
   else take the messages that arrived meanwhile (the answer to the previous status may have
   come while the sensors were read) and publish the status of t_k;
3. choose the torque for [t_k, t_k+1): the newest command,
   or the watchdog's safe behaviour (a brake hold by default) when that command is older than
   the timeout or not finite;
   clamp it to the torque limit (``limits.torque_limit``: always finite unless asked) and
   move it at most STEP_FRACTION of that limit from the last sample's;
4. advance the plant to t_k+1 with Drake's Simulator, then sleep until t_k+1 (a sample begun
   more than a period late restarts the schedule: the run falls behind real time, and counts
   it, rather than bursting samples).

A controller that answers within the period therefore has its command for the status of t_k
applied on [t_k+1, t_k+2): the in-process loop with one sample of delay (``delay_samples =
1``). The scenario's own ``delay_samples`` is not added: the bridge's delay stands in for it.
"""

import collections
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from ..loop.station import MakeArmStation
from ..scenario.run_spec import RunSpec, as_run
from .limits import STEP_FRACTION, StateGuard
from .messages import (
    COMMAND_CHANNEL,
    HELD,
    RUNNING,
    STATUS_CHANNEL,
    STOPPED,
    WAITING,
    MessageError,
    decode_command,
    decode_status,
    encode_status,
    new_id,
    utime_of,
)
from .peers import Peers
from .runtime import HANDOVER_SILENCE, LimitedReport, ReferenceSampler
from .watchdog import Watchdog, WatchdogConfig

LOG_ROWS = (
    "t", "q_ref", "q", "q_meas", "theta", "tau_m", "watchdog", "clamped", "command_age",
    "status_wall", "waited", "command_receipt",
)  # fmt: skip


@dataclass
class SimCounters:
    """What the driver saw (see the module docstring): statuses published (``waiting`` of
    them before the first command), commands ``received`` (valid, of this run, from the
    followed controller), ``rejected`` (malformed or answering a status not yet sent),
    ``foreign_run`` (answering another driver's run), ``non_finite`` (refused: safe
    behaviour), ``stale`` (older than the newest held), ``superseded`` (a newer one came in
    the same cycle, so never applied), ``clamped_samples`` (the command beyond the limit),
    ``other_drivers`` (statuses of another run on this channel), ``late_samples``."""

    statuses: int = 0
    waiting: int = 0
    received: int = 0
    rejected: int = 0
    foreign_run: int = 0
    non_finite: int = 0
    stale: int = 0
    superseded: int = 0
    clamped_samples: int = 0
    other_drivers: int = 0
    late_samples: int = 0
    waited_samples: int = 0
    wait_time: float = 0.0
    rejections: list = field(default_factory=list)  # the first few reasons


class HardwareSim:
    """The real-time driver loop of the module docstring.

    Args:
        run: the resolved run (``scenario.resolve_run``): its station (``loop.station``:
            plant, disturbance, sensor), period, joint count and simulator settings.
        bus: an LcmBus (see ``transport``).
        watchdog: a WatchdogConfig.
        tau_max: the per-joint torque limit (N m) or None (``limits.torque_limit``).
        status_channel, command_channel: the channel pair.
        report: called with each one-line event (watchdog, peers, start, stop).
    """

    def __init__(
        self,
        run: RunSpec,
        bus,
        watchdog: WatchdogConfig = None,
        tau_max=None,
        status_channel=STATUS_CHANNEL,
        command_channel=COMMAND_CHANNEL,
        report=lambda line: None,
    ):
        scenario = as_run(run).scenario
        self.scenario, self.bus, self.period, self.report = scenario, bus, run.period, report
        # The run's station without its limit and delay: the driver limits the torque itself
        # and the bridge's delay stands in for the loop's.
        self.diagram = MakeArmStation(run, actuation=False)
        self.arm, self.sensor = self.diagram.arm, self.diagram.sensor
        n = self.num_joints = run.num_joints
        self.tau_max = None if tau_max is None else np.asarray(tau_max, dtype=float)
        self.watchdog = Watchdog(
            watchdog or WatchdogConfig(),
            self.period,
            self.tau_max,
            self.arm.motor.J,
            None if tau_max is None else STEP_FRACTION * self.tau_max,
        )
        self.watchdog.previous = np.zeros(n)  # no torque before the first command
        self.guard = StateGuard(self.arm.joints)
        self.reference = ReferenceSampler(scenario.reference, n)
        self.context = self.diagram.CreateDefaultContext()
        self._tau_port = self.diagram.GetInputPort("actuation")
        self._tau_port.FixValue(self.context, np.zeros(n))  # outputs may depend on it
        self.diagram.SetInitialState(self.context, scenario.seed)
        self.simulator = Simulator(self.diagram, self.context)
        ApplySimulatorConfig(scenario.simulator, self.simulator)
        self.status_channel, self.command_channel = status_channel, command_channel
        self.run_id = new_id()
        self._limited = LimitedReport(report)
        self.counters = SimCounters()
        self.controllers = Peers("controller", command_channel, HANDOVER_SILENCE)
        self.drivers = set()
        self.latest = None  # the newest valid Command
        self.latest_receipt = None  # when it arrived (time.perf_counter, s)
        self.started = False
        self.stopped = None  # the reason of a safety stop
        self._last_status_utime = 0
        self._patient = True
        self._sent = collections.deque(maxlen=64)
        self._commands = bus.subscribe(command_channel)
        self._statuses = bus.subscribe(status_channel)
        self.rows = {k: [] for k in LOG_ROWS}  # the log, one row per sample from t_1
        self.watchdog_lines = []  # each watchdog event, in words
        station_ports = dict(q_meas="position_measured", v_est="velocity_estimated")
        self._ports = {
            name: self.diagram.GetOutputPort(station_ports.get(name, name))
            for name in ("q_meas", "v_est", "q", "v", "theta", "theta_dot", "tau_s")
        }

    def _reject(self, reason):
        c = self.counters
        c.rejected += 1
        if len(c.rejections) < 5:
            c.rejections.append(reason)

    def _take_messages(self):
        c = self.counters
        for _, data in self._statuses.take():
            if data in self._sent:
                continue  # ours, back through multicast loopback
            try:
                run = decode_status(data, self.num_joints).run
            except MessageError:
                run = 0
            if run != self.run_id:
                c.other_drivers += 1
                if run not in self.drivers:
                    self.drivers.add(run)
                    self.report(
                        f"another driver (run {run or 'unreadable'}) publishes on "
                        f"{self.status_channel}: its statuses and their commands are refused"
                    )
        applied = None
        for receipt, data in self._commands.take():
            try:
                command = decode_command(data, self.num_joints)
            except MessageError as err:
                self._reject(str(err))
                continue
            if command.run != self.run_id:
                c.foreign_run += 1
                continue
            if command.utime > self._last_status_utime:
                self._reject(
                    f"command answers utime {command.utime}, later than the newest status "
                    f"{self._last_status_utime}"
                )
                continue
            if not self.controllers.admit(command.controller, receipt, self.report):
                continue
            if self.latest is not None and command.utime < self.latest.utime:
                c.stale += 1
                continue
            if not command.finite:
                c.non_finite += 1
            c.received += 1
            c.superseded += applied is not None
            self.latest = applied = command
            self.latest_receipt = receipt
            self._patient = True

    def _wait_for_answer(self, utime, wait, stop):
        """Blocks up to ``wait`` s for the command answering the status at ``utime``; after one
        wait in vain, waits no more until a command arrives again (the controller is gone)."""
        c = self.counters
        if (self.latest is not None and self.latest.utime >= utime) or not self._patient:
            return 0.0
        c.waited_samples += 1
        begin = time.perf_counter()
        while time.perf_counter() - begin < wait and not stop():
            self.bus.poll(1e-3)
            self._take_messages()
            if self.latest is not None and self.latest.utime >= utime:
                waited = time.perf_counter() - begin
                c.wait_time += waited
                return waited
        waited = time.perf_counter() - begin
        c.wait_time += waited
        self._patient = False
        return -waited

    def _publish(self, utime, values, tau_applied, state):
        data = encode_status(
            utime,
            values["q_meas"],
            values["v_est"],
            tau_applied,
            values["tau_s"],
            self.run_id,
            state,
        )
        self.bus.publish(self.status_channel, data)
        self._sent.append(data)  # the last few, to know ours when they come back
        self.counters.statuses += 1

    def _values(self):
        return {name: port.Eval(self.context).copy() for name, port in self._ports.items()}

    def _start(self):
        """The first command: the clock starts, the brakes release over [0, h)."""
        self.started = True
        self.report(
            f"first command (controller {self.latest.controller}): clock starts, brakes released"
        )
        self.simulator.Initialize()
        self.simulator.AdvanceTo(self.period)

    def progress(self):
        """The counters so far (cheap: for a streamed log, ``log_stream.LogStream``)."""
        out = {k: v for k, v in vars(self.counters).items() if k != "wait_time"}
        out.update(run=self.run_id, samples=len(self.rows["t"]), safety_stop=self.stopped)
        return out

    def log_events(self):
        """{name: list} of the events a streamed log carries: the controller hand-overs (with
        wall-clock times) and the watchdog's engagements and releases."""
        return {"handovers": self.controllers.changes, "watchdog": self.watchdog_lines}

    def run(self, duration, stop=lambda: False, wait=0.0, on_sample=lambda: None):
        """Waits for the first command, then runs samples t_1 ... t_N (N = duration / h) in real
        time, or until ``stop()`` or a safety stop (``self.stopped`` then says why); returns
        the log (arrays, one row per sample from t_1; ``status_wall`` the perf_counter time
        each status went out, ``waited`` how long the sample waited for its command, negated
        when in vain, ``command_receipt`` when the command in use arrived).

        ``wait`` > 0 (s) makes the driver wait, before each sample, up to that long for the
        answer to the previous status when it has not come yet: the loop then keeps exactly
        one sample of delay on a machine too loaded for real time, at the price of falling
        behind it (``waited_samples``, ``wait_time``). 0 is the real-time driver.

        ``on_sample()`` is called once per cycle, before its sleep to the next sample (the
        streamed log's ``tick``)."""
        h, n, c = self.period, self.num_joints, self.counters
        num = round(duration / h)
        rows = self.rows
        tau_prev, state_prev = np.zeros(n), RUNNING
        self.report(
            f"run {self.run_id}: waiting for the first command (brakes on: the arm held in "
            "its initial state)"
        )
        deadline, k = time.perf_counter(), 0
        self.wall_time = 0.0
        while k < num:
            on_sample()  # in the slack before the sample, not between status and command
            now = time.perf_counter()
            if now < deadline:
                time.sleep(deadline - now)
            elif now > deadline + h:  # more than a period late: real time is lost, and
                c.late_samples += self.started  # the schedule restarts from now
                deadline = now
            deadline += h
            self.bus.poll()
            self._take_messages()
            if stop():
                break
            if not self.started:
                if self.latest is None or not self.latest.finite:
                    self._publish(0, self._values(), tau_prev, WAITING)
                    c.waiting += 1
                    continue
                self._start()
                start = time.perf_counter()
            k += 1
            t = k * h
            waited = 0.0
            if wait > 0 and k > 1:
                waited = self._wait_for_answer(utime_of(t - h), wait, stop)
            values = self._values()
            self.stopped = self.guard.violation(values)
            if self.stopped is not None:
                self._publish(utime_of(t), values, tau_prev, STOPPED)
                self.report(f"safety stop at t = {t:.3f} s: {self.stopped}; the robot stopped")
                break
            self.bus.poll()  # the last moment to catch the answer to the previous status: before
            self._take_messages()  # this one goes out (an answer to it must wait a sample)
            self._last_status_utime = utime_of(t)
            sent = time.perf_counter()  # just before it goes out
            self._publish(self._last_status_utime, values, tau_prev, state_prev)
            events = len(self.watchdog.events)
            tau, engaged = self.watchdog.torque(
                t, self.latest, values["theta"], values["theta_dot"], values["tau_s"]
            )
            for event in self.watchdog.events[events:]:
                self.watchdog_lines.append(event.describe())
                self._limited("watchdog " + event.kind, event.describe())
            clamped = bool(
                not engaged
                and self.tau_max is not None
                and np.any(np.abs(self.latest.tau) > self.tau_max)
            )
            c.clamped_samples += clamped
            self._tau_port.FixValue(self.context, tau)
            for name, value in zip(
                LOG_ROWS,
                (
                    t,
                    self.reference(t)[:n].copy(),
                    values["q"],
                    values["q_meas"],
                    values["theta"],
                    tau,
                    engaged,
                    clamped,
                    t - self.latest.utime * 1e-6,
                    sent,
                    waited,
                    self.latest_receipt,
                ),
                strict=True,
            ):
                rows[name].append(value)
            tau_prev, state_prev = tau, HELD if engaged else RUNNING
            self.simulator.AdvanceTo(t + h)
        if self.started:
            self.wall_time = time.perf_counter() - start
        return {name: np.asarray(v, dtype=float) for name, v in rows.items()}

    def summary(self, logs):
        """The run's counters, peers and watchdog events, as a dict: ``samples_on_watchdog``
        applied the safe behaviour, ``samples_with_late_command`` a command older than one
        period (held or watchdog); ``safety_stop`` the reason of a safety stop or None."""
        c = self.counters
        age = logs["command_age"]
        on_watchdog = logs["watchdog"].astype(bool)
        applied = ~on_watchdog
        out = {k: v for k, v in vars(c).items() if k != "wait_time"}
        out.update(
            run=self.run_id,
            torque_limit=None if self.tau_max is None else self.tau_max.tolist(),
            safety_stop=self.stopped,
            controllers=self.controllers.summary(),
            handovers=self.controllers.changes,
            other_driver_runs=sorted(self.drivers),
            wait_time_s=c.wait_time,
            realtime_rate=float(logs["t"][-1] / self.wall_time)
            if logs["t"].size > 1 and self.wall_time > 0
            else None,
            watchdog_timeout_ms=self.watchdog.config.timeout * 1e3,
            watchdog_behaviour=self.watchdog.config.behaviour,
            watchdog_events=[e.describe() for e in self.watchdog.events],
            samples_on_watchdog=int(np.sum(on_watchdog)),
            command_age_ms_median=float(np.median(age[applied]) * 1e3) if applied.any() else None,
            samples_with_late_command=int(np.sum(age > self.period * 1.001)),
        )
        return out
