"""The cable-driven plant, eqs. (1)-(3) of the model card, against closed-form dynamics.

These tests guard against a cable drive or a CableArmPlant that is wired or signed wrongly:
motor and link coupled through the wrong cable torque, friction or disturbance left out or of
the wrong sign, ports swapped or out of joint order, gravity off or reversed (checked at a
static equilibrium that only holds with the card's gravity), energy created by the coupling,
damping that does not dissipate, actuation clamped to the URDF effort limits, and bad
parameters accepted instead of refused with a message that names them.

Every expected number is computed here in closed form from the model card (the planar
2-link arm and eqs. 1-3 written out below); the package's own equation functions are never
the oracle. States, inputs and parameters are random with fixed seeds, velocities are kept
away from zero, and some link speeds lie inside the tanh width of the Coulomb friction.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from conftest import DM, DS, FC, FV, KS, V_SMOOTH, J, planar_2r
from drake_cable_arm.plant.cable_arm import CableArmPlant
from drake_cable_arm.plant.cable_drive import MakeCableDrive
from drake_cable_arm.plant.params import FrictionParams, MotorCableParams, PlantConfig

# ------------------------------------------------------------------------------------------
# Closed-form fixtures (the arm itself: conftest.planar_2r).


def _friction(v, Fv, Fc):
    return np.asarray(Fv) * v + np.asarray(Fc) * np.tanh(v / V_SMOOTH)


def _cable_torque(theta, theta_dot, q, v, Ks, Ds):
    return np.asarray(Ks) * (theta - q) + np.asarray(Ds) * (theta_dot - v)


def _coupled_derivatives(x, tau_m, tau_d, p):
    """x = [q; v; theta; theta_dot]; p: dict of the parameters. Returns (x_dot, tau_s) of
    M q_dd + C q_d + G + Fr + tau_d = tau_s,  J theta_dd + Dm theta_d = tau_m - tau_s."""
    q, v, theta, theta_dot = np.split(np.asarray(x, dtype=float), 4)
    M, Cv, G, _, _ = planar_2r(q, v, p["payload_mass"], p["gravity"])
    tau_s = _cable_torque(theta, theta_dot, q, v, p["Ks"], p["Ds"])
    q_dd = np.linalg.solve(M, tau_s - Cv - G - _friction(v, p["Fv"], p["Fc"]) - tau_d)
    theta_dd = (tau_m - tau_s - np.asarray(p["Dm"]) * theta_dot) / np.asarray(p["J"])
    return np.concatenate([v, q_dd, theta_dot, theta_dd]), tau_s


def _energy(x, p):
    """Links' kinetic energy + gravity potential + motor kinetic energy + cable spring."""
    q, v, theta, theta_dot = np.split(np.asarray(x, dtype=float), 4)
    M, _, _, V, _ = planar_2r(q, v, p["payload_mass"], p["gravity"])
    return (
        0.5 * v @ M @ v
        + V
        + 0.5 * np.asarray(p["J"]) @ theta_dot**2
        + 0.5 * np.asarray(p["Ks"]) @ (theta - q) ** 2
    )


def _card(**changes):
    """The model card's parameters (as a dict for the fixtures) with ``changes`` applied."""
    p = dict(J=J, Dm=DM, Ks=KS, Ds=DS, Fv=FV, Fc=FC, payload_mass=0.0, gravity=9.81)
    p.update(changes)
    return p


def _config(p):
    return PlantConfig(
        payload_mass=p["payload_mass"],
        gravity=p["gravity"],
        motor=MotorCableParams(
            J=list(p["J"]), Dm=list(p["Dm"]), Ks=list(p["Ks"]), Ds=list(p["Ds"])
        ),
        friction=FrictionParams(Fv=list(p["Fv"]), Fc=list(p["Fc"]), v_smooth=V_SMOOTH),
    )


