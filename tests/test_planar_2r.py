"""The closed-form planar 2R link model (planar_2r.py) against hand values and the
MultibodyPlant it is identified from.

These tests guard against the fast plant drifting from the URDF model it replaces in the paper
scenarios: wrong identified inertial parameters (with and without the payload), a sign or
index slip in C(q, v) v or G(q), a whole-plant derivative that differs from the multibody
diagram, and a URDF that does not fit the closed form being accepted silently.
"""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from conftest import GRAVITY, I1, I2, L1, L2, LC1, LC2, M1, M2
from drake_cable_arm.plant.arm_model import AddArmModel, default_urdf_path
from drake_cable_arm.plant.cable_arm import CableArmPlant
from drake_cable_arm.plant.params import FrictionParams, MotorCableParams, PlantConfig
from drake_cable_arm.plant.planar_2r import identify_planar_2r


@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_identified_parameters_are_the_hand_values(payload):
    plant, _ = AddArmModel(payload_mass=payload)
    p = identify_planar_2r(plant)
    mp = payload  # a point mass at the tip, l2 from joint 2
    assert_allclose(
        p.a, I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2) + mp * (L1**2 + L2**2), rtol=1e-12
    )
    assert_allclose(p.b, M2 * L1 * LC2 + mp * L1 * L2, rtol=1e-12)
    assert_allclose(p.c, I2 + M2 * LC2**2 + mp * L2**2, rtol=1e-12)
    assert_allclose(p.g1, (M1 * LC1 + M2 * L1 + mp * L1) * GRAVITY, rtol=1e-12)
    assert_allclose(p.g2, (M2 * LC2 + mp * L2) * GRAVITY, rtol=1e-12)


@pytest.mark.parametrize(
    "config",
    [
        PlantConfig(),
        PlantConfig(payload_mass=0.5),
        PlantConfig(
            payload_mass=0.3,
            gravity=3.7,
            motor=MotorCableParams(J=[0.3, 0.7], Dm=[0.2, 0.05], Ks=[5e3, 8e3], Ds=[10.0, 3.0]),
            friction=FrictionParams(Fv=[0.1, 0.9], Fc=[0.5, 0.05], v_smooth=0.2),
        ),
    ],
    ids=["card", "payload", "random"],
)
def test_closed_form_plant_equals_multibody_plant(config):
    """Same derivatives and outputs as the MultibodyPlant diagram at random states, with
    velocities inside and outside the friction's tanh width."""
    from dataclasses import replace

    multibody = CableArmPlant(replace(config, link_model="multibody"))
    closed = CableArmPlant(replace(config, link_model="closed_form"))
    contexts = [arm.CreateDefaultContext() for arm in (multibody, closed)]
    rng = np.random.default_rng(7)
    names = ("q", "v", "theta", "theta_dot", "tau_s", "state")
    for k in range(25):
        x = rng.uniform(-2.0, 2.0, 8)
        if k % 2:
            x[2:4] *= 0.005  # link speeds within the tanh width of friction
        tau_m, tau_d = rng.uniform(-20, 20, 2), rng.uniform(-2, 2, 2)
        for arm, context in zip((multibody, closed), contexts, strict=True):
            arm.SetInitialState(context, *np.split(x, 4))
            arm.GetInputPort("actuation").FixValue(context, tau_m)
            arm.GetInputPort("tau_d").FixValue(context, tau_d)
        expected = multibody.EvalTimeDerivatives(contexts[0]).CopyToVector()
        assert np.max(np.abs(expected[2:4])) > 1.0  # the links really accelerate
        assert_allclose(
            closed.EvalTimeDerivatives(contexts[1]).CopyToVector(),
            expected,
            rtol=1e-11,
            atol=1e-11 * np.max(np.abs(expected)),
        )
        for name in names:
            assert_allclose(
                closed.GetOutputPort(name).Eval(contexts[1]),
                multibody.GetOutputPort(name).Eval(contexts[0]),
                rtol=1e-12,
                atol=1e-12,
            )
        # The multibody plant's qdd output is the links' acceleration of the derivatives.
        assert_allclose(
            multibody.GetOutputPort("qdd").Eval(contexts[0]),
            expected[2:4],
            rtol=1e-11,
            atol=1e-11 * np.max(np.abs(expected)),
        )


def test_arm_that_is_not_planar_2r_is_refused(tmp_path):
    # Joint 2 about +y: the arm leaves the plane, and the closed form no longer fits.
    text = Path(default_urdf_path()).read_text()
    head, tail = text.split('<joint name="joint2"', 1)
    tail = tail.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>', 1)
    urdf = tmp_path / "bent.urdf"
    urdf.write_text(head + '<joint name="joint2"' + tail)
    CableArmPlant(PlantConfig(urdf=str(urdf)))  # the multibody model takes it
    with pytest.raises(ValueError, match="link_model = 'closed_form' does not fit this URDF"):
        CableArmPlant(PlantConfig(urdf=str(urdf), link_model="closed_form"))


def test_unknown_link_model_is_refused():
    with pytest.raises(
        ValueError,
        match=r"link_model = 'lumped' is unknown: choose one of "
        r"auto, multibody, closed_form",
    ):
        CableArmPlant(PlantConfig(link_model="lumped"))
