"""The link model (2) as loaded from the URDF, against the closed-form planar 2-link arm.

These tests guard against a URDF or ``AddArmModel`` that silently drifts from the model card
(docs/model.md, "Plant"): wrong masses, centres of mass or inertias, a joint axis or
zero configuration other than "both links along +x", q2 absolute instead of relative,
gravity missing, of the wrong sign or along the wrong axis, a payload that is not a point
mass at the tip, and bad input that is accepted instead of refused with a message that
names it. Every expected number is computed here, in closed form, from the card's values;
nothing of the package's own equations is used as the oracle. All states are non-zero
(non-zero velocities, configurations away from symmetry) and drawn from fixed seeds.
"""

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from conftest import GRAVITY, L1, L2, planar_2r
from drake_cable_arm.plant.arm_model import AddArmModel

_NUM_STATES = 20


def _random_states(seed):
    rng = np.random.default_rng(seed)
    for _ in range(_NUM_STATES):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(0.3, 3.0, 2) * rng.choice([-1.0, 1.0], 2)  # never near zero
        yield q, v


@pytest.mark.parametrize("payload_mass", [0.0, 0.5])
def test_dynamics_match_closed_form(payload_mass):
    plant, joints = AddArmModel(payload_mass=payload_mass)
    assert [j.name() for j in joints] == ["joint1", "joint2"]
    assert [j.velocity_start() for j in joints] == [0, 1]
    assert plant.num_positions() == plant.num_velocities() == 2
    context = plant.CreateDefaultContext()
    sizes = []
    for q, v in _random_states(seed=1234 + int(10 * payload_mass)):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        M, Cv, G = planar_2r(q, v, payload_mass)[:3]
        assert_allclose(plant.CalcMassMatrix(context), M, rtol=0, atol=1e-9)
        assert_allclose(plant.CalcBiasTerm(context), Cv, rtol=0, atol=1e-9)
        # Drake returns the generalized force of gravity, tau_g = -G(q).
        assert_allclose(plant.CalcGravityGeneralizedForces(context), -G, rtol=0, atol=1e-9)
        sizes.append([np.linalg.norm(Cv), np.linalg.norm(G), abs(M[0, 1])])
    # Cannot pass by accident: the states exercise every term at a size far above 1e-9.
    assert np.all(np.median(sizes, axis=0) > [0.05, 1.0, 0.01])


def test_payload_changes_the_model():
    """The 0.5 kg payload must show up (guards against a payload that is silently dropped)."""
    q, v = np.array([0.4, -0.9]), np.array([1.1, -0.7])
    results = []
    for payload_mass in (0.0, 0.5):
        plant, _ = AddArmModel(payload_mass=payload_mass)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        results.append(-plant.CalcGravityGeneralizedForces(context))
    # The difference is exactly the point mass's gravity torque.
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    assert_allclose(
        results[1] - results[0],
        0.5 * GRAVITY * np.array([L1 * c1 + L2 * c12, L2 * c12]),
        rtol=0,
        atol=1e-9,
    )


@pytest.mark.parametrize(
    "q, tip_xy",
    [
        ([0.0, 0.0], [L1 + L2, 0.0]),
        ([np.pi / 2, 0.0], [0.0, L1 + L2]),
        ([0.0, np.pi / 2], [L1, L2]),  # q2 is relative to link 1
        ([np.pi / 2, -np.pi / 2], [L2, L1]),  # ... so q = (90, -90) deg puts link 2 along +x
    ],
    ids=["zero", "link1-up", "link2-up", "link2-along-x"],
)
def test_zero_configuration_and_joint_axes(q, tip_xy):
    plant, _ = AddArmModel()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    X_WT = plant.GetFrameByName("tip").CalcPoseInWorld(context)
    assert_allclose(X_WT.translation(), [*tip_xy, 0.0], rtol=0, atol=1e-12)


def test_gravity_magnitude_is_configurable():
    q = np.array([0.3, 0.8])
    plant, _ = AddArmModel(gravity=3.7)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    _, _, G = planar_2r(q, np.zeros(2))[:3]
    assert_allclose(
        plant.CalcGravityGeneralizedForces(context), -G * 3.7 / GRAVITY, rtol=0, atol=1e-9
    )


# ------------------------------------------------------------------------------------------
# Bad input.

_LINK = """<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"""


def _transmission(joint):
    return f"""<transmission type="SimpleTransmission" name="{joint}_cable">
      <actuator name="{joint}_motor"/><joint name="{joint}"/>
      <mechanicalReduction>1</mechanicalReduction></transmission>"""


def _write_urdf(tmp_path, body):
    path = tmp_path / "robot.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="robot"><link name="world"/>{body}</robot>')
    return str(path)


def _joint(name, kind, parent="world", child="a"):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
        f'<child link="{child}"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="10" velocity="10"/></joint>'
    )


def test_missing_urdf_is_refused(tmp_path):
    path = str(tmp_path / "no_such_arm.urdf")
    with pytest.raises(ValueError, match=re.escape(repr(path)) + ": no such file"):
        AddArmModel(urdf=path)


def test_prismatic_joint_is_refused(tmp_path):
    urdf = _write_urdf(
        tmp_path, _LINK.format(name="a") + _joint("slider", "prismatic") + _transmission("slider")
    )
    with pytest.raises(ValueError, match=re.escape(repr(urdf)) + r".*joint 'slider' \(prismatic"):
        AddArmModel(urdf=urdf)


def test_revolute_joint_without_transmission_is_refused(tmp_path):
    # One good joint and one the cables do not drive: the whole model is refused.
    urdf = _write_urdf(
        tmp_path,
        _LINK.format(name="a")
        + _LINK.format(name="b")
        + _joint("driven", "revolute")
        + _transmission("driven")
        + _joint("hinge", "revolute", parent="a", child="b"),
    )
    with pytest.raises(ValueError, match=r"joint 'hinge' \(revolute, no transmission\)"):
        AddArmModel(urdf=urdf)


def test_urdf_with_only_a_fixed_joint_is_refused(tmp_path):
    urdf = _write_urdf(tmp_path, _LINK.format(name="a") + _joint("weld", "fixed"))
    with pytest.raises(ValueError, match=re.escape(repr(urdf)) + " has no actuated revolute"):
        AddArmModel(urdf=urdf)


def test_payload_without_tip_frame_is_refused(tmp_path):
    urdf = _write_urdf(
        tmp_path, _LINK.format(name="a") + _joint("driven", "revolute") + _transmission("driven")
    )
    AddArmModel(urdf=urdf)  # a valid one-joint arm ...
    with pytest.raises(ValueError, match=r"payload_mass = 0\.5 needs a frame named 'tip'"):
        AddArmModel(urdf=urdf, payload_mass=0.5)  # ... but it has no tip for the payload


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(payload_mass=-0.5), r"payload_mass = -0\.5 is outside the allowed range \[0, inf\)"),
        (dict(payload_mass=float("nan")), r"payload_mass = nan is not finite"),
        (dict(gravity=-9.81), r"gravity = -9\.81 is outside the allowed range \[0, inf\)"),
    ],
    ids=["payload-negative", "payload-nan", "gravity-negative"],
)
def test_bad_numbers_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        AddArmModel(**kwargs)
