"""Time-delay estimation (TDE), paper eqs. (7)-(8), and the discrete 1 kHz controller LeafSystem
that all three controllers share.

    H_hat(t) = tau_m(t - L) - Mbar qdd_hat(t - L)                              (7)
    qdd_hat(t - L) = (q(t) - 2 q(t - L) + q(t - 2L)) / L^2  for t > T, else 0  (8)

Sampled at t_k = k h with L = m h: H_hat_k = tau_m,k-m - Mbar (q_k - 2 q_k-m + q_k-2m) / L^2,
and tau_m,j = 0 for j < 0. Each controller then is tau_m,k = Mbar u_k + H_hat_k with its own
u_k from a pure law (see ``ControlLaw``).
"""

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from .._validation import check_scalar, joint_vector
from ..errors import SimulationDiverged


def tde_acceleration(q_k, q_km, q_k2m, L, warmed_up):
    """Eq. (8) for one joint: the delayed acceleration estimate qdd_hat_k-m (0 in warm-up)."""
    if not warmed_up:
        return 0.0
    return (q_k - 2.0 * q_km + q_k2m) / (L * L)


def tde_estimate(tau_km, qdd_km, Mbar):
    """Eq. (7) for one joint: H_hat_k = tau_m,k-m - Mbar qdd_hat_k-m."""
    return tau_km - Mbar * qdd_km


POSITIVE = dict(low=0.0)
NON_NEGATIVE = dict(low=0.0, low_open=False)


def validated_gains(gains, prefix, num_joints, limits):
    """A copy of the gain dataclass ``gains`` with every per-joint field a float array of
    length ``num_joints``, each checked against ``limits[field]`` (keyword arguments of
    ``joint_vector``), and the delay L > 0 in seconds. Errors name ``prefix.field``."""
    values = {}
    for f in dataclasses.fields(gains):
        value = getattr(gains, f.name)
        if f.name == "L":
            values["L"] = check_scalar(f"{prefix}.L", value, low=0.0)
        else:
            values[f.name] = joint_vector(f"{prefix}.{f.name}", value, num_joints,
                                          **limits[f.name])
    return type(gains)(**values)


def joint_gains(gains, i):
    """Joint i's gains: the same dataclass with every per-joint list replaced by its float."""
    values = {f.name: getattr(gains, f.name) for f in dataclasses.fields(gains)}
    return type(gains)(**{k: (float(v[i]) if np.ndim(v) else v) for k, v in values.items()})


def delay_samples(L, period):
    """m = L / h, which must be a positive integer (refused otherwise)."""
    check_scalar("L", L, low=0.0)
    m = round(L / period)
    if m < 1 or not math.isclose(m * period, L, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"L = {L:g} s is not allowed: it must be a positive integer multiple "
                         f"of the sample period {period:g} s (m h, m = 1, 2, ...)")
    return m


@dataclass(frozen=True)
class ControlLaw:
    """One controller's law for one joint, a pure function of floats (so the same code runs
    in a real 1 kHz loop).

    ``law(g, e, e_d, qr_dd, z, h) -> (u, s, z_next)`` where g are the joint's gains (see
    ``joint_gains``), e = q_r - q and e_d = q_r_d - q_d at t_k, qr_dd the reference
    acceleration, z the tuple of the law's ``num_integrals`` integral states, h the sample
    period; it returns the TDE-free part u of tau_m = Mbar u + H_hat, the sliding variable s,
    and the integrals after this sample.
    """

    name: str
    law: Callable
    num_integrals: int