def _random_parameters(rng, n):
    return dict(
        J=rng.uniform(0.05, 1.0, n),
        Dm=rng.uniform(0.01, 0.5, n),
        Ks=rng.uniform(1e3, 3e4, n),
        Ds=rng.uniform(1.0, 60.0, n),
        Fv=rng.uniform(0.1, 1.0, n),
        Fc=rng.uniform(0.1, 0.5, n),
    )


def _random_speeds(rng, n):
    """Link speeds away from zero; every other joint inside the tanh width (|v| < 2 v_smooth)."""
    sign = rng.choice([-1.0, 1.0], n)
    fast = rng.uniform(0.2, 3.0, n)
    slow = rng.uniform(0.1, 2.0, n) * V_SMOOTH
    is_slow = (np.arange(n) + rng.integers(2)) % 2 == 0
    return sign * np.where(is_slow, slow, fast)


def _random_state(rng, n=2):
    q = rng.uniform(-np.pi, np.pi, n)
    v = _random_speeds(rng, n)
    theta = q + rng.uniform(-0.02, 0.02, n)
    theta_dot = v + rng.uniform(-0.5, 0.5, n)
    return q, v, theta, theta_dot


# ------------------------------------------------------------------------------------------
# Cable drive (eqs. 1 and 3, and the link-side torque of 2), one LeafSystem.


@pytest.mark.parametrize("n", [1, 2, 3])
def test_cable_drive_matches_eqs_1_and_3(n):
    rng = np.random.default_rng(100 + n)
    p = _random_parameters(rng, n)
    drive = MakeCableDrive(
        MotorCableParams(J=list(p["J"]), Dm=list(p["Dm"]), Ks=list(p["Ks"]), Ds=list(p["Ds"])),
        FrictionParams(Fv=list(p["Fv"]), Fc=list(p["Fc"]), v_smooth=V_SMOOTH),
        n,
    )
    assert drive.num_input_ports() == 1 and drive.num_output_ports() == 1
    assert drive.get_input_port().size() == 4 * n
    assert drive.get_output_port().size() == 4 * n
    assert drive.num_continuous_states() == 2 * n
    context = drive.CreateDefaultContext()
    output = drive.AllocateOutput()
    for _ in range(10):
        q, v, theta, theta_dot = _random_state(rng, n)
        tau_m, tau_d = rng.uniform(-100, 100, n), rng.uniform(-5, 5, n)
        drive.get_input_port().FixValue(context, np.concatenate([tau_m, q, v, tau_d]))
        context.SetContinuousState(np.concatenate([theta, theta_dot]))

        tau_s = _cable_torque(theta, theta_dot, q, v, p["Ks"], p["Ds"])
        theta_dd = (tau_m - tau_s - p["Dm"] * theta_dot) / p["J"]
        tau_link = tau_s - _friction(v, p["Fv"], p["Fc"]) - tau_d
        assert_allclose(
            drive.EvalTimeDerivatives(context).CopyToVector(),
            np.concatenate([theta_dot, theta_dd]),
            rtol=1e-12,
            atol=1e-9,
        )
        expected = np.concatenate([theta, theta_dot, tau_s, tau_link])
        assert_allclose(drive.get_output_port().Eval(context), expected, rtol=1e-12, atol=1e-9)
        drive.CalcOutput(context, output)
        assert_allclose(output.get_vector_data(0).CopyToVector(), expected, rtol=1e-12, atol=1e-9)
        # Not by accident: friction and disturbance move tau_link well above the tolerance.
        assert np.all(np.abs(tau_link - tau_s) > 1e-3)


def test_cable_drive_refuses_wrong_joint_count():
    with pytest.raises(ValueError, match=r"motor\.J has 2 values .* but the arm has 3 joints"):
        MakeCableDrive(MotorCableParams(), FrictionParams(), 3)


# ------------------------------------------------------------------------------------------
# The whole plant.

