"""The simulated robot as a driver presents it: the scenario's plant and sensor model advanced
in real time, publishing status at every sample and applying the newest command.

One sample, at t_k = k h on the wall clock (t_0 when the run starts):

1. handle every message that arrived (the newest valid command is kept);
2. read the sensors at t_k and publish the status of t_k;
3. choose the torque for [t_k, t_k+1): the newest command, or the watchdog's safe behaviour
   when that command is older than the timeout; clamp it to ``plant.tau_max`` when the
   scenario sets one;
4. advance the plant to t_k+1 with Drake's Simulator (the scenario's integrator settings),
   then sleep until t_k+1 (a sample begun more than a period late restarts the schedule:
   the run falls behind real time, and counts it, rather than bursting samples).

A controller that answers within the period therefore has its command for the status of
t_k applied on [t_k+1, t_k+2): the in-process loop with one sample of delay
(``delay_samples = 1``). The age of the applied command is logged at every sample. The
scenario's own ``delay_samples`` is not added: the bridge's delay stands in for it.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder

from ..plant.cable_arm import AddCableArmPlant
from ..scenario.schema import Scenario
from ..scenario.sensors import AddSensor
from ..scenario.sources import disturbance_factory
from .messages import (
    COMMAND_CHANNEL,
    STATUS_CHANNEL,
    MessageError,
    decode_command,
    encode_status,
    utime_of,
)
from .runtime import ReferenceSampler
from .watchdog import Watchdog, WatchdogConfig


def torque_limits(scenario: Scenario, num_joints):
    """The scenario's per-joint motor torque limit ``plant.tau_max`` (N m), or None."""
    tau_max = getattr(scenario.plant, "tau_max", None)
    if tau_max is None or len(tau_max) == 0:
        return None
    arr = np.broadcast_to(np.asarray(tau_max, dtype=float), (num_joints,)).copy()
    return arr


