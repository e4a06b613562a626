"""The controller process: a controller of the package (plug-ins included) answering every
status with a command, in one of two designs whose latency docs/hardware.md compares.

* ``direct`` (the default): a loop of our own. ``DrakeLcm.HandleSubscriptions`` blocks until a
  status arrives; its handler samples the reference at the status time, runs the controller's
  sample (``TdeStep``: ``controllers.tde.tde_step``, the function the TdeController's update
  calls, so the same numbers) and publishes the command at once.
* ``diagram``: Drake's own plumbing, ``LcmInterfaceSystem`` + ``LcmSubscriberSystem`` -> the
  TdeController -> ``LcmPublisherSystem``, run by a Simulator paced at real time. The
  controller samples on its own 1 kHz clock, set half a period after the driver's; LCM is
  polled only at simulator steps, so a status waits in the socket for the next one: a step
  ``POLL_LEAD`` before each sample (``LcmPoller``) takes it in, the sample at k h uses it, and
  the publisher sends the command ``POLL_LEAD`` after (a publish event at k h itself would see
  the state before that sample's update, one period old).

The TDE (7) uses the controller's own commanded history, as the in-process loop does, not the
torque the driver reports it applied (``joint_torque_commanded``, logged): with one sample of
loop delay the applied torque is tau_m,k-2, and eq. (7) fed with it diverges within 0.4 s on
the paper's simulation study (the commanded history holds it to the undelayed errors, and
stays within 1 % of them when 10 % of the commands arrive a sample late). Both record, per
status, its receipt and the command's publish time (``LatencyLog``).
"""

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import (
    LcmInterfaceSystem,
    LcmPublisherSystem,
    LcmSubscriberSystem,
    SerializerInterface,
)
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from ..controllers.tde import tde_step
from ..errors import SimulationDiverged
from ..scenario.sources import reference_factory
from .latency import LatencyLog
from .messages import (
    COMMAND_CHANNEL,
    STATUS_CHANNEL,
    MessageError,
    decode_status,
    encode_command,
)
from .runtime import ReferenceSampler

DESIGNS = ("direct", "diagram")
POLL_LEAD = 0.1  # design diagram: LCM poll and publish this fraction of h before/after samples


class TdeStep:
    """A TdeController's sample as a plain function with its memory: ``tau, s = step(t, q, v,
    reference)`` calls ``controllers.tde.tde_step``, the function the
    controller's discrete update runs, so the numbers are those of the simulated loop.

    Args:
        controller: a TdeController (``controllers.make_controller``).
    """

    def __init__(self, controller):
        self.params = controller.params
        self.memory = self.params.initial_memory()

    def __call__(self, t, q, v, reference):
        tau, s, _, self.memory = tde_step(
            self.params, self.memory, q.tolist(), v.tolist(), reference.tolist(), None, t
        )
        return tau, s


class _Record:
    """What a controller node saw: per answered status its time, measurements, reference and
    the command, and the latency log."""

    def __init__(self, period):
        self.latency = LatencyLog(period)
        self.rows = {k: [] for k in ("t", "q", "v", "q_ref", "tau_m", "s")}
        self.last_utime = None

    def check_order(self, utime):
        """False for a status not newer than the last answered (counted stale); counts the
        statuses skipped in between otherwise."""
        if self.last_utime is not None:
            if utime <= self.last_utime:
                self.latency.stale += 1
                return False
            step = self.latency.period * 1e6
            self.latency.skipped += max(round((utime - self.last_utime) / step) - 1, 0)
        self.last_utime = utime
        return True

    def add(self, t, q, v, q_ref, tau, s):
        for name, value in (
            ("t", t),
            ("q", q),
            ("v", v),
            ("q_ref", q_ref),
            ("tau_m", tau),
            ("s", s),
        ):
            self.rows[name].append(value)

    def arrays(self):
        out = {k: np.asarray(v, dtype=float) for k, v in self.rows.items()}
        out.update(self.latency.arrays())
        return out


class DirectControllerNode:
    """Design ``direct`` (see the module docstring).

    Args:
        scenario: gives the reference and the period h.
        controller: a TdeController (see ``TdeStep``).
        lcm: a DrakeLcm.
        num_joints: n.
    """

    def __init__(
        self,
        scenario,
        controller,
        lcm,
        num_joints,
        status_channel=STATUS_CHANNEL,
        command_channel=COMMAND_CHANNEL,
    ):
        self.lcm, self.n, self.period = lcm, num_joints, scenario.period
        self.step = TdeStep(controller)
        self.reference = ReferenceSampler(scenario.reference, num_joints)
        self.record = _Record(self.period)
        self.command_channel = command_channel
        self.first_receipt = None
        self.error = None
        self.on_first = lambda t: None  # called with the first status's time
        lcm.Subscribe(status_channel, self._on_status)

    def _on_status(self, data):
        receipt = time.perf_counter()
        if self.error is not None:
            return
        try:
            status = decode_status(data, self.n)
        except MessageError:
            self.record.latency.rejected += 1
            return
        if not self.record.check_order(status.utime):
            return
        t = status.t
        ref = self.reference(t)
        try:
            tau, s = self.step(t, status.q, status.v, ref)
        except SimulationDiverged as err:  # a handler must not raise: run() re-raises it
            self.error = err
            return
        self.lcm.Publish(self.command_channel, encode_command(status.utime, tau))
        publish = time.perf_counter()
        if self.first_receipt is None:
            self.first_receipt = receipt
            self.on_first(t)
        self.record.latency.add(t, receipt, publish)
        self.record.add(t, status.q, status.v, ref[: self.n].copy(), tau, s)

    def run(self, duration=None, stop=lambda: False):
        """Answers statuses until ``stop()``, or until ``duration`` s of wall clock have passed
        since the first status (None: no limit)."""
        while not stop():
            self.lcm.HandleSubscriptions(10)
            if self.error is not None:
                raise self.error
            if (
                duration is not None
                and self.first_receipt is not None
                and time.perf_counter() - self.first_receipt >= duration
            ):
                break