_PLANT_CASES = {
    "card": _card(),
    "payload": _card(payload_mass=0.5),
    "random": _card(
        **_random_parameters(np.random.default_rng(7), 2), payload_mass=0.3, gravity=3.7
    ),
}


def _fixed_context(arm, tau_m, tau_d, context=None):
    context = context if context is not None else arm.CreateDefaultContext()
    arm.GetInputPort("actuation").FixValue(context, tau_m)
    arm.GetInputPort("tau_d").FixValue(context, tau_d)
    return context


@pytest.mark.parametrize("case", list(_PLANT_CASES))
def test_plant_derivatives_and_outputs_match_coupled_system(case):
    p = _PLANT_CASES[case]
    arm = CableArmPlant(_config(p))
    assert arm.num_joints == 2
    assert arm.GetInputPort("actuation").size() == 2 and arm.GetInputPort("tau_d").size() == 2
    rng = np.random.default_rng(sum(map(ord, case)))
    context = arm.CreateDefaultContext()
    for _ in range(10):
        q, v, theta, theta_dot = _random_state(rng)
        tau_m, tau_d = rng.uniform(-50, 50, 2), rng.uniform(-2, 2, 2)
        _fixed_context(arm, tau_m, tau_d, context)
        arm.SetInitialState(context, q=q, v=v, theta=theta, theta_dot=theta_dot)
        x = np.concatenate([q, v, theta, theta_dot])
        # The diagram's state is [q; v] of the links, then [theta; theta_dot] of the drive.
        assert_allclose(context.get_continuous_state_vector().CopyToVector(), x, rtol=0, atol=0)

        expected, tau_s = _coupled_derivatives(x, tau_m, tau_d, p)
        x_dot = arm.EvalTimeDerivatives(context).CopyToVector()
        assert_allclose(x_dot, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))

        for name, value in [
            ("q", q),
            ("v", v),
            ("theta", theta),
            ("theta_dot", theta_dot),
            ("tau_s", tau_s),
            ("state", np.concatenate([q, v])),
            ("drive_input", np.concatenate([tau_m, tau_d])),
        ]:
            assert_allclose(
                arm.GetOutputPort(name).Eval(context),
                value,
                rtol=1e-12,
                atol=1e-9,
                err_msg=name,
            )
    assert arm.num_output_ports() == 7


def test_plant_derivatives_feel_friction_and_disturbance():
    """tau_d and the tanh friction each change q_dd by exactly M^-1 times their torque."""
    arm = CableArmPlant()
    q, v = np.array([0.7, -0.4]), np.array([0.004, -1.5])  # joint 1 inside the tanh width
    theta, theta_dot = q + [0.003, -0.002], v + [0.2, 0.1]
    tau_d = np.array([0.8, -0.6])
    contexts = []
    for d in (np.zeros(2), tau_d):
        context = _fixed_context(arm, [3.0, -1.0], d)
        arm.SetInitialState(context, q=q, v=v, theta=theta, theta_dot=theta_dot)
        contexts.append(arm.EvalTimeDerivatives(context).CopyToVector())
    M, _, _, _, _ = planar_2r(q, v)
    assert_allclose(
        contexts[1][2:4] - contexts[0][2:4], -np.linalg.solve(M, tau_d), rtol=1e-8, atol=1e-9
    )
    frictionless = CableArmPlant(_config(_card(Fv=[0, 0], Fc=[0, 0])))
    context = _fixed_context(frictionless, [3.0, -1.0], np.zeros(2))
    frictionless.SetInitialState(context, q=q, v=v, theta=theta, theta_dot=theta_dot)
    free = frictionless.EvalTimeDerivatives(context).CopyToVector()
    assert_allclose(
        contexts[0][2:4] - free[2:4],
        -np.linalg.solve(M, _friction(v, FV, FC)),
        rtol=1e-8,
        atol=1e-9,
    )
    assert abs(_friction(v, FV, FC)[0]) > 0.1  # tanh(0.4) * 0.3: not saturated, not zero
    # Motor side does not see link friction or disturbance directly.
    assert_allclose(contexts[1][4:], contexts[0][4:], rtol=0, atol=0)


