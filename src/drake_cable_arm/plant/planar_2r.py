"""A closed-form link model of a planar two-revolute arm, identified from the MultibodyPlant.

For the arm of the model card (two revolute joints about +z, gravity in the plane, q = 0 along
+x) the link dynamics (2) have the classic form

    M(q) = [[a + 2 b cos q2, c + b cos q2], [c + b cos q2, c]]
    C(q, v) v = [-b sin q2 (2 v1 v2 + v2^2), b sin q2 v1^2]
    G(q) = [g1 cos q1 + g2 cos(q1 + q2), g2 cos(q1 + q2)]

``identify_planar_2r`` reads a, b, c, g1, g2 off the MultibodyPlant loaded from the URDF (so
the URDF stays the one source of the model, payload included) and then checks the closed form
against the plant at random states; any arm it does not fit exactly is refused.
``MakeClosedFormArm`` puts the links, eqs. (1), (3) and the friction into one
SymbolicVectorSystem: the same equations with less framework per derivative evaluation
(benchmarks/speed.py measures it).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.symbolic import MakeVectorVariable, cos, sin
from pydrake.systems.primitives import SymbolicVectorSystem

from ..errors import ConfigError
from .cable_drive import drive_expressions, offset_state


@dataclass(frozen=True)
class Planar2R:
    """The five inertial parameters of a planar 2R arm (kg m^2, and N m for g1, g2)."""

    a: float
    b: float
    c: float
    g1: float
    g2: float

    def mass_matrix(self, q, cos=np.cos):
        c2 = cos(q[1])
        return np.array(
            [[self.a + 2 * self.b * c2, self.c + self.b * c2], [self.c + self.b * c2, self.c]]
        )

    def bias(self, q, v, sin=np.sin):
        """C(q, v) v."""
        s2 = sin(q[1])
        return np.array([-self.b * s2 * (2 * v[0] * v[1] + v[1] * v[1]), self.b * s2 * v[0] * v[0]])

    def gravity(self, q, cos=np.cos):
        """G(q) as it appears on the left of eq. (2)."""
        c12 = cos(q[0] + q[1])
        return np.array([self.g1 * cos(q[0]) + self.g2 * c12, self.g2 * c12])

    def acceleration(self, q, v, tau, cos=np.cos, sin=np.sin):
        """q_dd = M^-1 (tau - C v - G), with the 2 x 2 inverse written out."""
        M = self.mass_matrix(q, cos)
        r = tau - self.bias(q, v, sin) - self.gravity(q, cos)
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        return np.array([M[1, 1] * r[0] - M[0, 1] * r[1], M[0, 0] * r[1] - M[1, 0] * r[0]]) / det


def identify_planar_2r(plant, num_checks=20, rtol=1e-9):
    """Planar2R of a finalized 2-DOF MultibodyPlant, verified at ``num_checks`` random states.

    Raises ValueError when the plant is not a planar 2R arm of the form above.
    """
    if plant.num_positions() != 2 or plant.num_velocities() != 2:
        raise ConfigError(
            f"link_model = 'closed_form' needs a 2-joint arm, this one has "
            f"{plant.num_positions()} positions",
            path="link_model",
        )
    context = plant.CreateDefaultContext()

    def mbp(q, v=(0.0, 0.0)):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        return (
            plant.CalcMassMatrix(context),
            plant.CalcBiasTerm(context),
            -plant.CalcGravityGeneralizedForces(context),
        )

    M0, _, G0 = mbp([0.0, 0.0])
    M90, _, _ = mbp([0.0, math.pi / 2])
    model = Planar2R(
        a=M90[0, 0], b=(M0[0, 0] - M90[0, 0]) / 2, c=M90[1, 1], g1=G0[0] - G0[1], g2=G0[1]
    )
    rng = np.random.default_rng(0)
    for _ in range(num_checks):
        q, v = rng.uniform(-math.pi, math.pi, 2), rng.uniform(-5, 5, 2)
        M, Cv, G = mbp(q, v)
        for name, ours, theirs in (
            ("M", model.mass_matrix(q), M),
            ("C v", model.bias(q, v), Cv),
            ("G", model.gravity(q), G),
        ):
            scale = max(1.0, float(np.max(np.abs(theirs))))
            if not np.allclose(ours, theirs, rtol=rtol, atol=rtol * scale):
                raise ConfigError(
                    f"link_model = 'closed_form' does not fit this URDF: {name} differs from "
                    f"the MultibodyPlant's at q = {q.round(3).tolist()} (it needs two revolute "
                    "joints about +z with gravity in the plane); use link_model: multibody",
                    path="link_model",
                )
    return model


def MakeClosedFormArm(model: Planar2R, motor, friction, initial_state=None):
    """The whole plant as one SymbolicVectorSystem, its default state ``initial_state`` =
    [q0; v0; theta0; theta_dot0] (zero by default; see ``cable_drive.offset_state``).

    ::

                        ┌──────────────────┐
        [tau_m; tau_d] ─►│ closed_form_arm  ├─► [q; v; theta; theta_dot; tau_s]
                        └──────────────────┘

    Args:
        model: the identified Planar2R.
        motor, friction: validated MotorCableParams and FrictionParams (2 joints).

    Continuous state: [q, v, theta, theta_dot] (8). The output depends on the state only (no
    direct feedthrough: a feedthrough controller closes no algebraic loop through it).
    """
    n = 2
    state, x = offset_state(
        np.concatenate([MakeVectorVariable(n, s) for s in ("q", "v", "theta", "theta_dot")]),
        initial_state,
    )
    q, v, theta, theta_dot = np.split(x, 4)
    tau_m, tau_d = MakeVectorVariable(n, "tau_m"), MakeVectorVariable(n, "tau_d")
    tau_s, theta_dd, tau_link = drive_expressions(
        theta, theta_dot, q, v, tau_m, tau_d, motor, friction
    )
    with np.errstate(invalid="ignore"):  # see cable_drive.drive_expressions
        q_dd = model.acceleration(q, v, tau_link, cos=cos, sin=sin)
    system = SymbolicVectorSystem(
        state=state,
        input=np.concatenate([tau_m, tau_d]),
        dynamics=np.concatenate([v, q_dd, theta_dot, theta_dd]),
        output=np.concatenate([q, v, theta, theta_dot, tau_s]),
    )
    system.set_name("closed_form_arm")
    return system
