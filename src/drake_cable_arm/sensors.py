"""The experiments' sensor model: quantising joint encoders and a backward-difference velocity.

The paper's robot reads E6B2-CWZ1X encoders of 0.045 degree resolution (8000 counts per
revolution) at 1 kHz and differentiates them numerically; it mentions low-pass filtering.
"""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.sensors import RotaryEncoders

from ._validation import check_scalar


def encoder_counts(resolution_deg):
    """Counts per revolution of an encoder of ``resolution_deg``; ValueError unless 360 /
    resolution is a whole number."""
    check_scalar("encoder_resolution_deg", resolution_deg, low=0.0, high=360.0,
                 high_open=False)
    counts = 360.0 / resolution_deg
    if abs(counts - round(counts)) > 1e-6 * counts:
        raise ValueError(f"encoder_resolution_deg = {resolution_deg:g} is not allowed: "
                         "360 / resolution must be a whole number of counts per revolution")
    return int(round(counts))


def backward_difference(q_k, q_prev, h):
    """q_d,k = (q_k - q_k-1) / h."""
    return (q_k - q_prev) / h


def low_pass_coefficient(cutoff_hz, h):
    """a of the first-order filter y_k = a y_k-1 + (1 - a) x_k (a = exp(-2 pi f_c h))."""
    return math.exp(-2.0 * math.pi * cutoff_hz * h)


class BackwardDifferenceVelocity(LeafSystem):
    """Velocity estimate from sampled angles, with an optional first-order low-pass.

    ::

                 ┌────────────────────────────┐
        q_meas ─►│ BackwardDifferenceVelocity ├─► v_est
                 └────────────────────────────┘

    At t_k the output is (q_k - q_k-1) / h (filtered: a y_k-1 + (1 - a) of that), computed
    from the input at t_k and the state, so a controller sampling at the same t_k sees the
    current estimate without an extra sample of delay. A periodic update then stores q_k and
    y_k. At k = 0 the estimate is zero (q_-1 := q_0).

    Args:
        num_joints: n.
        period: h, s.
        cutoff_hz: the low-pass cut-off frequency f_c in Hz, or None for no filter.
    """

    def __init__(self, num_joints, period=1e-3, cutoff_hz=None):
        LeafSystem.__init__(self)
        n = num_joints
        self.period = check_scalar("period", period, low=0.0)
        if cutoff_hz is None:
            self._a = 0.0
        else:
            check_scalar("velocity_cutoff_hz", cutoff_hz, low=0.0)
            self._a = low_pass_coefficient(cutoff_hz, self.period)
        self._q = self.DeclareVectorInputPort("q_meas", n)
        # [q_k-1 (n), y_k-1 (n), started (1)]
        self._state = self.DeclareDiscreteState(BasicVector(np.zeros(2 * n + 1)))
        self._v = self.DeclareVectorOutputPort("v_est", n, self._calc,
                                     prerequisites_of_calc={self.all_input_ports_ticket(),
                                                            self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self._n = n

    def _calc(self, context, output):
        n = self._n
        x = context.get_discrete_state(self._state).get_value()
        if x[2 * n] == 0.0:
            output.SetFromVector(np.zeros(n))
            return
        raw = backward_difference(self._q.Eval(context), x[:n], self.period)
        output.SetFromVector(self._a * x[n:2 * n] + (1.0 - self._a) * raw)

    def _update(self, context, discrete_state):
        # The output at t_k is cached from the controller's own sample of it.
        discrete_state.set_value(self._state, np.concatenate(
            [self._q.Eval(context), self._v.Eval(context), [1.0]]))


class EncoderSensor(Diagram):
    """Joint encoders (Drake RotaryEncoders) followed by BackwardDifferenceVelocity.

    ::

             ┌───────────────┐
        q ──►│ EncoderSensor ├──► q_meas  (quantised)
             │               ├──► v_est
             └───────────────┘

    Args:
        num_joints: n.
        resolution_deg: encoder resolution in degrees; 360 / resolution must be a whole
            number of counts per revolution (0.045 deg: 8000).
        period: the sample period of the velocity estimate, s.
        velocity_cutoff_hz: the optional low-pass cut-off, Hz (None: off).
    """

    def __init__(self, num_joints, resolution_deg=0.045, period=1e-3, velocity_cutoff_hz=None):
        Diagram.__init__(self)
        counts = encoder_counts(resolution_deg)
        builder = DiagramBuilder()
        encoders = builder.AddSystem(RotaryEncoders([counts] * num_joints))
        velocity = builder.AddSystem(
            BackwardDifferenceVelocity(num_joints, period, velocity_cutoff_hz))
        builder.Connect(encoders.get_output_port(), velocity.get_input_port())
        builder.ExportInput(encoders.get_input_port(), "q")
        builder.ExportOutput(encoders.get_output_port(), "q_meas")
        builder.ExportOutput(velocity.get_output_port(), "v_est")
        builder.BuildInto(self)
        self.set_name("encoders")