@pytest.mark.parametrize("case", ["card", "random"])
def test_power_balance(case):
    """dE/dt from the plant's derivatives equals input power minus dissipation (closed form):
    dE/dt = tau_m theta_d - tau_d q_d - Dm theta_d^2 - Ds (theta_d - q_d)^2 - q_d Fr(q_d)."""
    p = _PLANT_CASES[case]
    arm = CableArmPlant(_config(p))
    rng = np.random.default_rng(42)
    context = arm.CreateDefaultContext()
    for _ in range(5):
        q, v, theta, theta_dot = _random_state(rng)
        tau_m, tau_d = rng.uniform(-50, 50, 2), rng.uniform(-2, 2, 2)
        _fixed_context(arm, tau_m, tau_d, context)
        arm.SetInitialState(context, q=q, v=v, theta=theta, theta_dot=theta_dot)
        _, q_dd, _, theta_dd = np.split(arm.EvalTimeDerivatives(context).CopyToVector(), 4)
        M, _, G, _, dM = planar_2r(q, v, p["payload_mass"], p["gravity"])
        dE = (
            v @ M @ q_dd
            + 0.5 * v[1] * (v @ dM @ v)
            + G @ v
            + np.asarray(p["J"]) @ (theta_dot * theta_dd)
            + np.asarray(p["Ks"]) @ ((theta - q) * (theta_dot - v))
        )
        power = (
            tau_m @ theta_dot
            - tau_d @ v
            - np.asarray(p["Dm"]) @ theta_dot**2
            - np.asarray(p["Ds"]) @ (theta_dot - v) ** 2
            - v @ _friction(v, p["Fv"], p["Fc"])
        )
        scale = np.abs(tau_m @ theta_dot) + np.asarray(p["Ds"]) @ (theta_dot - v) ** 2
        assert_allclose(dE, power, rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize("q", [[0.6, -1.1], [-2.2, -0.6]])
def test_static_equilibrium_holds(q):
    """theta = q + Ks^-1 G(q), tau_m = G(q): at rest. Fails if gravity were off or reversed."""
    q = np.asarray(q)
    _, _, G, _, _ = planar_2r(q, np.zeros(2))
    assert np.all(np.abs(G) > 0.5)  # gravity matters at this q
    theta = q + G / np.asarray(KS)
    arm = CableArmPlant()
    simulator = Simulator(arm)
    # At the default accuracy (1e-4) the error-controlled steps alone wander a few 1e-9 rad.
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    context = simulator.get_mutable_context()
    _fixed_context(arm, G, np.zeros(2), context)
    arm.SetInitialState(context, q=q, v=np.zeros(2), theta=theta, theta_dot=np.zeros(2))
    assert_allclose(arm.EvalTimeDerivatives(context).CopyToVector(), np.zeros(8), rtol=0, atol=1e-9)
    assert_allclose(arm.GetOutputPort("tau_s").Eval(context), G, rtol=1e-9)
    simulator.AdvanceTo(1.0)
    assert_allclose(arm.GetOutputPort("q").Eval(context), q, rtol=0, atol=1e-9)
    assert_allclose(arm.GetOutputPort("theta").Eval(context), theta, rtol=0, atol=1e-9)


def _sample_energy(arm, p, x0, duration, simulator_config, dt=0.002):
    simulator = Simulator(arm)
    ApplySimulatorConfig(simulator_config, simulator)
    context = simulator.get_mutable_context()
    _fixed_context(arm, np.zeros(2), np.zeros(2), context)
    arm.SetInitialState(context, *np.split(np.asarray(x0), 4))
    energies, states = [_energy(x0, p)], [np.asarray(x0)]
    for t in np.arange(1, round(duration / dt) + 1) * dt:
        simulator.AdvanceTo(t)
        states.append(context.get_continuous_state_vector().CopyToVector())
        energies.append(_energy(states[-1], p))
    return np.array(energies), np.array(states)


# Displaced: the cables are stretched (about 1.1 J in the springs), the links move, and the
# arm is raised above y = 0 (about 1.7 J of gravity potential), so all forms of energy trade.
_X0 = np.array([0.4, -0.7, 0.5, -1.0, 0.41, -0.69, 0.0, 0.3])


def test_free_run_conserves_energy():
    p = _card(Dm=[0.0, 0.0], Ds=[0.0, 0.0], Fv=[0.0, 0.0], Fc=[0.0, 0.0])
    arm = CableArmPlant(_config(p))
    q0, _, theta0, _ = np.split(_X0, 4)
    assert 0.5 * np.asarray(KS) @ (theta0 - q0) ** 2 > 1.0
    assert planar_2r(q0, np.zeros(2))[3] > 1.0
    # Fixed-step RK5 at 50 us (the fastest cable mode has a period of about 8 ms): tighter
    # and faster here than error-controlled stepping at accuracy 1e-10.
    config = SimulatorConfig(
        integration_scheme="runge_kutta5", max_step_size=5e-5, use_error_control=False
    )
    energies, states = _sample_energy(arm, p, _X0, 2.0, config)
    assert_allclose(energies, energies[0], rtol=1e-7)
    # Not by accident: the energy really moves between its forms.
    cable = [0.5 * np.asarray(KS) @ (x[4:6] - x[:2]) ** 2 for x in states]
    gravity = [planar_2r(x[:2], x[2:4])[3] for x in states]
    assert np.ptp(cable) > 0.5 and np.ptp(gravity) > 1.0


def test_damped_run_loses_energy_monotonically():
    p = _card()
    arm = CableArmPlant(_config(p))
    config = SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-8, max_step_size=1e-3)
    energies, _ = _sample_energy(arm, p, _X0, 1.0, config)
    assert np.all(np.diff(energies) < 0.0), np.max(np.diff(energies))
    assert energies[-1] < energies[0] - 1.0


