"""The cable drive of every joint as one LeafSystem evaluated in C++ (a SymbolicVectorSystem).

It holds the motor-cable dynamics (1), (3) and the link-side torque of (2) with friction; the
equations themselves are the functions of ``motor_cable``. (A stateless SymbolicVectorSystem
for friction alone is refused by Drake in a continuous diagram, and one system instead of two
also costs the integrator less per derivative evaluation.)
"""

import numpy as np
from pydrake.symbolic import MakeVectorVariable, tanh
from pydrake.systems.primitives import SymbolicVectorSystem

from .motor_cable import cable_torque, link_torque, motor_acceleration
from .params import FrictionParams, MotorCableParams


def drive_expressions(theta, theta_dot, q, v, tau_m, tau_d, motor, friction):
    """Symbolic (tau_s, theta_dd, tau_link) of eqs. (3), (1) and the link side of (2), from
    validated parameters; shared by MakeCableDrive and planar_2r.MakeClosedFormArm."""
    # Drake's symbolic arithmetic can leave the floating-point "invalid" flag raised, which
    # NumPy then reports on the next object-array operation; nothing here is NaN.
    with np.errstate(invalid="ignore"):
        tau_s = cable_torque(theta, theta_dot, q, v, motor.Ks, motor.Ds)
        theta_dd = motor_acceleration(theta_dot, tau_m, tau_s, motor.J, motor.Dm)
        tau_link = link_torque(
            tau_s, v, tau_d, friction.Fv, friction.Fc, friction.v_smooth, tanh=tanh
        )
    return tau_s, theta_dd, tau_link


def offset_state(variables, x0):
    """(the state variables, the expressions the equations use): with an initial state ``x0``
    other than zero, the system's state is the deviation xi = x - x0 (so that a default
    context, all zeros, holds x0) and the equations read x = x0 + xi; with x0 = 0 they read
    the state itself (the same expressions, bit for bit)."""
    x0 = np.zeros(len(variables)) if x0 is None else np.asarray(x0, dtype=float)
    if not np.any(x0):
        return variables, variables
    return variables, np.array([v + x for v, x in zip(variables, x0)])


def MakeCableDrive(
    motor: MotorCableParams, friction: FrictionParams, num_joints: int, initial_state=None
):
    """Returns the cable-drive system of ``num_joints`` joints; its default state is
    ``initial_state`` = [theta0; theta_dot0] (zero by default; see ``offset_state``).

    ::

                                 ┌─────────────┐
        [tau_m; q; v; tau_d] ───►│ cable_drive ├───► [theta; theta_dot; tau_s; tau_link]
                                 └─────────────┘

    Args:
        motor: J, Dm, Ks, Ds per joint (validated here).
        friction: Fv, Fc per joint and v_smooth (validated here).
        num_joints: n.

    Continuous state (2n): theta, theta_dot (motor angle and speed, joint side).
    Input (4n): tau_m, then the link state [q; v] in MultibodyPlant's order, then tau_d.
    Output (4n): theta, theta_dot, the cable torque tau_s of (3), and
    tau_link = tau_s - Fr(q_d) - tau_d, the generalized force that drives the links in (2).
    """
    m = motor.validated(num_joints)
    f = friction.validated(num_joints)
    n = num_joints
    state, x = offset_state(
        np.concatenate([MakeVectorVariable(n, "theta"), MakeVectorVariable(n, "theta_dot")]),
        initial_state,
    )
    theta, theta_dot = x[:n], x[n:]
    tau_m, q, v, tau_d = (MakeVectorVariable(n, name) for name in ("tau_m", "q", "v", "tau_d"))
    tau_s, theta_dd, tau_link = drive_expressions(theta, theta_dot, q, v, tau_m, tau_d, m, f)
    system = SymbolicVectorSystem(
        state=state,
        input=np.concatenate([tau_m, q, v, tau_d]),
        dynamics=np.concatenate([theta_dot, theta_dd]),
        output=np.concatenate([theta, theta_dot, tau_s, tau_link]),
    )
    system.set_name("cable_drive")
    return system
