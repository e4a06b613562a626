"""The spatial 3-joint arm (models/cable_arm_3dof.urdf) and its scenario three-joint-demo.

These tests guard against a 3-joint model that is wrong in its numbers or frames (a link mass,
centre of mass or inertia, a joint axis or sign, the world weld that puts base z up against
gravity), a mass matrix that is not symmetric positive definite, a plant that creates or loses
energy without damping, a link model chosen wrongly (the closed form applied to an arm it does
not fit, or not applied where it fits), motor and friction lists of one value that do not
broadcast or lists of the wrong length that are accepted, a scenario's URDF path resolved from
the current directory instead of the scenario file's folder, and a closed loop that does not
hold the 3-joint arm on its reference.

Every expected number is computed here by hand from the URDF's numbers (written out below);
the package's own dynamics are never the oracle.
"""

import os
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from drake_cable_arm.controllers import CONTROLLERS
from drake_cable_arm.loop.simulate import run_scenario
from drake_cable_arm.plant.arm_model import AddArmModel
from drake_cable_arm.plant.cable_arm import CableArmPlant
from drake_cable_arm.plant.params import FrictionParams, MotorCableParams, PlantConfig
from drake_cable_arm.scenario import load_scenario, resolve_run

URDF = os.path.join(os.path.dirname(__file__), os.pardir, "models", "cable_arm_3dof.urdf")
G = 9.81
# Upper arm and forearm: mass, length, centre of mass, axial and transverse inertia (solid
# cylinders of radius 0.03 m and 0.025 m); the turret's inertia about the yaw axis.
M_U, L_U, C_U, A_U, B_U = 2.5, 0.30, 0.15, 2.5 * 0.03**2 / 2, 2.5 * (3 * 0.03**2 + 0.09) / 12
M_F, C_F, A_F, B_F = 1.2, 0.125, 1.2 * 0.025**2 / 2, 1.2 * (3 * 0.025**2 + 0.0625) / 12
I_TURRET_Z = 3.0 * 0.06**2 / 2


def _by_hand(q):
    """M(q) and G(q) (left side of eq. 2) of the yaw-pitch-pitch arm, from the URDF numbers.

    Both pitch joints turn about the horizontal base -y, so the arm stays in the vertical plane
    through the yaw axis: no yaw-pitch coupling, and the yaw inertia is each link's inertia
    about the vertical (axial A sin^2 + transverse B cos^2 of its pitch) plus m r^2.
    """
    _, q2, q3 = q
    c2, c23, s2, s23, c3 = np.cos(q2), np.cos(q2 + q3), np.sin(q2), np.sin(q2 + q3), np.cos(q3)
    r_u, r_f = C_U * c2, L_U * c2 + C_F * c23  # horizontal distances of the centres of mass
    m11 = (
        I_TURRET_Z
        + A_U * s2**2
        + B_U * c2**2
        + M_U * r_u**2
        + A_F * s23**2
        + B_F * c23**2
        + M_F * r_f**2
    )
    m33 = B_F + M_F * C_F**2
    m23 = m33 + M_F * L_U * C_F * c3
    m22 = B_U + M_U * C_U**2 + B_F + M_F * (L_U**2 + C_F**2 + 2 * L_U * C_F * c3)
    M = np.array([[m11, 0, 0], [0, m22, m23], [0, m23, m33]])
    grav = G * np.array([0.0, M_U * C_U * c2 + M_F * (L_U * c2 + C_F * c23), M_F * C_F * c23])
    return M, grav


POSES = [(0.0, 0.0, 0.0), (0.7, 0.5, -1.1), (-2.0, -0.4, 2.3), (1.3, 1.5707963, 0.0)]


@pytest.fixture(scope="module")
def links():
    plant, joints = AddArmModel(urdf=URDF)
    return plant, plant.CreateDefaultContext()


@pytest.mark.parametrize("q", POSES)
def test_gravity_and_mass_matrix_match_the_urdf_numbers(links, q):
    plant, context = links
    plant.SetPositions(context, q)
    M, grav = _by_hand(q)
    assert_allclose(-plant.CalcGravityGeneralizedForces(context), grav, rtol=1e-12, atol=1e-12)
    assert_allclose(plant.CalcMassMatrix(context), M, rtol=1e-12, atol=1e-14)