def test_actuation_is_not_clamped():
    """Torques far beyond the URDF effort limit (1e6 N m) act in full."""
    p = _card()
    arm = CableArmPlant()
    effort_limits = [
        arm.plant.get_joint_actuator(i).effort_limit() for i in arm.plant.GetJointActuatorIndices()
    ]
    assert_allclose(effort_limits, [1e6, 1e6])
    tau_m, tau_d = np.array([1e7, -1e7]), np.zeros(2)
    q, v = np.array([0.3, 0.5]), np.array([0.2, -0.1])
    theta = q + np.array([150.0, -300.0])  # tau_s = (3e6, -3e6) N m
    theta_dot = np.array([1.0, -2.0])
    context = _fixed_context(arm, tau_m, tau_d)
    arm.SetInitialState(context, q=q, v=v, theta=theta, theta_dot=theta_dot)
    x = np.concatenate([q, v, theta, theta_dot])
    expected, tau_s = _coupled_derivatives(x, tau_m, tau_d, p)
    assert np.all(np.abs(tau_s) > 2.9e6)
    assert_allclose(arm.GetOutputPort("tau_s").Eval(context), tau_s, rtol=1e-12)
    x_dot = arm.EvalTimeDerivatives(context).CopyToVector()
    assert_allclose(x_dot, expected, rtol=1e-9)
    # The motor sees all of tau_m: (1e7 - 3e6 - Dm theta_d) / J.
    assert_allclose(x_dot[6:8], (tau_m - tau_s - np.asarray(DM) * theta_dot) / J, rtol=1e-12)
    # A clamped tau_s (|tau| <= 1e6) would give link accelerations three times smaller.
    M = planar_2r(q, v)[0]
    assert np.linalg.norm(x_dot[2:4]) > 2.5 * np.linalg.norm(np.linalg.solve(M, [1e6, -1e6]))


