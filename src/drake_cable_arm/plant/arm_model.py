"""The link model (2): a MultibodyPlant loaded from a URDF in ``models/``."""

import os
from importlib import resources

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia

from .._validation import check_scalar
from ..errors import ConfigError
from ..files import check_regular

DEFAULT_URDF = "cable_arm_2dof.urdf"
PAYLOAD_FRAME = "tip"


def default_urdf_path():
    """The packaged planar 2-link arm of the model card."""
    return str(resources.files("drake_cable_arm.models").joinpath(DEFAULT_URDF))


def AddArmModel(*, urdf="", payload_mass=0.0, gravity=9.81):
    """Builds a continuous MultibodyPlant of the arm and finalizes it.

    Gravity is ``gravity`` m/s^2 along -y (the arm moves in the vertical x-y plane). With
    ``payload_mass`` > 0, a point mass is welded at the URDF frame ``tip`` (the experiment-two
    payload variant: the same URDF, no copied model).

    Args:
        urdf: path of the URDF; empty for the packaged ``cable_arm_2dof.urdf``.
        payload_mass: tip payload in kg, >= 0.
        gravity: magnitude of gravity in m/s^2, >= 0.

    Returns:
        (plant, joints): the finalized plant and its actuated revolute joints, in the order of
        the generalized velocities (which is the joint order of every port of this package).

    Raises:
        ValueError: the file does not exist, a joint other than a weld is not an actuated
            revolute joint, there are none, or a number is out of range.
    """
    urdf = urdf or default_urdf_path()
    if not os.path.lexists(urdf):
        raise ConfigError(f"urdf = {urdf!r}: no such file", path="urdf")
    check_regular(
        urdf, "urdf", field="urdf"
    )  # a FIFO or a device: refused (Drake's parser would block)
    check_scalar("payload_mass", payload_mass, low=0.0, low_open=False)
    check_scalar("gravity", gravity, low=0.0, low_open=False)
    plant = MultibodyPlant(0.0)
    try:
        (instance,) = Parser(plant).AddModels(urdf)
    except Exception as err:  # The parser's own message names the problem in the file.
        raise ConfigError(f"urdf = {urdf!r} could not be parsed: {err}", path="urdf") from None
    if payload_mass > 0.0:
        if not plant.HasFrameNamed(PAYLOAD_FRAME, instance):
            raise ConfigError(
                f"payload_mass = {payload_mass:g} needs a frame named {PAYLOAD_FRAME!r} "
                f"in {urdf!r}",
                path="payload_mass",
            )
        payload = plant.AddRigidBody(
            "payload",
            instance,
            SpatialInertia(
                mass=payload_mass, p_PScm_E=np.zeros(3), G_SP_E=UnitInertia(0.0, 0.0, 0.0)
            ),
        )
        plant.WeldFrames(plant.GetFrameByName(PAYLOAD_FRAME, instance), payload.body_frame())
    plant.mutable_gravity_field().set_gravity_vector([0.0, -gravity, 0.0])
    plant.Finalize()
    return plant, _actuated_revolute_joints(plant, urdf)


def _actuated_revolute_joints(plant, urdf):
    actuated = {
        plant.get_joint_actuator(i).joint().index() for i in plant.GetJointActuatorIndices()
    }
    joints = []
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() == 0:
            continue  # weld
        if joint.type_name() != "revolute" or index not in actuated:
            raise ConfigError(
                f"urdf = {urdf!r}: joint {joint.name()!r} ({joint.type_name()}, "
                f"{'actuated' if index in actuated else 'no transmission'}) is not allowed: "
                "every moving joint must be a revolute joint driven by a cable (transmission)",
                path="urdf",
            )
        joints.append(joint)
    if not joints:
        raise ConfigError(f"urdf = {urdf!r} has no actuated revolute joints", path="urdf")
    if plant.num_positions() != len(joints) or plant.num_velocities() != len(joints):
        raise ConfigError(
            f"urdf = {urdf!r}: expected a fixed-base arm with one position "
            f"per joint, found {plant.num_positions()} positions",
            path="urdf",
        )
    joints.sort(key=lambda j: j.velocity_start())
    return joints


_JOINT_COUNTS: dict = {}


def count_joints(urdf: str = "") -> int:
    """The number of actuated revolute joints of the arm in ``urdf`` (empty: the packaged
    2-joint arm), read from the file by the same checks as ``AddArmModel``; remembered per
    file content, so asking again for an unchanged file parses nothing."""
    urdf = urdf or default_urdf_path()
    try:
        stat = os.stat(urdf)
    except OSError:
        raise ConfigError(f"urdf = {urdf!r}: no such file", path="urdf") from None
    key = (os.path.realpath(urdf), stat.st_size, stat.st_mtime_ns)
    if key not in _JOINT_COUNTS:
        _, joints = AddArmModel(urdf=urdf)
        _JOINT_COUNTS[key] = len(joints)
    return _JOINT_COUNTS[key]
