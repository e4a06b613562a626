"""Plant parameters (docs/model.md, "The plant"), with their defaults in one place.

The dataclasses are plain data so that a scenario YAML file can hold them
(``pydrake.common.yaml.yaml_load_typed``); ``validated(num_joints)`` turns each into
per-joint NumPy arrays after checking every value. A list of one value means that value on
every joint, whatever the joint count; a list of any other length must have one value per
joint (else ValueError naming the field by its scenario YAML path, ``plant.motor.J``...).
"""

from dataclasses import dataclass, field

import numpy as np

from .._validation import check_scalar, joint_vector
from ..errors import ConfigError

LINK_MODELS = ("auto", "multibody", "closed_form")


def _check_entries(name, values, **bounds):
    """Each entry of the list ``values`` finite and in range (lengths are checked against the
    arm's joints when it is built)."""
    if isinstance(values, (int, float)):
        values = [values]
    for i, x in enumerate(values):
        check_scalar(f"{name}[{i}]", x, **bounds)


@dataclass
class MotorCableParams:
    """Motor and cable of each joint, eqs. (1) and (3). Lists hold one value per joint, or one
    value for every joint. The defaults are the planar 2-joint arm's (docs/model.md)."""

    J: list[float] = field(default_factory=lambda: [0.5, 0.2])  # motor inertia, kg m^2
    Dm: list[float] = field(default_factory=lambda: [0.1, 0.02])  # motor damping, N m s/rad
    Ks: list[float] = field(default_factory=lambda: [2.0e4, 1.0e4])  # cable stiffness, N m/rad
    Ds: list[float] = field(default_factory=lambda: [50.0, 40.0])  # cable damping, N m s/rad

    BOUNDS = {
        "J": dict(low=0.0),
        "Dm": dict(low=0.0, low_open=False),
        "Ks": dict(low=0.0),
        "Ds": dict(low=0.0, low_open=False),
    }

    def check(self, where="plant.motor"):
        """Raises ValueError naming ``<where>.<field>[i]`` for an entry out of range."""
        for name, bounds in self.BOUNDS.items():
            _check_entries(f"{where}.{name}", getattr(self, name), **bounds)

    def validated(self, num_joints, where="plant.motor"):
        """Returns a copy whose fields are float arrays of length ``num_joints``."""
        return MotorCableParams(
            **{
                name: joint_vector(f"{where}.{name}", getattr(self, name), num_joints, **bounds)
                for name, bounds in self.BOUNDS.items()
            }
        )


@dataclass
class FrictionParams:
    """Link-side joint friction Fr = Fv q_d + Fc tanh(q_d / v_smooth) (docs/model.md); lists
    as in MotorCableParams."""

    Fv: list[float] = field(default_factory=lambda: [0.5, 0.3])  # viscous, N m s/rad
    Fc: list[float] = field(default_factory=lambda: [0.3, 0.2])  # Coulomb, N m
    v_smooth: float = 0.01  # tanh width, rad/s

    BOUNDS = {
        "Fv": dict(low=0.0, low_open=False),
        "Fc": dict(low=0.0, low_open=False),
        "v_smooth": dict(low=0.0),
    }

    def check(self, where="plant.friction"):
        """Raises ValueError naming ``<where>.<field>[i]`` for an entry out of range."""
        _check_entries(f"{where}.Fv", self.Fv, **self.BOUNDS["Fv"])
        _check_entries(f"{where}.Fc", self.Fc, **self.BOUNDS["Fc"])
        check_scalar(f"{where}.v_smooth", self.v_smooth, **self.BOUNDS["v_smooth"])

    def validated(self, num_joints, where="plant.friction"):
        return FrictionParams(
            Fv=joint_vector(f"{where}.Fv", self.Fv, num_joints, **self.BOUNDS["Fv"]),
            Fc=joint_vector(f"{where}.Fc", self.Fc, num_joints, **self.BOUNDS["Fc"]),
            v_smooth=check_scalar(f"{where}.v_smooth", self.v_smooth, **self.BOUNDS["v_smooth"]),
        )


@dataclass
class PlantConfig:
    """Everything that defines one cable-driven arm.

    ``urdf`` empty means the packaged ``models/cable_arm_2dof.urdf``. ``payload_mass`` (kg) is
    a point mass welded at the URDF frame ``tip`` (experiment two: 0.5). The initial state
    lists are per joint; empty means zero (the model card: at rest, cable unstretched).

    ``link_model`` chooses how the link dynamics (2) are evaluated: ``multibody`` (the
    MultibodyPlant loaded from the URDF, in the diagram), ``closed_form`` (a planar 2R model
    identified from that same MultibodyPlant and verified against it; faster, planar 2R arms
    only, refused otherwise) or ``auto`` (the default: ``closed_form`` where that
    identification succeeds, else ``multibody``). In a scenario file a relative ``urdf`` is
    relative to that file's folder.
    """

    urdf: str = ""
    link_model: str = "auto"
    payload_mass: float = 0.0
    gravity: float = 9.81
    motor: MotorCableParams = field(default_factory=MotorCableParams)
    friction: FrictionParams = field(default_factory=FrictionParams)
    q0: list[float] = field(default_factory=list)
    v0: list[float] = field(default_factory=list)
    theta0: list[float] = field(default_factory=list)
    theta_dot0: list[float] = field(default_factory=list)
    # The motor torque limit per joint, N m (one value: every joint; empty: none): the applied
    # torque is clip(tau_m, -tau_max, tau_max). The paper's robot: 1.27 N m rated motors behind
    # a 1:33 reduction, 41.9 N m at the joint.
    tau_max: list[float] = field(default_factory=list)

    # The allowed range of each scalar field (check_scalar's keyword arguments).
    BOUNDS = {
        "payload_mass": dict(low=0.0, low_open=False),
        "gravity": dict(low=0.0, low_open=False),
    }

    def check(self, where="plant"):
        """Raises ValueError naming the first field out of range by its path (``plant.
        payload_mass``, ``plant.motor.Ks[0]``); list lengths are checked against the arm's
        joints when it is built."""
        if self.link_model not in LINK_MODELS:
            raise ConfigError(
                f"{where}.link_model = {self.link_model!r} is unknown: choose "
                f"one of {', '.join(LINK_MODELS)}",
                path=f"{where}.link_model",
            )
        for name, bounds in self.BOUNDS.items():
            check_scalar(f"{where}.{name}", getattr(self, name), **bounds)
        self.motor.check(f"{where}.motor")
        self.friction.check(f"{where}.friction")
        for name in ("q0", "v0", "theta0", "theta_dot0"):
            _check_entries(f"{where}.{name}", getattr(self, name))
        return self

    def initial_state(self, num_joints, where="plant"):
        """Returns (q0, v0, theta0, theta_dot0) as arrays, each checked for length."""

        def vec(name):
            value = getattr(self, name)
            if len(value) == 0:
                return np.zeros(num_joints)
            return joint_vector(f"{where}.{name}", value, num_joints)

        return tuple(vec(name) for name in ("q0", "v0", "theta0", "theta_dot0"))