def test_large_motor_torque_drives_links_through_the_cable_unclamped():
    """From rest, tau_m = 1e7 N m stretches the cable past the 1e6 N m effort limit within a
    few ms; the links then feel the whole cable torque."""
    p = _card()
    arm = CableArmPlant()
    simulator = Simulator(arm)
    ApplySimulatorConfig(
        SimulatorConfig(
            integration_scheme="runge_kutta3", max_step_size=1e-5, use_error_control=False
        ),
        simulator,
    )
    context = simulator.get_mutable_context()
    tau_m = np.array([1e7, 4e6])
    _fixed_context(arm, tau_m, np.zeros(2), context)
    arm.SetInitialState(context, q=[0.3, 0.5])
    simulator.AdvanceTo(0.005)
    x = context.get_continuous_state_vector().CopyToVector()
    expected, tau_s = _coupled_derivatives(x, tau_m, np.zeros(2), p)
    assert np.all(np.abs(tau_s) > 1.5e6)
    assert_allclose(arm.GetOutputPort("tau_s").Eval(context), tau_s, rtol=1e-9)
    assert_allclose(
        arm.EvalTimeDerivatives(context).CopyToVector(),
        expected,
        rtol=1e-9,
        atol=1e-9 * np.max(np.abs(expected)),
    )


def _plant_state(arm, context):
    """[q; v; theta; theta_dot] as the plant's outputs give them."""
    arm.GetInputPort("actuation").FixValue(context, np.zeros(arm.num_joints))
    arm.GetInputPort("tau_d").FixValue(context, np.zeros(arm.num_joints))
    names = ("q", "v", "theta", "theta_dot")
    return np.concatenate([arm.GetOutputPort(name).Eval(context) for name in names])


def test_default_context_holds_the_config_and_set_initial_state_applies_it():
    """A default context starts at the config's initial state (all four vectors; zero, the
    model card's start, by default); SetInitialState writes every one of them, or others."""
    x0 = np.array([0.5, -0.3, 0.2, -0.1, 0.5, -0.3, 0.0, 0.0])
    q0, v0, theta0, theta_dot0 = (list(x) for x in np.split(x0, 4))
    arm = CableArmPlant(PlantConfig(q0=q0, v0=v0, theta0=theta0, theta_dot0=theta_dot0))
    context = arm.CreateDefaultContext()
    assert_allclose(_plant_state(arm, context), x0, rtol=0, atol=0)
    arm.SetInitialState(context, q=[0.0, 0.0])
    assert_allclose(_plant_state(arm, context)[:2], [0.0, 0.0], rtol=0, atol=0)
    arm.SetInitialState(context)
    assert_allclose(_plant_state(arm, context), x0, rtol=0, atol=0)
    card = CableArmPlant(PlantConfig())
    assert_allclose(_plant_state(card, card.CreateDefaultContext()), np.zeros(8), atol=0)


# ------------------------------------------------------------------------------------------
# Bad input.


def _motor(**changes):
    return PlantConfig(motor=MotorCableParams(**changes))


def _friction_config(**changes):
    return PlantConfig(friction=FrictionParams(**changes))