class _StatusSerializer(SerializerInterface):
    """Decodes statuses for the LcmSubscriberSystem with the bridge's checks: a bad message is
    counted and the previous one kept. (The subscriber deserializes in its update event, at
    a simulator step; ``DiagramControllerNode`` stamps arrival in a raw subscription.)"""

    def __init__(self, num_joints, record):
        SerializerInterface.__init__(self)
        self.n, self.record = num_joints, record

    def CreateDefaultValue(self):
        return AbstractValue.Make(None)

    def Deserialize(self, buffer, abstract_value):
        try:
            status = decode_status(buffer, self.n)
        except MessageError:
            self.record.latency.rejected += 1
            return
        abstract_value.set_value(status)

    def Serialize(self, abstract_value):
        raise NotImplementedError("statuses are only received")


class _CommandSerializer(SerializerInterface):
    """Encodes the command the LcmPublisherSystem publishes and records its publish time."""

    def __init__(self, node):
        SerializerInterface.__init__(self)
        self.node = node

    def CreateDefaultValue(self):
        return AbstractValue.Make(None)

    def Deserialize(self, buffer, abstract_value):
        raise NotImplementedError("commands are only sent")

    def Serialize(self, abstract_value):
        return self.node._serialize(abstract_value.get_value())


class StatusDecoder(LeafSystem):
    """The newest Status as vectors.

    ::

                  ┌───────────────┐
        status ──►│ StatusDecoder ├──► q, v, tau_applied (n each), utime (1: -1 before the
                  └───────────────┘    first status)
    """

    def __init__(self, num_joints):
        LeafSystem.__init__(self)
        n = num_joints
        self.status_port = self.DeclareAbstractInputPort("status", AbstractValue.Make(None))
        self.DeclareVectorOutputPort("q", n, lambda c, out: self._calc(c, out, "q"))
        self.DeclareVectorOutputPort("v", n, lambda c, out: self._calc(c, out, "v"))
        self.DeclareVectorOutputPort(
            "tau_applied", n, lambda c, out: self._calc(c, out, "tau_applied")
        )
        self.DeclareVectorOutputPort("utime", 1, self._calc_utime)
        self.n = n

    def _calc(self, context, output, name):
        status = self.status_port.Eval(context)
        output.SetFromVector(np.zeros(self.n) if status is None else getattr(status, name))

    def _calc_utime(self, context, output):
        status = self.status_port.Eval(context)
        output.SetFromVector([-1.0 if status is None else float(status.utime)])


class CommandEncoder(LeafSystem):
    """Pairs tau_m with the status it answers, for the publisher.

    ::

                 ┌────────────────┐
        tau_m ──►│                │
        utime ──►│ CommandEncoder ├──► command  ((utime, tau_m, s) for _CommandSerializer)
        s     ──►│                │
                 └────────────────┘
    """

    def __init__(self, num_joints):
        LeafSystem.__init__(self)
        self.tau_port = self.DeclareVectorInputPort("tau_m", num_joints)
        self.utime_port = self.DeclareVectorInputPort("utime", 1)
        self.s_port = self.DeclareVectorInputPort("s", num_joints)
        self.DeclareAbstractOutputPort("command", lambda: AbstractValue.Make(None), self._calc)

    def _calc(self, context, output):
        output.set_value(
            (
                int(self.utime_port.Eval(context)[0]),
                context.get_time(),
                self.tau_port.Eval(context).copy(),
                self.s_port.Eval(context).copy(),
            )
        )


class LcmPoller(LeafSystem):
    """No ports: a periodic publish event that does nothing, so that the Simulator ends a step
    (and LcmInterfaceSystem polls LCM) ``lead`` s before every sample k h."""

    def __init__(self, period, lead):
        LeafSystem.__init__(self)
        self.DeclarePeriodicPublishEvent(period, period - lead, lambda context: None)