class TdeController(LeafSystem):
    """A discrete TDE controller, tau_m,k = Mbar u_k + H_hat_k, sampled every ``period``.

    ::

                       ┌───────────────┐
            q ────────►│               ├──► tau_m   (held between samples)
            v ────────►│ TdeController ├──► s       (sliding variable)
    reference ────────►│               ├──► H_hat   (TDE estimate, eq. 7)
                       └───────────────┘

    ``reference`` is [q_r; q_r_d; q_r_dd] (3n), as Drake's TrajectorySource gives with
    output_derivative_order=2. At t_k = k h (k = 0, 1, ...) one periodic discrete update
    samples the inputs and computes tau_m,k, which its state output port holds on
    [t_k, t_k+1). Every quantity the controller remembers is Drake discrete state, so a
    context fully describes it. Four groups: ``tau_m``, ``s``, ``H_hat`` (n each, the
    outputs) and the memory, [tau_hist | q_hist | z | k]; ``read_state(context, name)`` reads
    any of these parts:

    ======== =========================================================================
    name     contents
    ======== =========================================================================
    tau_m    tau_m,k (n)                     s       s_k (n)
    H_hat    H_hat_k (n)                     tau_hist  tau_m,k-1 ... tau_m,k-m (m n)
    q_hist   q_k-1 ... q_k-2m (2m n)         z       the law's integrals, joint by joint
    k        the number of samples taken so far
    ======== =========================================================================

    (History buffers hold the newest sample first, all joints of one sample together.)

    Integrals use the rectangle rule with the current sample included: z_k = z_k-1 + h f(s_k),
    and u_k uses z_k.

    Args:
        law: the ControlLaw.
        gains: its validated gains (with per-joint ``Mbar`` and the delay ``L`` in seconds).
        num_joints: n.
        period: the sample period h in seconds (1 ms by default).
        warmup: T of eq. (8) in seconds, >= 2 L; None for T = 2 L.
        divergence_limit: |e| in rad above which the run is stopped with the time and joint.
    """

    def __init__(self, law: ControlLaw, gains, num_joints, period=1e-3, warmup=None,
                 divergence_limit=2 * math.pi):
        LeafSystem.__init__(self)
        n = num_joints
        self.law, self.gains, self.num_joints = law, gains, n
        self.period = check_scalar("period", period, low=0.0)
        self.m = delay_samples(gains.L, self.period)
        L = self.m * self.period
        T = 2.0 * L if warmup is None else check_scalar("warmup", warmup, low=2.0 * L,
                                                        low_open=False)
        self.warmup = T
        # t_k > T  <=>  k > T / h; the tolerance keeps t_k = T on the warm-up side.
        self._warmup_samples = T / self.period * (1.0 + 1e-12)
        self.divergence_limit = check_scalar("divergence_limit", divergence_limit, low=0.0)
        self._joint_gains = [joint_gains(gains, i) for i in range(n)]
        self._Mbar = [jg.Mbar for jg in self._joint_gains]
        self._L = L

        self.q_port = self.DeclareVectorInputPort("q", n)
        self.v_port = self.DeclareVectorInputPort("v", n)
        self.reference_port = self.DeclareVectorInputPort("reference", 3 * n)
        # Outputs are whole groups (state output ports, no Python per evaluation); the
        # controller's memory is one group, read and written once per sample.
        self._group = {name: self.DeclareDiscreteState(BasicVector(np.zeros(n)))
                       for name in ("tau_m", "s", "H_hat")}
        mn, nz = self.m * n, law.num_integrals * n
        self._memory_layout = {"tau_hist": slice(0, mn), "q_hist": slice(mn, 3 * mn),
                               "z": slice(3 * mn, 3 * mn + nz),
                               "k": slice(3 * mn + nz, 3 * mn + nz + 1)}
        self._memory = self.DeclareDiscreteState(BasicVector(np.zeros(3 * mn + nz + 1)))
        for name in ("tau_m", "s", "H_hat"):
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
        n, m, nz = self.num_joints, self.m, self.law.num_integrals
        q = self.q_port.Eval(context).tolist()
        v = self.v_port.Eval(context).tolist()
        ref = self.reference_port.Eval(context).tolist()
        memory = context.get_discrete_state(self._memory).get_value().tolist()
        mn = m * n
        tau_hist, q_hist = memory[:mn], memory[mn:3 * mn]    # newest sample first
        z, k = memory[3 * mn:3 * mn + nz * n], memory[-1]
        warmed_up = k > self._warmup_samples
        law, h, L = self.law.law, self.period, self._L
        tau, s, H_hat, z_next = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * (nz * n)
        for i in range(n):
            e, e_d = ref[i] - q[i], ref[n + i] - v[i]
            if not abs(e) <= self.divergence_limit:  # also catches NaN
                raise SimulationDiverged(
                    f"simulation diverged at t = {context.get_time():.4f} s: joint {i + 1} "
                    f"error {e:.4g} rad exceeds {self.divergence_limit:.4g} rad")
            u, s[i], z_i = law(self._joint_gains[i], e, e_d, ref[2 * n + i],
                               z[i * nz:(i + 1) * nz], h)
            z_next[i * nz:(i + 1) * nz] = z_i
            qdd = tde_acceleration(q[i], q_hist[(m - 1) * n + i], q_hist[(2 * m - 1) * n + i],
                                   L, warmed_up)                             # (8)
            H_hat[i] = tde_estimate(tau_hist[(m - 1) * n + i], qdd, self._Mbar[i])  # (7)
            tau[i] = self._Mbar[i] * u + H_hat[i]

        g = self._group
        discrete_state.set_value(g["tau_m"], tau)
        discrete_state.set_value(g["s"], s)
        discrete_state.set_value(g["H_hat"], H_hat)
        discrete_state.set_value(self._memory, tau + tau_hist[:-n] + q + q_hist[:-n]
                                 + z_next + [k + 1.0])
        return EventStatus.Succeeded()