@pytest.mark.parametrize(
    "config, message",
    [
        (_motor(J=[0.0, 0.2]), r"motor\.J\[0\] = 0 is outside the allowed range \(0, inf\)"),
        (_motor(J=[0.5, -0.2]), r"motor\.J\[1\] = -0\.2 is outside"),
        (_motor(Ks=[0.0, 1e4]), r"motor\.Ks\[0\] = 0 is outside the allowed range \(0, inf\)"),
        (_motor(Ks=[2e4, -1e4]), r"motor\.Ks\[1\] = -10000 is outside"),
        (
            _motor(Dm=[-0.1, 0.02]),
            r"motor\.Dm\[0\] = -0\.1 is outside the allowed range \[0, inf\)",
        ),
        (_motor(Ds=[50.0, -1.0]), r"motor\.Ds\[1\] = -1 is outside the allowed range \[0, inf\)"),
        (_friction_config(Fv=[-0.5, 0.3]), r"friction\.Fv\[0\] = -0\.5 is outside"),
        (_friction_config(Fc=[0.3, -0.2]), r"friction\.Fc\[1\] = -0\.2 is outside"),
        (_friction_config(v_smooth=0.0), r"friction\.v_smooth = 0 is outside"),
        (
            _motor(J=[0.5, 0.2, 0.1]),
            r"motor\.J has 3 values \[0\.5, 0\.2, 0\.1\] but the arm has 2 "
            r"joints",
        ),
        (_motor(Ks=[]), r"motor\.Ks has 0 values \[\] but the arm has 2 joints"),
        (_friction_config(Fc=[0.3, 0.2, 0.1]), r"friction\.Fc has 3 values .* 2 joints"),
        (_motor(Ds=[50.0, float("nan")]), r"motor\.Ds\[1\] = nan is not finite"),
        (PlantConfig(payload_mass=-0.5), r"payload_mass = -0\.5 is outside"),
        (
            PlantConfig(q0=[0.1, 0.2, 0.3]),
            r"q0 has 3 values \[0\.1, 0\.2, 0\.3\] but the arm has 2",
        ),
        (PlantConfig(theta_dot0=[0.1, 0.2, 0.3]), r"theta_dot0 has 3 values"),
    ],
    ids=[
        "J-zero",
        "J-negative",
        "Ks-zero",
        "Ks-negative",
        "Dm-negative",
        "Ds-negative",
        "Fv-negative",
        "Fc-negative",
        "v_smooth-zero",
        "J-too-long",
        "Ks-empty",
        "Fc-too-long",
        "Ds-nan",
        "payload-negative",
        "q0-too-long",
        "theta_dot0-too-long",
    ],
)
def test_bad_config_is_refused(config, message):
    with pytest.raises(ValueError, match=message):
        CableArmPlant(config)


def test_urdf_without_actuated_revolute_joints_is_refused(tmp_path):
    path = tmp_path / "slider.urdf"
    path.write_text("""<?xml version="1.0"?><robot name="slider"><link name="world"/>
      <link name="cart"><inertial><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <joint name="rail" type="prismatic"><parent link="world"/><child link="cart"/>
        <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="10"/></joint>
      <transmission type="SimpleTransmission" name="rail_cable"><actuator name="m"/>
        <joint name="rail"/><mechanicalReduction>1</mechanicalReduction></transmission>
      </robot>""")
    with pytest.raises(ValueError, match=r"joint 'rail' \(prismatic, actuated\) is not allowed"):
        CableArmPlant(PlantConfig(urdf=str(path)))


@pytest.mark.parametrize("name", ["q", "v", "theta", "theta_dot"])
def test_wrong_initial_state_length_is_refused(name):
    arm = CableArmPlant()
    context = arm.CreateDefaultContext()
    with pytest.raises(ValueError, match=rf"^{name} has shape \(3,\), expected \(2,\)"):
        arm.SetInitialState(context, **{name: [0.1, 0.2, 0.3]})


def test_initial_state_from_config():
    """The config's initial state is what SetInitialState writes when given nothing."""
    x0 = np.array([0.1, -0.2, 0.3, -0.4, 0.15, -0.25, 0.35, -0.45])
    q0, v0, theta0, theta_dot0 = (list(x) for x in np.split(x0, 4))
    arm = CableArmPlant(PlantConfig(q0=q0, v0=v0, theta0=theta0, theta_dot0=theta_dot0))
    context = arm.CreateDefaultContext()
    arm.SetInitialState(context, q=np.zeros(2), v=np.zeros(2))
    arm.SetInitialState(context)
    assert_allclose(_plant_state(arm, context), x0, rtol=0, atol=0)
