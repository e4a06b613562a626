"""The rejoin after a hold: the reference the controller tracks goes from the held arm back to
the scenario's along a path within a joint speed and acceleration limit, over a time computed
from the distance, so that the first command after a hold equals the hold torque (e = e_d = 0
and no reference acceleration) and the arm never races back to a moving reference.

At the restart t0 the arm is at q0 with speed v0 (the held arm's state). With tau = t - t0,
u = tau / T and the quintic smooth step sigma(u) = 10 u^3 - 15 u^4 + 6 u^5 (sigma, sigma' and
sigma'' zero at u = 0, and sigma = 1, sigma' = sigma'' = 0 at u = 1), the tracked reference is

    r(t) = sigma q_r(t) + (1 - sigma) h(tau),   h(tau) = q0 + v0 tau   (the held arm's path)
    r'   = sigma q_r_d + (1 - sigma) v0 + sigma' (q_r - h)
    r''  = sigma q_r_dd + 2 sigma' (q_r_d - v0) + sigma'' (q_r - h)

so r(t0) = q0, r'(t0) = v0, r''(t0) = 0, and r = q_r from t0 + T on.

``rejoin_time`` takes the shortest T (from ``MIN_TIME``, to within 10 %) for which r' and r''
sampled at 61 instants of [t0, t0 + T] stay within ``SAFETY`` (98 %) of the limits on every
joint, with the reference read from a table sampled once at the start (``RejoinLimits``: every
5 ms or finer over the scenario's duration and a minute more; a few ms per restart at most).
Beyond the table it uses bounds instead: with |sigma'| <= 1.875 / T, |sigma''| <= 5.7735 / T^2,
the reference's own peak speed V, acceleration A and span S, dq = |q0 - q_r(t0)|, w = |v0| and
D(T) = dq + min(V T, S) + w T, |r'| <= max(V, w) + 1.875 D / T and
|r''| <= A + 3.75 (V + w) / T + 5.7735 D / T^2. The duration grows with the distance.

The limits: per joint, the URDF's velocity limit where it gives one below the driver's own
safety bound (``limits.VELOCITY_LIMIT``, 50 rad/s; the packaged URDFs say 1e6, i.e. none),
else ``DEFAULT_SPEED``; the acceleration ``DEFAULT_ACCEL`` (URDF has no acceleration limit).
Either is raised to 1.5 times the reference's own peak where that is higher (a rejoin slower
than the reference could never catch it); ``--rejoin-speed`` / ``--rejoin-accel`` set them, and
must be above the reference's own peaks.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .limits import VELOCITY_LIMIT

DEFAULT_SPEED = 1.5  # rad/s per joint: 3 times the paper's reference peak (0.49 rad/s)
DEFAULT_ACCEL = 3.0  # rad/s^2 per joint: 5 times the paper's experiment reference (0.56)
REFERENCE_MARGIN = 1.5  # a default limit is at least this times the reference's own peak
MIN_TIME = 0.2  # s, the shortest rejoin
MAX_TIME = 60.0  # s, the longest (only a held arm moving fast could need more)
TABLE_STEP = 5e-3  # s between the reference table's samples (coarser for long runs)
TABLE_SIZE = 20001  # samples at most
SAFETY = 0.98  # of the limits, for what falls between the samples
SIGMA_D, SIGMA_DD = 1.875, 10.0 / math.sqrt(3.0)  # max sigma' T and |sigma''| T^2


@dataclass(frozen=True)
class RejoinLimits:
    """Per joint: the rejoin's speed and acceleration limits (rad/s, rad/s^2), where they came
    from, and the reference's own peak speed, acceleration and span (rad/s, rad/s^2, rad)."""

    speed: np.ndarray
    accel: np.ndarray
    ref_speed: np.ndarray
    ref_accel: np.ndarray
    ref_span: np.ndarray
    source: str = ""
    table_t: np.ndarray = None  # the reference table: times (M,), [q_r; q_r_d; q_r_dd] (M, 3n)
    table: np.ndarray = None

    def describe(self):
        fmt = ", ".join
        return (
            f"rejoin within [{fmt(f'{x:g}' for x in self.speed)}] rad/s and "
            f"[{fmt(f'{x:g}' for x in self.accel)}] rad/s^2 ({self.source})"
        )


