"""A control law's output checked at the sample it appears: a law that raises, returns the
wrong kind of thing, or returns a control that is not finite or beyond any motor
(``TORQUE_BOUND``) stops the run with a ControllerError naming the controller, the time, the
joint and the inputs it was given, never blamed on the plant or the integrator.

``call_law`` is the one entry ``tde_step`` uses; its fast path (a tuple of two floats and a
tuple of floats, as the built-in laws return) costs two type tests per joint and sample.
"""

import math
import numbers

from ..errors import ControllerError
from ..yaml_files import excerpt

# |tau_m| beyond this is no torque a motor gives (N m): the law's output is absurd.
TORQUE_BOUND = 1e9


def controller_error(name, t, joint, what, e, e_d, qr_dd, z):
    """A ControllerError: controller ``name`` at ``t`` (s) on ``joint`` (0-based) did
    ``what``; the message lists the law's inputs."""
    inputs = {"e": e, "e_d": e_d, "qr_dd": qr_dd, "z": tuple(z)}
    given = ", ".join(
        f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = ({', '.join(f'{x:.6g}' for x in v)})"
        for k, v in inputs.items()
    )
    return ControllerError(
        f"controller {name} {what} at t = {t:.4f} s (joint {joint + 1}), given {given}: "
        "this is the controller's law, not the plant or the integrator",
        time=t,
        joint=joint + 1,
        controller=name,
        inputs=inputs,
        detail=what,
    )


def _real(x):
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def call_law(law, name, num_integrals, g, e, e_d, qr_dd, z, h, t, joint):
    """``law(g, e, e_d, qr_dd, z, h)`` as (u, s, z_next) with u, s floats and z_next a tuple
    of ``num_integrals`` floats, all finite; else a ControllerError (see the module)."""
    try:
        out = law(g, e, e_d, qr_dd, z, h)
    except Exception as err:  # noqa: BLE001 - any error inside a law is the law's
        first = str(err).splitlines()[0] if str(err) else ""
        raise controller_error(
            name,
            t,
            joint,
            f"raised {type(err).__name__}" + (f" ({first})" if first else ""),
            e,
            e_d,
            qr_dd,
            z,
        ) from err
    if type(out) is tuple and len(out) == 3:
        u, s, z_next = out
        if type(u) is float and type(s) is float and type(z_next) is tuple:
            if len(z_next) == num_integrals and math.isfinite(u + s + sum(z_next)):
                return out
    return _checked(out, name, num_integrals, e, e_d, qr_dd, z, t, joint)


def _checked(out, name, num_integrals, e, e_d, qr_dd, z, t, joint):
    def fail(what):
        return controller_error(name, t, joint, what, e, e_d, qr_dd, z)

    if not isinstance(out, (tuple, list)) or len(out) != 3:
        kind = f"{len(out)} values" if isinstance(out, (tuple, list)) else type(out).__name__
        raise fail(f"returned {kind} ({excerpt(out)}), not (u, s, integrals)")
    u, s, z_next = out
    for label, x in (("u", u), ("s", s)):
        if not _real(x):
            raise fail(f"returned {label} = {excerpt(x)} ({type(x).__name__}), not a number")
    if not isinstance(z_next, (tuple, list)) or not all(_real(x) for x in z_next):
        raise fail(f"returned integrals = {excerpt(z_next)}, not a tuple of numbers")
    if len(z_next) != num_integrals:
        raise fail(f"returned {len(z_next)} integrals but declares num_integrals = {num_integrals}")
    values = (float(u), float(s), *map(float, z_next))
    for label, x in zip(("u", "s", *(f"z[{k}]" for k in range(num_integrals))), values):
        if not math.isfinite(x):
            raise fail(f"returned a non-finite {label} = {x}")
    return values[0], values[1], values[2:]


def check_torque(name, tau, t, joint, e, e_d, qr_dd, z):
    """ControllerError unless tau_m (N m) is finite and within TORQUE_BOUND."""
    if not abs(tau) <= TORQUE_BOUND:
        raise controller_error(
            name,
            t,
            joint,
            f"output tau_m = {tau:.4g} N m ("
            + ("not finite" if not math.isfinite(tau) else f"beyond {TORQUE_BOUND:g} N m")
            + ")",
            e,
            e_d,
            qr_dd,
            z,
        )
