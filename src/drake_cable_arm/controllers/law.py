"""What a control law and its gains need, and nothing that builds a Drake system: the plug-in
API (``ControllerSpec`` in ``controllers.spec``, ``ControlLaw`` and the gain checks here)
imports without ``pydrake.systems``.
"""

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import MAX_DELAY_SAMPLES, MAX_TDE_DELAY_S, check_scalar, joint_vector
from ..errors import ConfigError

__all__ = ["NON_NEGATIVE", "POSITIVE", "ControlLaw", "joint_gains", "validated_gains"]


@dataclass(frozen=True)
class ControlLaw:
    """One controller's law for one joint, a pure function of floats (so the same code runs
    in a real 1 kHz loop).

    ``law(g, e, e_d, qr_dd, z, h) -> (u, s, z_next)`` where g are the joint's gains (see
    ``joint_gains``), e = q_r - q and e_d = q_r_d - q_d at t_k, qr_dd the reference
    acceleration, z the tuple of the law's ``num_integrals`` integral states, h the sample
    period; it returns the TDE-free part u of tau_m = Mbar u + H_hat, the sliding variable s,
    and the integrals after this sample (the updated z_k, never the integrand: the law
    integrates). The full contract: docs/controllers.md, "The law's contract".
    """

    name: str
    law: Callable
    num_integrals: int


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
            values["L"] = check_scalar(
                f"{prefix}.L", value, low=0.0, high=MAX_TDE_DELAY_S, high_open=False
            )
        else:
            values[f.name] = joint_vector(f"{prefix}.{f.name}", value, num_joints, **limits[f.name])
    return type(gains)(**values)


def joint_gains(gains, i):
    """Joint i's gains: the same dataclass with every per-joint list replaced by its float."""
    values = {f.name: getattr(gains, f.name) for f in dataclasses.fields(gains)}
    return type(gains)(**{k: (float(v[i]) if np.ndim(v) else v) for k, v in values.items()})


def delay_samples(L, period, name="L"):
    """m = L / h, which must be a whole number of samples in [1, MAX_DELAY_SAMPLES] (refused
    otherwise, naming ``name``)."""
    check_scalar(name, L, low=0.0)
    m = round(L / period)
    if m > MAX_DELAY_SAMPLES:
        raise ConfigError(
            f"{name} = {L:g} s is {L / period:.3g} samples of period {period:g} s: at most "
            f"{MAX_DELAY_SAMPLES} (L in (0, {MAX_DELAY_SAMPLES * period:g}] s; the TDE holds "
            "2 L of samples)",
            path=name,
        )
    if m < 1 or not math.isclose(m * period, L, rel_tol=1e-9, abs_tol=1e-12):
        raise ConfigError(
            f"{name} = {L:g} s is not allowed: it must be a positive integer multiple "
            f"of the sample period {period:g} s (m h, m = 1, 2, ...)",
            path=name,
        )
    return m