class DiagramControllerNode:
    """Design ``diagram`` (see the module docstring); same arguments as DirectControllerNode.

    ::

        LcmInterfaceSystem
        LcmSubscriberSystem ─► StatusDecoder ─q,v─► controller ─tau_m,s─► CommandEncoder ─►
            (CABLE_ARM_STATUS)       └──────utime──────────────────────────────┘
        reference ──────────────────────────────► controller   LcmPublisherSystem (k h + lead)
        LcmPoller (k h - lead)
    """

    def __init__(
        self,
        scenario,
        controller,
        lcm,
        num_joints,
        status_channel=STATUS_CHANNEL,
        command_channel=COMMAND_CHANNEL,
    ):
        self.lcm, self.n, self.period = lcm, num_joints, scenario.period
        self.record = _Record(self.period)
        self.first_receipt = None
        self.on_first = lambda t: None
        builder = DiagramBuilder()
        interface = builder.AddSystem(LcmInterfaceSystem(lcm))
        self._statuses = _StatusSerializer(num_joints, self.record)
        sub = builder.AddSystem(LcmSubscriberSystem(status_channel, self._statuses, interface))
        self.receipts = {}  # utime -> (arrival time, Status), from the raw subscription
        lcm.Subscribe(status_channel, self._on_arrival)
        decoder = builder.AddSystem(StatusDecoder(num_joints))
        ref = reference_factory(scenario.reference)(builder, num_joints)
        ctrl = builder.AddSystem(controller)
        encoder = builder.AddSystem(CommandEncoder(num_joints))
        lead = POLL_LEAD * self.period
        builder.AddSystem(LcmPoller(self.period, lead))
        pub = builder.AddSystem(
            LcmPublisherSystem(
                command_channel,
                _CommandSerializer(self),
                interface,
                publish_period=self.period,
                publish_offset=lead,
            )
        )
        builder.Connect(sub.get_output_port(), decoder.GetInputPort("status"))
        state = builder.AddSystem(Multiplexer([num_joints, num_joints]))
        builder.Connect(decoder.GetOutputPort("q"), state.get_input_port(0))
        builder.Connect(decoder.GetOutputPort("v"), state.get_input_port(1))
        builder.Connect(state.get_output_port(), ctrl.GetInputPort("estimated_state"))
        desired = builder.AddSystem(Demultiplexer([2 * num_joints, num_joints]))
        builder.Connect(ref.get_output_port(0), desired.get_input_port())
        builder.Connect(desired.get_output_port(0), ctrl.GetInputPort("desired_state"))
        builder.Connect(desired.get_output_port(1), ctrl.GetInputPort("desired_acceleration"))
        builder.Connect(ctrl.GetOutputPort("control"), encoder.GetInputPort("tau_m"))
        builder.Connect(ctrl.GetOutputPort("s"), encoder.GetInputPort("s"))
        builder.Connect(decoder.GetOutputPort("utime"), encoder.GetInputPort("utime"))
        builder.Connect(encoder.GetOutputPort("command"), pub.get_input_port())
        self.diagram = builder.Build()
        self.diagram.set_name("controller_node")
        self._reference = ReferenceSampler(scenario.reference, num_joints)

    def _on_arrival(self, data):
        receipt = time.perf_counter()
        try:
            status = decode_status(data, self.n)
        except MessageError:
            return  # counted once, by _StatusSerializer
        self.receipts[status.utime] = (receipt, status)

    def _serialize(self, command):
        utime, _, tau, s = command
        data = encode_command(max(utime, 0), tau)
        received = self.receipts.pop(utime, None)
        for old in [u for u in self.receipts if u < utime]:
            del self.receipts[old]  # statuses no sample saw (counted as skipped)
        if utime < 0 or received is None or not self.record.check_order(utime):
            self.record.latency.repeated += 1 if utime >= 0 else 0
            return data  # no new status since the last sample: a repeat
        publish = time.perf_counter()
        receipt, status = received
        self.record.latency.add(status.t, receipt, publish)
        self.record.add(
            status.t, status.q, status.v, self._reference(status.t)[: self.n].copy(), tau, s
        )
        return data

    def run(self, duration=None, stop=lambda: False):
        """Waits for the first status, then runs the realtime Simulator in 50 ms pieces until
        ``stop()`` or ``duration`` s after the first status."""
        while not stop() and not self.receipts:
            self.lcm.HandleSubscriptions(10)
        if stop():
            return
        utime0, (receipt0, _) = next(iter(self.receipts.items()))
        self.first_receipt = receipt0
        self.on_first(utime0 * 1e-6)
        context = self.diagram.CreateDefaultContext()
        # Sample k h of this diagram half a period after the driver sent its status k h.
        h = self.period
        context.SetTime(utime0 * 1e-6 - 0.5 * h + (time.perf_counter() - receipt0))
        simulator = Simulator(self.diagram, context)
        simulator.set_target_realtime_rate(1.0)
        simulator.Initialize()
        end = None if duration is None else context.get_time() + duration
        while not stop() and (end is None or context.get_time() < end):
            simulator.AdvanceTo(
                context.get_time() + 0.05 if end is None else min(end, context.get_time() + 0.05)
            )