def urdf_velocity_limits(urdf):
    """The URDF's joint velocity limits, rad/s, NaN where it gives none below
    ``VELOCITY_LIMIT`` (the packaged arm's 1e6 means none)."""
    from ..plant.arm_model import AddArmModel

    _, joints = AddArmModel(urdf=urdf)
    high = np.array([j.velocity_upper_limits()[0] for j in joints], dtype=float)
    return np.where(np.isfinite(high) & (high < VELOCITY_LIMIT), high, np.nan)


def rejoin_limits(reference, duration, num_joints, urdf_speed=None, speed=None, accel=None):
    """The RejoinLimits of the module docstring.

    Args:
        reference: ``f(t) -> [q_r; q_r_d; q_r_dd]`` (``runtime.ReferenceSampler``).
        duration: the scenario's, s: the table covers it and a minute more.
        num_joints: n.
        urdf_speed: the URDF's velocity limits (NaN: none), or None.
        speed, accel: ``--rejoin-speed`` / ``--rejoin-accel`` values (1 or n), or None.

    Raises:
        ConfigError: a given limit not above the reference's own peak (named, with both).
    """
    n = num_joints
    horizon = duration + MAX_TIME
    times = np.linspace(0.0, horizon, min(math.ceil(horizon / TABLE_STEP), TABLE_SIZE - 1) + 1)
    x = np.array([reference(t) for t in times])
    ref_speed = np.abs(x[:, n : 2 * n]).max(axis=0)
    ref_accel = np.abs(x[:, 2 * n :]).max(axis=0)
    ref_span = np.ptp(x[:, :n], axis=0)
    urdf = np.full(n, np.nan) if urdf_speed is None else np.asarray(urdf_speed, dtype=float)
    has_urdf = not np.isnan(urdf).all()
    defaults = {
        "speed": (
            np.where(np.isnan(urdf), DEFAULT_SPEED, urdf),
            "URDF's" if has_urdf else "default",
        ),
        "acceleration": (np.full(n, DEFAULT_ACCEL), "default"),
    }
    sources, limits = [], []
    for what, field, given, peak in (
        ("speed", "--rejoin-speed", speed, ref_speed),
        ("acceleration", "--rejoin-accel", accel, ref_accel),
    ):
        if given is None:
            default, source = defaults[what]
            limits.append(np.maximum(default, REFERENCE_MARGIN * peak))
            sources.append(f"{what}: the {source}")
            continue
        value = np.broadcast_to(np.asarray(given, dtype=float), (n,)).copy()
        bad = np.flatnonzero(value <= peak)
        if bad.size:
            i = bad[0]
            raise ConfigError(
                f"{field} = {value[i]:g} is not allowed for joint {i + 1}: the rejoin must be "
                f"faster than the reference's own peak {what}, {peak[i]:.4g} (the allowed "
                f"range is ({peak[i]:.4g}, inf))",
                path=field,
            )
        limits.append(value)
        sources.append(f"{what}: {field}")
    return RejoinLimits(*limits, ref_speed, ref_accel, ref_span, "; ".join(sources), times, x)


def rejoin_time(limits: RejoinLimits, t0, q0, v0):
    """The shortest rejoin time T in [MIN_TIME, MAX_TIME] (steps of 10 %) whose path (module
    docstring) stays within ``limits`` on every joint, from the held arm's q0 and v0 at t0;
    MAX_TIME if none does. The candidates are checked at once, in steps of 50 % and then of
    10 % (well under a millisecond on an idle machine)."""
    q0, v0 = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    n = q0.size
    speed, accel = SAFETY * limits.speed, SAFETY * limits.accel
    dq = np.abs(q0 - _table(limits, np.array([t0]))[0, :n])
    # No shorter T can do: the offset alone at the smooth step's peak rates.
    low = max(MIN_TIME, np.max(SIGMA_D * dq / speed), np.max(np.sqrt(SIGMA_DD * dq / accel)))
    if low >= MAX_TIME:
        return MAX_TIME
    coarse = _first_within(limits, t0, q0, v0, dq, low * 1.5 ** np.arange(16), speed, accel)
    if coarse is None:
        return MAX_TIME
    fine = coarse / 1.5 * 1.1 ** np.arange(1, 5)  # 10 % steps in the last coarse step
    fine = fine[(fine < coarse) & (fine >= low)]
    return _first_within(limits, t0, q0, v0, dq, np.r_[fine, coarse], speed, accel)


