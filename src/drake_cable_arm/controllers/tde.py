"""Time-delay estimation (TDE), paper eqs. (7)-(8), and the discrete 1 kHz controller LeafSystem
that all three controllers share.

    H_hat(t) = tau_m(t - L) - Mbar qdd_hat(t - L)                              (7)
    qdd_hat(t - L) = (q(t) - 2 q(t - L) + q(t - 2L)) / L^2  for t > T, else 0  (8)

Sampled at t_k = k h with L = m h: H_hat_k = tau_m,k-m - Mbar (q_k - 2 q_k-m + q_k-2m) / L^2,
and tau_m,j = 0 for j < 0. Each controller then is tau_m,k = Mbar u_k + H_hat_k with its own
u_k from a pure law (see ``ControlLaw``).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from .._validation import check_scalar
from ..errors import SimulationDiverged
from . import law as _law
from .law import delay_samples
from .law_check import TORQUE_BOUND, call_law, check_torque

# The plug-in names that 0.2 exported from here live in drake_cable_arm.plugins; their old
# path keeps working, with a DeprecationWarning, for one minor version.
_MOVED_TO_PLUGINS = ("NON_NEGATIVE", "POSITIVE", "ControlLaw", "joint_gains", "validated_gains")


def __getattr__(name):
    if name in _MOVED_TO_PLUGINS:
        from ..plugins import moved

        return moved(__name__, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def tde_acceleration(q_k, q_km, q_k2m, L, warmed_up):
    """Eq. (8) for one joint: the delayed acceleration estimate qdd_hat_k-m (0 in warm-up)."""
    if not warmed_up:
        return 0.0
    return (q_k - 2.0 * q_km + q_k2m) / (L * L)


def tde_estimate(tau_km, qdd_km, Mbar):
    """Eq. (7) for one joint: H_hat_k = tau_m,k-m - Mbar qdd_hat_k-m."""
    return tau_km - Mbar * qdd_km


@dataclass(frozen=True)
class TdeStepParams:
    """What one TDE step needs, fixed once (``make_tde_step_params`` builds it): the law, its
    per-joint gains as floats, the delay L = m h, the warm-up and the optional filter.

    Attributes:
        law: the ControlLaw.
        joint_gains: one gains object per joint, floats (see ``joint_gains``).
        Mbar: Mbar per joint.
        num_joints: n.
        m: L / h, samples.
        period: h, s.
        L: m h, s.
        warmup: T of eq. (8), s.
        divergence_limit: |e| in rad above which the step raises SimulationDiverged.
        qdd_cutoff_hz: cut-off of the first-order low-pass on qdd_hat, Hz (None: off).
        qdd_filter: its coefficient a = exp(-2 pi f_c h) (None: off).
    """

    law: _law.ControlLaw
    joint_gains: tuple
    Mbar: tuple
    num_joints: int
    m: int
    period: float
    L: float
    warmup: float
    divergence_limit: float
    qdd_cutoff_hz: float | None = None
    qdd_filter: float | None = None

    @property
    def layout(self):
        """{part: slice} of the memory vector [tau_hist | q_hist | z | qdd_f | k]."""
        n, mn = self.num_joints, self.m * self.num_joints
        nz = self.law.num_integrals * n
        nf = 0 if self.qdd_filter is None else n
        return {
            "tau_hist": slice(0, mn),
            "q_hist": slice(mn, 3 * mn),
            "z": slice(3 * mn, 3 * mn + nz),
            "qdd_f": slice(3 * mn + nz, 3 * mn + nz + nf),
            "k": slice(3 * mn + nz + nf, 3 * mn + nz + nf + 1),
        }

    @property
    def memory_size(self):
        return self.layout["k"].stop

    def initial_memory(self):
        """The memory before the first sample: every history, integral and filter at zero."""
        return [0.0] * self.memory_size


def make_tde_step_params(
    law: _law.ControlLaw,
    gains,
    num_joints: int,
    period: float = 1e-3,
    warmup: float | None = None,
    divergence_limit: float = 2 * math.pi,
    qdd_cutoff_hz: float | None = None,
) -> TdeStepParams:
    """Checks the arguments and returns the TdeStepParams (see TdeController for their
    meaning); ``qdd_cutoff_hz`` turns on the low-pass on qdd_hat (None: off)."""
    period = check_scalar("period", period, low=0.0)
    m = delay_samples(gains.L, period)
    L = m * period
    T = 2.0 * L if warmup is None else check_scalar("warmup", warmup, low=2.0 * L, low_open=False)
    a = None
    if qdd_cutoff_hz is not None:
        qdd_cutoff_hz = check_scalar("qdd_cutoff_hz", qdd_cutoff_hz, low=0.0)
        a = math.exp(-2.0 * math.pi * qdd_cutoff_hz * period)
    per_joint = tuple(_law.joint_gains(gains, i) for i in range(num_joints))
    return TdeStepParams(
        law,
        per_joint,
        tuple(jg.Mbar for jg in per_joint),
        num_joints,
        m,
        period,
        L,
        T,
        check_scalar("divergence_limit", divergence_limit, low=0.0),
        qdd_cutoff_hz,
        a,
    )


def tde_step(p: TdeStepParams, memory, q, v, ref, tau_applied=None, t=0.0):
    """One sample t_k of tau_m,k = Mbar u_k + H_hat_k, on plain floats (no Drake): the law,
    eqs. (7)-(8), the warm-up, the integrals and the optional qdd_hat low-pass.

    The memory is [tau_hist | q_hist | z | qdd_f | k] (see TdeController's table):
    tau_hist = tau_m,k-1 ... tau_m,k-m and q_hist = q_k-1 ... q_k-2m, newest sample first,
    all joints of one sample together; z the law's integrals joint by joint; qdd_f the
    filtered qdd_hat_k-m-1 (only with the filter); k the samples taken so far.

    ``tau_applied`` is the torque the motor applied for the previous command tau_m,k-1 (after
    its torque limit); it replaces tau_m,k-1 at the head of tau_hist, so eq. (7) uses the
    applied history. None keeps the commanded one (the same numbers when nothing limits the
    torque).

    Integrals use the rectangle rule with the current sample included: z_k = z_k-1 + h f(s_k),
    and u_k uses z_k. The filter is y_k = a y_k-1 + (1 - a) qdd_hat_k-m, a = exp(-2 pi f_c h),
    and (7) then uses y_k; it rests at 0 through the warm-up.

    Args:
        p: the TdeStepParams.
        memory: the memory before this sample (a list of p.memory_size floats).
        q, v: measured angles and velocities at t_k (n floats each).
        ref: [q_r; q_r_d; q_r_dd] at t_k (3n floats).
        tau_applied: n floats, or None.
        t: t_k in s, for the divergence message only.

    Returns:
        (tau_m, s, H_hat, memory after this sample), lists of floats.

    Raises:
        SimulationDiverged: |q_r - q| of a joint exceeds p.divergence_limit (or is NaN), or
            its velocity error is not finite (time and joint as attributes).
        ControllerError: the law raised, returned something else than (u, s, integrals)
            of finite numbers, or a tau_m beyond law_check.TORQUE_BOUND (not finite
            included): named with the controller, the time, the joint and its inputs.
    """
    n, m, nz = p.num_joints, p.m, p.law.num_integrals
    mn = m * n
    tau_hist, q_hist = memory[:mn], memory[mn : 3 * mn]  # newest sample first
    if tau_applied is not None:
        tau_hist = list(tau_applied) + tau_hist[n:]
    z, k = memory[3 * mn : 3 * mn + nz * n], memory[-1]
    a = p.qdd_filter
    qdd_f = memory[3 * mn + nz * n : -1] if a is not None else []
    warmed_up = k > p.warmup / p.period * (1.0 + 1e-12)  # t_k > T; t_k = T is warm-up
    law, h, L, Mbar, gains = p.law.law, p.period, p.L, p.Mbar, p.joint_gains
    tau, s, H_hat, z_next = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * (nz * n)
    for i in range(n):
        e, e_d = ref[i] - q[i], ref[n + i] - v[i]
        if not abs(e) <= p.divergence_limit or not math.isfinite(e_d):  # also catches NaN
            what = (
                f"velocity error {e_d}"
                if abs(e) <= p.divergence_limit
                else f"error {e:.4g} rad exceeds {p.divergence_limit:.4g} rad"
            )
            raise SimulationDiverged(
                f"simulation diverged at t = {t:.4f} s: joint {i + 1} {what}",
                time=t,
                joint=i + 1,
                detail=f"joint {i + 1} {what}",
            )
        z_i = z[i * nz : (i + 1) * nz]
        u, s[i], z_i = call_law(law, p.law.name, nz, gains[i], e, e_d, ref[2 * n + i], z_i, h, t, i)
        z_next[i * nz : (i + 1) * nz] = z_i
        qdd = tde_acceleration(
            q[i], q_hist[(m - 1) * n + i], q_hist[(2 * m - 1) * n + i], L, warmed_up
        )  # (8)
        if a is not None:
            qdd = qdd_f[i] = a * qdd_f[i] + (1.0 - a) * qdd
        H_hat[i] = tde_estimate(tau_hist[(m - 1) * n + i], qdd, Mbar[i])  # (7)
        tau[i] = Mbar[i] * u + H_hat[i]
        if not abs(tau[i]) <= TORQUE_BOUND:
            check_torque(p.law.name, tau[i], t, i, e, e_d, ref[2 * n + i], z_i)
    return (tau, s, H_hat, tau + tau_hist[:-n] + q + q_hist[:-n] + z_next + qdd_f + [k + 1.0])


class TdeController(LeafSystem):
    """A discrete TDE controller, tau_m,k = Mbar u_k + H_hat_k, sampled every ``period``.

    ::

                              ┌───────────────┐
           estimated_state ──►│               ├──► control (tau_m, held between samples)
             desired_state ──►│               ├──► s       (sliding variable)
      desired_acceleration ──►│ TdeController ├──► H_hat   (TDE estimate, eq. 7)
               tau_applied ┄┄►│               ├──► tau_m   (the same as control)
                              └───────────────┘

    The ports are named as Drake's own controllers name theirs (PidController,
    InverseDynamicsController), so either swaps in for a TDE controller by port names alone:
    ``estimated_state`` is the measured [q; v] (2n), ``desired_state`` the reference
    [q_r; q_r_d] (2n), ``desired_acceleration`` q_r_dd (n), and ``control`` the motor torque
    tau_m (n). A TrajectorySource with output_derivative_order=1 gives a desired_state.
    ``tau_applied`` (n, only with ``tau_applied_input=True``) is the torque the motors applied
    for each command, after their limit: eq. (7) then uses it instead of the commanded history
    (the closed loop feeds it the clamped command: the loop delay stays unknown to the
    controller, as on a real computer); ``loop.closed_loop.BuildClosedLoop`` connects it when
    the controller declares it.

    At t_k = k h (k = 0, 1, ...) one periodic discrete update samples the inputs and computes
    tau_m,k with ``tde_step`` (the same pure function a real-time loop calls), and its state
    output port holds it on [t_k, t_k+1). Every quantity the controller remembers is Drake
    discrete state, so a context fully describes it. Four groups: ``tau_m``, ``s``, ``H_hat``
    (n each, the outputs) and the memory, [tau_hist | q_hist | z | qdd_f | k];
    ``read_state(context, name)`` reads any of these parts:

    ======== =========================================================================
    name     contents
    ======== =========================================================================
    tau_m    tau_m,k (n)                     s       s_k (n)
    H_hat    H_hat_k (n)                     tau_hist  tau_m,k-1 ... tau_m,k-m (m n)
    q_hist   q_k-1 ... q_k-2m (2m n)         z       the law's integrals, joint by joint
    qdd_f    filtered qdd_hat (n; empty      k       the number of samples taken so far
             without the filter)
    ======== =========================================================================

    (History buffers hold the newest sample first, all joints of one sample together; with
    tau_applied, entries after the first of tau_hist are the applied torques.)

    Args:
        law: the ControlLaw.
        gains: its validated gains (with per-joint ``Mbar`` and the delay ``L`` in seconds).
        num_joints: n.
        period: the sample period h in seconds (1 ms by default).
        warmup: T of eq. (8) in seconds, >= 2 L; None for T = 2 L.
        divergence_limit: |e| in rad above which the run is stopped with the time and joint.
        qdd_cutoff_hz: cut-off of an optional first-order low-pass on qdd_hat in Hz (the
            paper's remedy for noise in (8)); None: off.
        tau_applied_input: declare the ``tau_applied`` input port (it must then be connected).
    """

    def __init__(
        self,
        law: _law.ControlLaw,
        gains,
        num_joints,
        period=1e-3,
        warmup=None,
        divergence_limit=2 * math.pi,
        qdd_cutoff_hz=None,
        tau_applied_input=False,
    ):
        LeafSystem.__init__(self)
        n = num_joints
        self.params = make_tde_step_params(
            law, gains, n, period, warmup, divergence_limit, qdd_cutoff_hz
        )
        self.law, self.gains, self.num_joints = law, gains, n
        self.period, self.m, self.warmup = self.params.period, self.params.m, self.params.warmup
        self.divergence_limit = self.params.divergence_limit

        self.estimated_state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.desired_state_port = self.DeclareVectorInputPort("desired_state", 2 * n)
        self.desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", n)
        self.tau_applied_port = (
            self.DeclareVectorInputPort("tau_applied", n) if tau_applied_input else None
        )
        # Outputs are whole groups (state output ports, no Python per evaluation); the
        # controller's memory is one group, read and written once per sample.
        self._group = {
            name: self.DeclareDiscreteState(BasicVector(np.zeros(n)))
            for name in ("tau_m", "s", "H_hat")
        }
        self._memory_layout = self.params.layout
        self._memory = self.DeclareDiscreteState(BasicVector(self.params.initial_memory()))
        self.DeclareStateOutputPort("control", self._group["tau_m"])
        for name in ("s", "H_hat", "tau_m"):
            self.DeclareStateOutputPort(name, self._group[name])
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.set_name(law.name)

    def read_state(self, context, name):
        """A copy of the named part of the discrete state (see the table above)."""
        if name in self._group:
            return context.get_discrete_state(self._group[name]).get_value().copy()
        part = self._memory_layout[name]  # KeyError for an unknown name
        return context.get_discrete_state(self._memory).get_value()[part].copy()

    def _update(self, context, discrete_state):
        applied, n = self.tau_applied_port, self.num_joints
        x = self.estimated_state_port.Eval(context).tolist()
        ref = self.desired_state_port.Eval(context).tolist()
        ref += self.desired_acceleration_port.Eval(context).tolist()
        tau, s, H_hat, memory = tde_step(
            self.params,
            context.get_discrete_state(self._memory).get_value().tolist(),
            x[:n],
            x[n:],
            ref,
            None if applied is None else applied.Eval(context).tolist(),
            context.get_time(),
        )
        g = self._group
        discrete_state.set_value(g["tau_m"], tau)
        discrete_state.set_value(g["s"], s)
        discrete_state.set_value(g["H_hat"], H_hat)
        discrete_state.set_value(self._memory, memory)
        return EventStatus.Succeeded()