def BuildRobotDiagram(scenario: Scenario):
    """The plant of ``scenario`` (with its disturbance) and its sensor model (noise seeded from
    ``scenario.seed``, encoders, velocity estimate: ``scenario.sensors.AddSensor``), as a Diagram
    with input ``tau_m`` and outputs q_meas, v_est (what the sensors give), q, v, theta,
    theta_dot, tau_s (the truth). Returns (diagram, arm, sensor or None)."""
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder, scenario.plant, disturbance_factory(scenario.disturbance))
    n = arm.num_joints
    builder.ExportInput(arm.GetInputPort("actuation"), "tau_m")
    sensor = AddSensor(builder, scenario.sensor, n, scenario.period)
    if sensor is not None:
        builder.Connect(arm.GetOutputPort("q"), sensor.GetInputPort("q"))
    builder.ExportOutput(
        (sensor or arm).GetOutputPort("q" if sensor is None else "q_meas"), "q_meas"
    )
    has_v = sensor is not None and sensor.HasOutputPort("v_est")
    builder.ExportOutput(
        sensor.GetOutputPort("v_est") if has_v else arm.GetOutputPort("v"), "v_est"
    )
    for name in ("q", "v", "theta", "theta_dot", "tau_s"):
        builder.ExportOutput(arm.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("hardware_sim")
    return diagram, arm, sensor


@dataclass
class SimCounters:
    """What the driver saw: statuses published, commands applied-eligible (``received``),
    ``rejected`` (malformed, wrong-sized, or answering a status not yet sent), ``stale``
    (older than the newest held), ``late_samples`` (samples begun more than a period late:
    the schedule then restarts from that moment, so the run falls behind real time instead of
    bursting samples to catch up)."""

    statuses: int = 0
    received: int = 0
    rejected: int = 0
    stale: int = 0
    late_samples: int = 0
    waited_samples: int = 0
    wait_time: float = 0.0
    rejections: list = field(default_factory=list)  # the first few reasons


class HardwareSim:
    """The real-time driver loop of the module docstring.

    Args:
        scenario: the Scenario (plant, disturbance, sensor, period, simulator settings).
        lcm: a DrakeLcm (see ``messages.open_lcm``).
        watchdog: a WatchdogConfig.
        status_channel, command_channel: the channel pair.
    """

    def __init__(
        self,
        scenario: Scenario,
        lcm,
        watchdog: WatchdogConfig = None,
        status_channel=STATUS_CHANNEL,
        command_channel=COMMAND_CHANNEL,
    ):
        self.scenario, self.lcm, self.period = scenario, lcm, scenario.period
        self.diagram, self.arm, self.sensor = BuildRobotDiagram(scenario)
        n = self.num_joints = self.arm.num_joints
        self.tau_max = torque_limits(scenario, n)
        self.watchdog = Watchdog(watchdog or WatchdogConfig(), self.period, self.tau_max)
        self.reference = ReferenceSampler(scenario.reference, n)
        self.context = self.diagram.CreateDefaultContext()
        self._tau_port = self.diagram.GetInputPort("tau_m")
        self._tau_port.FixValue(self.context, np.zeros(n))  # outputs may depend on it
        self.arm.SetInitialState(self.context)
        if self.sensor is not None:
            if hasattr(self.sensor, "SetSeed"):
                self.sensor.SetSeed(self.context, scenario.seed)
            self.sensor.SetInitialState(self.context)
        self.simulator = Simulator(self.diagram, self.context)
        ApplySimulatorConfig(scenario.simulator, self.simulator)
        self.status_channel = status_channel
        self.counters = SimCounters()
        self.latest = None  # the newest valid Command
        self._last_status_utime = -1
        self._patient = True
        lcm.Subscribe(command_channel, self._on_command)
        self._ports = {
            name: self.diagram.GetOutputPort(name)
            for name in ("q_meas", "v_est", "q", "theta", "theta_dot", "tau_s")
        }

    def _on_command(self, data):
        c = self.counters
        try:
            command = decode_command(data, self.num_joints)
            if command.utime > self._last_status_utime:
                raise MessageError(
                    f"command answers utime {command.utime}, later than the "
                    f"newest status {self._last_status_utime}"
                )
        except MessageError as err:
            c.rejected += 1
            if len(c.rejections) < 5:
                c.rejections.append(str(err))
            return
        if self.latest is not None and command.utime < self.latest.utime:
            c.stale += 1
            return
        c.received += 1
        self.latest = command
        self._patient = True

    def _handle_pending(self):
        while self.lcm.HandleSubscriptions(0) > 0:
            pass

    def _wait_for_answer(self, utime, wait, stop):
        """Blocks up to ``wait`` s for the command answering the status at ``utime``; after one
        wait in vain, waits no more until a command arrives again (the controller is gone)."""
        c = self.counters
        if (self.latest is not None and self.latest.utime >= utime) or not self._patient:
            return 0.0
        c.waited_samples += 1
        begin = time.perf_counter()
        while time.perf_counter() - begin < wait and not stop():
            self.lcm.HandleSubscriptions(1)
            if self.latest is not None and self.latest.utime >= utime:
                waited = time.perf_counter() - begin
                c.wait_time += waited
                return waited
        waited = time.perf_counter() - begin
        c.wait_time += waited
        self._patient = False
        return -waited

    def run(self, duration, stop=lambda: False, report=lambda line: None, wait=0.0):
        """Runs samples t_0 ... t_N (N = duration / h) in real time, or until ``stop()``;
        calls ``report(line)`` when the watchdog engages or releases; returns the log (arrays,
        one row per sample; ``status_wall`` the perf_counter time each status went out,
        ``waited`` how long the sample waited for its command, negated when in vain).

        ``wait`` > 0 (s) makes the driver wait, before each sample, up to that long for the
        answer to the previous status when it has not come yet: the loop then keeps exactly
        one sample of delay on a machine too loaded for real time, at the price of falling
        behind it (``waited_samples``, ``wait_time``). 0 is the real-time driver."""
        h, n = self.period, self.num_joints
        num = round(duration / h) + 1
        rows = {
            k: []
            for k in (
                "t",
                "q_ref",
                "q",
                "q_meas",
                "theta",
                "tau_m",
                "watchdog",
                "command_age",
                "status_wall",
                "waited",
            )
        }
        ctx, c = self.context, self.counters
        tau_prev = np.zeros(n)
        self.simulator.Initialize()
        start = deadline = time.perf_counter()
        for k in range(num):
            now = time.perf_counter()
            if now < deadline:
                time.sleep(deadline - now)
            elif now > deadline + h:  # more than a period late: real time is lost, and
                c.late_samples += 1  # the schedule restarts from now (no burst of samples)
                deadline = now
            deadline += h
            self._handle_pending()
            if stop():
                break
            t = k * h
            waited = 0.0
            if wait > 0 and k > 0:
                waited = self._wait_for_answer(utime_of(t - h), wait, stop)
            values = {name: port.Eval(ctx) for name, port in self._ports.items()}
            self._last_status_utime = utime_of(t)
            self.lcm.Publish(
                self.status_channel,
                encode_status(
                    self._last_status_utime,
                    values["q_meas"],
                    values["v_est"],
                    tau_prev,
                    values["tau_s"],
                ),
            )
            sent = time.perf_counter()
            c.statuses += 1
            events = len(self.watchdog.events)
            tau, engaged = self.watchdog.torque(t, self.latest, values["theta_dot"])
            for event in self.watchdog.events[events:]:
                report(event.describe())
            self._tau_port.FixValue(ctx, tau)
            age = math.nan if self.latest is None else t - self.latest.utime * 1e-6
            for name, value in (
                ("t", t),
                ("q_ref", self.reference(t)[:n].copy()),
                ("q", values["q"].copy()),
                ("q_meas", values["q_meas"].copy()),
                ("theta", values["theta"].copy()),
                ("tau_m", tau),
                ("watchdog", engaged),
                ("command_age", age),
                ("status_wall", sent),
                ("waited", waited),
            ):
                rows[name].append(value)
            tau_prev = tau
            if k + 1 < num:
                self.simulator.AdvanceTo((k + 1) * h)
        self.wall_time = time.perf_counter() - start
        return {name: np.asarray(v, dtype=float) for name, v in rows.items()}

    def summary(self, logs):
        """The run's counters and watchdog events, as a dict. Samples are counted from the
        first command on: ``samples_on_watchdog`` applied the safe behaviour,
        ``samples_with_late_command`` a command older than one period (held or watchdog)."""
        c = self.counters
        age = logs["command_age"]
        started = np.isfinite(age)
        on_watchdog = logs["watchdog"].astype(bool) & started
        applied = started & ~on_watchdog
        return {
            "statuses": c.statuses,
            "commands_received": c.received,
            "rejected": c.rejected,
            "rejections": c.rejections,
            "stale": c.stale,
            "late_samples": c.late_samples,
            "waited_samples": c.waited_samples,
            "wait_time_s": c.wait_time,
            "realtime_rate": float(logs["t"][-1] / self.wall_time)
            if logs["t"].size > 1 and self.wall_time > 0
            else None,
            "watchdog_timeout_ms": self.watchdog.config.timeout * 1e3,
            "watchdog_behaviour": self.watchdog.config.behaviour,
            "watchdog_events": [e.describe() for e in self.watchdog.events],
            "samples_on_watchdog": int(np.sum(on_watchdog)),
            "command_age_ms_median": float(np.median(age[applied]) * 1e3)
            if applied.any()
            else None,
            "samples_with_late_command": int(np.sum(started & (age > self.period * 1.001))),
        }