def _first_within(limits, t0, q0, v0, dq, T, speed, accel):
    """The first of the candidate times T (ascending) whose path is within the limits."""
    T = np.minimum(T, MAX_TIME)
    in_table = t0 + T <= limits.table_t[-1]
    ok = np.zeros(T.size, dtype=bool)
    ok[in_table] = _within(limits, t0, q0, v0, T[in_table], speed, accel)
    ok[~in_table] = _bounds_within(limits, dq, np.abs(v0), T[~in_table], speed, accel)
    return float(T[np.argmax(ok)]) if ok.any() else None


def _table(limits, times):
    """The reference at ``times`` (any shape), linearly interpolated in the (uniform) table:
    shape ``times.shape + (3n,)``."""
    t = limits.table_t
    x = np.clip((times - t[0]) / (t[1] - t[0]), 0.0, t.size - 1.000001)
    i = x.astype(int)
    f = (x - i)[..., None]
    return limits.table[i] * (1.0 - f) + limits.table[i + 1] * f


_U = np.linspace(0.0, 1.0, 61)[:, None]  # the instants u = tau / T checked


def _within(limits, t0, q0, v0, T, speed, accel):
    """Per candidate T (K,): the path sampled at the instants _U, within the limits."""
    n = q0.size
    T = T[:, None, None]
    tau = _U[None] * T  # (K, 101, 1)
    ref = _table(limits, t0 + tau[..., 0])  # (K, 101, 3n)
    s, ds, dds = (x[None] for x in _SIGMA)
    ds, dds = ds / T, dds / (T * T)
    q_r, v_r, a_r = ref[..., :n], ref[..., n : 2 * n], ref[..., 2 * n :]
    off = q_r - (q0 + v0 * tau)  # q_r - h
    r_d = s * v_r + (1 - s) * v0 + ds * off
    r_dd = s * a_r + 2 * ds * (v_r - v0) + dds * off
    return np.all(np.abs(r_d) <= speed, axis=(1, 2)) & np.all(np.abs(r_dd) <= accel, axis=(1, 2))


def _bounds_within(limits, dq, w, T, speed, accel):
    """Per candidate T (K,): the bounds of the module docstring within the limits."""
    V, A, S = limits.ref_speed, limits.ref_accel, limits.ref_span
    T = T[:, None]
    D = dq + np.minimum(V * T, S) + w * T
    top_speed = np.maximum(V, w) + SIGMA_D * D / T
    top_accel = A + 2 * SIGMA_D * (V + w) / T + SIGMA_DD * D / T**2
    return np.all(top_speed <= speed, axis=1) & np.all(top_accel <= accel, axis=1)


def smooth_step(u):
    """(sigma, dsigma/du, d2sigma/du2) of the quintic smooth step at u in [0, 1]."""
    return (
        u**3 * (10 - 15 * u + 6 * u * u),
        30 * u * u * (1 - u) ** 2,
        60 * u * (1 - u) * (1 - 2 * u),
    )


_SIGMA = smooth_step(_U)


class ReferenceBlend:
    """The rejoin reference of the module docstring.

    Args:
        t0: the restart time, s; q, v: the held arm's angles and speeds there.
        T: the rejoin time, s (``rejoin_time``).
    """

    def __init__(self, t0, q, v, T):
        self.t0, self.T = t0, T
        self.q0, self.v0 = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        self.n = self.q0.size

    def __call__(self, t, ref):
        """The tracked [r; r'; r''] at t, for the scenario's ref = [q_r; q_r_d; q_r_dd] at t
        (ref itself from t0 + T on)."""
        ref = np.asarray(ref, dtype=float)
        tau = t - self.t0
        if tau >= self.T:
            return ref
        n = self.n
        return np.concatenate(self.path(max(tau, 0.0), ref[:n], ref[n : 2 * n], ref[2 * n :]))

    def path(self, tau, q_r, v_r, a_r):
        """(r, r', r'') at tau in [0, T] (numbers or arrays broadcasting with the reference's
        q_r, v_r = q_r_d, a_r = q_r_dd)."""
        T = self.T
        s, ds, dds = smooth_step(tau / T)
        ds, dds = ds / T, dds / (T * T)
        h = self.q0 + self.v0 * tau
        return (
            s * q_r + (1 - s) * h,
            s * v_r + (1 - s) * self.v0 + ds * (q_r - h),
            s * a_r + 2 * ds * (v_r - self.v0) + dds * (q_r - h),
        )

    def active(self, t):
        return t - self.t0 < self.T
