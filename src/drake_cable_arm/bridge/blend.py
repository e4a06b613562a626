"""The bumpless restart of a controller: the reference it tracks is blended from where the arm
is held to the scenario's reference, so that the first command after a hold equals the hold
torque (e = e_d = 0 and no reference acceleration) and tracking is back when the blend ends.

At the restart time t0 the offsets are dq = q - q_r(t0), dv = v - q_r_d(t0), da = -q_r_dd(t0);
the quintic p(tau) takes them to zero with zero velocity and acceleration at tau = T:

    p(tau) = dq + dv tau + da tau^2 / 2 + c3 tau^3 + c4 tau^4 + c5 tau^5
    c3 = -(20 dq + 12 dv T + 3 da T^2) / (2 T^3)
    c4 =  (30 dq + 16 dv T + 3 da T^2) / (2 T^4)
    c5 = -(12 dq +  6 dv T +    da T^2) / (2 T^5)

and the controller tracks [q_r + p; q_r_d + p'; q_r_dd + p''] on [t0, t0 + T].
"""

import numpy as np

BLEND_TIME = 0.5  # s


def blend_coefficients(dq, dv, da, T):
    """The six coefficient arrays (c0 ... c5) of p (per joint)."""
    dq, dv, da = (np.asarray(x, dtype=float) for x in (dq, dv, da))
    c3 = -(20 * dq + 12 * dv * T + 3 * da * T**2) / (2 * T**3)
    c4 = (30 * dq + 16 * dv * T + 3 * da * T**2) / (2 * T**4)
    c5 = -(12 * dq + 6 * dv * T + da * T**2) / (2 * T**5)
    return np.array([dq, dv, da / 2, c3, c4, c5])


class ReferenceBlend:
    """The blended reference of the module docstring.

    Args:
        t0: the restart time, s; q, v: the arm there; ref0: [q_r; q_r_d; q_r_dd] at t0.
        T: the blend time, s.
    """

    def __init__(self, t0, q, v, ref0, T=BLEND_TIME):
        n = len(q)
        ref0 = np.asarray(ref0, dtype=float)
        self.t0, self.T, self.n = t0, T, n
        self.c = blend_coefficients(q - ref0[:n], v - ref0[n : 2 * n], -ref0[2 * n : 3 * n], T)

    def offsets(self, t):
        """(p, p', p'') at t (zeros outside [t0, t0 + T])."""
        tau = t - self.t0
        if not 0.0 <= tau <= self.T:
            return np.zeros((3, self.n))
        c = self.c
        powers = tau ** np.arange(6)
        p = powers @ c
        pd = (np.arange(1, 6) * powers[:5]) @ c[1:]
        pdd = (np.array([2, 6, 12, 20]) * powers[:4]) @ c[2:]
        return np.array([p, pd, pdd])

    def __call__(self, t, ref):
        """ref = [q_r; q_r_d; q_r_dd] at t, blended."""
        return np.asarray(ref, dtype=float) + self.offsets(t).reshape(-1)

    def active(self, t):
        return t - self.t0 <= self.T
