"""Controller 2: TDE + linear sliding mode + standard super-twisting, paper eqs. (9)-(11)
(the controller of the paper's reference [45]).

    s_bar = e_d + eta1 e                                                       (10)
    tau_m = Mbar (q_r_dd + eta1 e_d + k1 sig(s_bar)^0.5 + k3 Int sgn(s_bar))
            + tau_m(t - L) - Mbar q_dd(t - L)                                  (9)

The paper uses the proposed controller's eta1, k1, k3, Mbar and L (section V-B).
"""

from dataclasses import dataclass, field
from typing import ClassVar

from .functions import sgn, sig
from .law import NON_NEGATIVE, POSITIVE, ControlLaw, validated_gains


@dataclass
class SmStaGains:
    """Gains of eqs. (9)-(11); defaults are the paper's simulation set."""

    eta1: list[float] = field(default_factory=lambda: [1.0])
    k1: list[float] = field(default_factory=lambda: [4.0])
    k3: list[float] = field(default_factory=lambda: [1.0])
    Mbar: list[float] = field(default_factory=lambda: [0.12])
    L: float = 1e-3

    LIMITS: ClassVar[dict] = dict(eta1=POSITIVE, k1=NON_NEGATIVE, k3=NON_NEGATIVE, Mbar=POSITIVE)

    def validated(self, num_joints):
        return validated_gains(self, "sm_sta", num_joints, self.LIMITS)


PRESETS = {
    "paper-simulation": SmStaGains(),
    "paper-experiment": SmStaGains(
        eta1=[3.0], k1=[1.2], k3=[0.15, 0.2], Mbar=[0.011, 0.012], L=2e-3
    ),
}


def sm_sta_law(g, e, e_d, qr_dd, z, h):
    """u of eq. (9) for one joint; z = (Int sgn(s_bar),), rectangle rule with the current
    sample included."""
    s = e_d + g.eta1 * e  # (10)
    int_sgn = z[0] + h * sgn(s)
    u = qr_dd + g.eta1 * e_d + g.k1 * sig(s, 0.5) + g.k3 * int_sgn  # (9), (11)
    return u, s, (int_sgn,)


LAW = ControlLaw("sm_sta", sm_sta_law, num_integrals=1)
