"""Controller 3: TDE + nonsingular fast terminal sliding mode with a fast-TSM reaching law,
paper eqs. (34)-(35) (the controller of the paper's reference [42]).

    s = e + c1 sig(e)^psi + c2 sig(e_d)^gamma                                   (35)*
    u = q_r_dd + (c2 gamma)^-1 [(1 + c1 psi |e|^(psi - 1)) sig(e_d)^(2 - gamma)
                                + K1 sig(s)^beta + K2 s]                        (34)
    tau_m = Mbar u + H_hat

* The paper prints sig(e)^gamma in (35); the law (34) needs the classic NFTSM with
  sig(e_d)^gamma, 1 < gamma < 2, psi > gamma (model card). That correction is used here.
"""

from dataclasses import dataclass, field
from typing import ClassVar

from ..errors import ConfigError
from .functions import sig
from .law import NON_NEGATIVE, POSITIVE, ControlLaw, validated_gains


@dataclass
class NftsmFastGains:
    """Gains of eqs. (34)-(35); defaults are the paper's simulation set."""

    c1: list[float] = field(default_factory=lambda: [1.0])
    c2: list[float] = field(default_factory=lambda: [1.0])
    psi: list[float] = field(default_factory=lambda: [1.3])
    gamma: list[float] = field(default_factory=lambda: [1.25])
    K1: list[float] = field(default_factory=lambda: [4.0])
    K2: list[float] = field(default_factory=lambda: [1.0])
    beta: list[float] = field(default_factory=lambda: [0.5])
    Mbar: list[float] = field(default_factory=lambda: [0.12])
    L: float = 1e-3

    LIMITS: ClassVar[dict] = dict(
        c1=NON_NEGATIVE,
        c2=POSITIVE,
        psi=POSITIVE,
        gamma=dict(low=1.0, high=2.0),
        K1=NON_NEGATIVE,
        K2=NON_NEGATIVE,
        beta=dict(low=0.0, high=1.0),
        Mbar=POSITIVE,
    )

    def validated(self, num_joints):
        g = validated_gains(self, "nftsm_fast", num_joints, self.LIMITS)
        for i, (p, gm) in enumerate(zip(g.psi, g.gamma, strict=True)):
            if not p > gm:
                raise ConfigError(
                    f"nftsm_fast.psi[{i}] = {p:g} is outside the allowed range "
                    f"(gamma = {gm:g}, inf): eq. (35) needs psi > gamma",
                    path=f"nftsm_fast.psi[{i}]",
                )
        return g


PRESETS = {
    "paper-simulation": NftsmFastGains(),
    "paper-experiment": NftsmFastGains(
        c1=[1.7],
        c2=[0.5],
        psi=[1.8],
        gamma=[1.25],
        K1=[4.0],
        K2=[1.0],
        beta=[0.5],
        Mbar=[0.011, 0.012],
        L=2e-3,
    ),
}


def nftsm_fast_law(g, e, e_d, qr_dd, z, h):
    """u of eq. (34) for one joint, on the manifold (35) as corrected; no integral state."""
    s = e + g.c1 * sig(e, g.psi) + g.c2 * sig(e_d, g.gamma)  # (35), corrected
    u = qr_dd + (
        (1.0 + g.c1 * g.psi * abs(e) ** (g.psi - 1.0))  # (34)
        * sig(e_d, 2.0 - g.gamma)
        + g.K1 * sig(s, g.beta)
        + g.K2 * s
    ) / (g.c2 * g.gamma)
    return u, s, ()


LAW = ControlLaw("nftsm_fast", nftsm_fast_law, num_integrals=0)