def test_mass_matrix_is_symmetric_positive_definite(links):
    plant, context = links
    rng = np.random.default_rng(3)
    for _ in range(20):
        plant.SetPositions(context, rng.uniform(-np.pi, np.pi, 3))
        M = plant.CalcMassMatrix(context)
        assert_allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 1e-3  # no near-zero inertia (stiff mode)


def test_tip_frame_and_joint_axes(links):
    """q = 0: the arm horizontal along x at shoulder height 0.12 m (world y up); yaw by 90 deg
    swings it onto world -z; shoulder +90 deg points it up."""
    plant, context = links
    tip = plant.GetFrameByName("tip")

    def tip_at(q):
        plant.SetPositions(context, q)
        return tip.CalcPoseInWorld(context).translation()

    assert_allclose(tip_at([0, 0, 0]), [0.55, 0.12, 0.0], atol=1e-12)
    assert_allclose(tip_at([np.pi / 2, 0, 0]), [0.0, 0.12, -0.55], atol=1e-12)
    assert_allclose(tip_at([0, np.pi / 2, 0]), [0.0, 0.67, 0.0], atol=1e-12)
    assert_allclose(tip_at([0, 0, np.pi / 2]), [0.30, 0.37, 0.0], atol=1e-12)


def _energy(arm, context, J, Ks):
    plant_context = arm.plant.GetMyContextFromRoot(context)
    x = context.get_continuous_state_vector().CopyToVector()
    q, theta, theta_dot = x[:3], x[6:9], x[9:12]
    return (
        arm.plant.CalcKineticEnergy(plant_context)
        + arm.plant.CalcPotentialEnergy(plant_context)
        + 0.5 * J @ theta_dot**2
        + 0.5 * Ks @ (theta - q) ** 2
    )


def test_free_run_without_damping_conserves_energy():
    J, Ks = np.array([0.5, 0.5, 0.2]), np.array([2e4, 2e4, 1e4])
    config = PlantConfig(
        urdf=URDF,
        motor=MotorCableParams(J=list(J), Dm=[0.0], Ks=list(Ks), Ds=[0.0]),
        friction=FrictionParams(Fv=[0.0], Fc=[0.0]),
    )
    arm = CableArmPlant(config)
    assert arm.link_model == "multibody"
    simulator = Simulator(arm)
    ApplySimulatorConfig(
        SimulatorConfig(
            integration_scheme="runge_kutta5", max_step_size=5e-5, use_error_control=False
        ),
        simulator,
    )
    context = simulator.get_mutable_context()
    arm.GetInputPort("actuation").FixValue(context, np.zeros(3))
    arm.GetInputPort("tau_d").FixValue(context, np.zeros(3))
    q0 = np.array([0.3, 0.6, -0.9])
    arm.SetInitialState(
        context, q=q0, v=[2.0, -1.0, 1.5], theta=q0 + [0.01, -0.01, 0.02], theta_dot=[0.0, 0.5, 0.0]
    )
    energies, q = [_energy(arm, context, J, Ks)], []
    for t in np.arange(1, 201) * 2.5e-3:
        simulator.AdvanceTo(t)
        energies.append(_energy(arm, context, J, Ks))
        q.append(context.get_continuous_state_vector().CopyToVector()[:3])
    assert_allclose(energies, energies[0], rtol=1e-8)
    assert np.ptp(np.array(q), axis=0).min() > 0.3  # every joint really moved


def test_link_model_auto_picks_closed_form_only_where_it_fits():
    assert CableArmPlant(PlantConfig()).link_model == "closed_form"  # the planar 2R arm
    three = CableArmPlant(
        PlantConfig(
            urdf=URDF,
            motor=MotorCableParams(J=[0.5], Dm=[0.1], Ks=[2e4], Ds=[50.0]),
            friction=FrictionParams(Fv=[0.5], Fc=[0.3]),
        )
    )
    assert three.link_model == "multibody" and three.num_joints == 3
    with pytest.raises(ValueError, match="link_model = 'closed_form' needs a 2-joint arm"):
        CableArmPlant(
            PlantConfig(
                urdf=URDF,
                link_model="closed_form",
                motor=MotorCableParams(J=[0.5], Dm=[0.1], Ks=[2e4], Ds=[50.0]),
                friction=FrictionParams(Fv=[0.5], Fc=[0.3]),
            )
        )


