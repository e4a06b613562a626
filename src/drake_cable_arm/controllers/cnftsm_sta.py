"""The proposed controller: TDE + continuous NFTSM manifold + modified super-twisting,
paper eqs. (12)-(20).

    s = e_d + eta1 e + eta2 rho(e)                                              (12)
    rho(e)_i = sig(e_i)^alpha           if |e_i| >= mu_i                        (13)
             = l1 e_i + l2 sgn(e_i) e_i^2  otherwise
    l1 = (2 - alpha) mu^(alpha - 1),  l2 = (alpha - 1) mu^(alpha - 2)           (15), (16)
    rho_d(e)_i = alpha |e_i|^(alpha - 1) e_d,i  or  (l1 + 2 l2 |e_i|) e_d,i     (17)
    u = q_r_dd + eta1 e_d + eta2 rho_d + k1 sig(s)^0.5 + k2 s
        + k3 Int sgn(s) + k4 Int s                                              (19)
    tau_m = Mbar u + H_hat                                                      (20)

Eq. (13) also branches on s_bar_i = 0, which a sampled signal never hits exactly, and eq. (17)
writes alpha_1i for alpha_i (model card); both are dropped here.
"""

from dataclasses import dataclass, field
from typing import ClassVar

from .functions import sgn, sig
from .law import NON_NEGATIVE, POSITIVE, ControlLaw, validated_gains


@dataclass
class CnftsmStaGains:
    """Gains of eqs. (12)-(20); defaults are the paper's simulation set. Lists are per joint
    (one value means every joint)."""

    eta1: list[float] = field(default_factory=lambda: [1.0])
    eta2: list[float] = field(default_factory=lambda: [1.0])
    alpha: list[float] = field(default_factory=lambda: [0.8])
    mu: list[float] = field(default_factory=lambda: [0.1])
    k1: list[float] = field(default_factory=lambda: [4.0])
    k2: list[float] = field(default_factory=lambda: [0.1])
    k3: list[float] = field(default_factory=lambda: [1.0])
    k4: list[float] = field(default_factory=lambda: [2.0])
    Mbar: list[float] = field(default_factory=lambda: [0.12])
    L: float = 1e-3

    LIMITS: ClassVar[dict] = dict(
        eta1=POSITIVE,
        eta2=NON_NEGATIVE,
        alpha=dict(low=0.5, high=1.0),
        mu=POSITIVE,
        k1=NON_NEGATIVE,
        k2=NON_NEGATIVE,
        k3=NON_NEGATIVE,
        k4=NON_NEGATIVE,
        Mbar=POSITIVE,
    )

    def validated(self, num_joints):
        """Per-joint arrays, every value checked against the range the paper requires."""
        return validated_gains(self, "cnftsm_sta", num_joints, self.LIMITS)


PRESETS = {
    "paper-simulation": CnftsmStaGains(),
    "paper-experiment": CnftsmStaGains(
        eta1=[3.0],
        eta2=[2.0],
        alpha=[0.8],
        mu=[0.2, 0.1],
        k1=[1.2],
        k2=[0.35],
        k3=[0.15, 0.2],
        k4=[1.5],
        Mbar=[0.011, 0.012],
        L=2e-3,
    ),
}


def rho(e, alpha, mu):
    """Eq. (13) with (15)-(16): sig(e)^alpha outside |e| < mu, a quadratic inside."""
    if abs(e) >= mu:
        return sig(e, alpha)
    l1 = (2.0 - alpha) * mu ** (alpha - 1.0)  # (15)
    l2 = (alpha - 1.0) * mu ** (alpha - 2.0)  # (16)
    return l1 * e + l2 * sgn(e) * e * e


def rho_dot(e, e_d, alpha, mu):
    """Eq. (17): the time derivative of rho(e) along e_d."""
    if abs(e) >= mu:
        return alpha * abs(e) ** (alpha - 1.0) * e_d
    l1 = (2.0 - alpha) * mu ** (alpha - 1.0)
    l2 = (alpha - 1.0) * mu ** (alpha - 2.0)
    return (l1 + 2.0 * l2 * abs(e)) * e_d


def cnftsm_sta_law(g, e, e_d, qr_dd, z, h):
    """u of eq. (19) for one joint (g: that joint's gains, floats).

    z = (Int sgn(s), Int s), rectangle rule with the current sample included.
    """
    s = e_d + g.eta1 * e + g.eta2 * rho(e, g.alpha, g.mu)  # (12)
    int_sgn = z[0] + h * sgn(s)
    int_s = z[1] + h * s
    u = (
        qr_dd
        + g.eta1 * e_d
        + g.eta2 * rho_dot(e, e_d, g.alpha, g.mu)  # (19)
        + g.k1 * sig(s, 0.5)
        + g.k2 * s
        + g.k3 * int_sgn
        + g.k4 * int_s
    )
    return u, s, (int_sgn, int_s)


LAW = ControlLaw("cnftsm_sta", cnftsm_sta_law, num_integrals=2)