@pytest.mark.parametrize("num_joints", [1, 3, 5])
def test_one_value_lists_broadcast_to_any_joint_count(num_joints):
    motor = MotorCableParams(J=[0.3], Dm=[0.0], Ks=[1e4], Ds=[20.0]).validated(num_joints)
    friction = FrictionParams(Fv=[0.4], Fc=[0.1]).validated(num_joints)
    for value, expected in (
        (motor.J, 0.3),
        (motor.Ks, 1e4),
        (motor.Ds, 20.0),
        (friction.Fv, 0.4),
        (friction.Fc, 0.1),
    ):
        assert_allclose(value, np.full(num_joints, expected), rtol=0)


@pytest.mark.parametrize(
    "params, field",
    [
        (MotorCableParams(J=[0.5, 0.2], Dm=[0.1], Ks=[2e4], Ds=[50.0]), "motor.J"),
        (MotorCableParams(J=[0.5], Dm=[0.1], Ks=[2e4, 1e4, 1e4, 1e4], Ds=[50.0]), "motor.Ks"),
        (FrictionParams(Fv=[0.5], Fc=[0.3, 0.2]), "friction.Fc"),
    ],
)
def test_lists_of_the_wrong_length_are_refused(params, field):
    with pytest.raises(
        ValueError, match=rf"^plant\.{field} has \d values .* but the arm has 3 joints"
    ):
        params.validated(3)


def test_the_default_two_joint_lists_are_refused_on_the_three_joint_arm():
    with pytest.raises(ValueError, match="motor.J has 2 values"):
        CableArmPlant(PlantConfig(urdf=URDF))


def test_scenario_urdf_resolves_from_the_scenario_folder(tmp_path, monkeypatch):
    folder = tmp_path / "study"
    (folder / "arms").mkdir(parents=True)
    shutil.copy(URDF, folder / "arms" / "my_arm.urdf")
    (folder / "my.yaml").write_text(
        "name: my\nplant:\n  urdf: arms/my_arm.urdf\n  motor: {J: [0.5], Dm: [0.1], "
        "Ks: [2.0e4], Ds: [50.0]}\n  friction: {Fv: [0.5], Fc: [0.3]}\n"
    )
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    scenario = load_scenario("study/my.yaml")
    assert scenario.plant.urdf == str(folder / "arms" / "my_arm.urdf")
    assert CableArmPlant(scenario.plant).num_joints == 3
    builtin = load_scenario("three-joint-demo")
    assert os.path.samefile(builtin.plant.urdf, URDF)


# Measured over 1 s (the gravity sag of the start and the first part of the quintic), deg:
# max |e| per joint. The bounds are 1.5x these.
MEASURED_MAX_ERROR_DEG = {
    "cnftsm_sta": (0.0016, 0.27, 0.011),
    "sm_sta": (0.0027, 0.31, 0.012),
    "nftsm_fast": (0.0094, 0.46, 0.025),
}


@pytest.mark.parametrize("controller", list(MEASURED_MAX_ERROR_DEG))
def test_three_joint_demo_closed_loop_stays_on_its_reference(controller):
    assert controller in CONTROLLERS
    scenario = load_scenario("three-joint-demo")
    result = run_scenario(resolve_run(scenario, controller, duration=1.0))
    e = np.degrees(np.abs(result.logs["q_ref"] - result.logs["q"]))
    assert result.logs["q"].shape[1] == 3
    assert np.all(e.max(axis=0) < 1.5 * np.array(MEASURED_MAX_ERROR_DEG[controller]))
    # Not by accident: the reference really moves every joint and the controller works.
    assert np.all(np.degrees(np.ptp(result.logs["q_ref"], axis=0)) > 3.0)
    assert np.all(np.abs(result.logs["tau_m"]).max(axis=0) > 0.1)


def test_gain_lists_broadcast_and_a_two_joint_list_is_refused_on_three_joints():
    from drake_cable_arm.controllers import make_controller

    ctrl = make_controller("cnftsm_sta", "paper-simulation", num_joints=3)  # one value each
    assert (
        ctrl.GetOutputPort("control").size() == 3
        and ctrl.GetInputPort("estimated_state").size() == 6
    )
    with pytest.raises(
        ValueError,
        match=r"cnftsm_sta\.mu has 2 values .* but the arm has 3 "
        r"joints",
    ):
        make_controller("cnftsm_sta", "paper-experiment", num_joints=3)  # mu = (0.2, 0.1)
