"""The scenario fields ``identify`` can fit, by their YAML path, with their units and the
allowed ranges the schema states (``plant.params``' BOUNDS): a per-joint list is one parameter
per joint (``plant.motor.Ks`` on a 2-joint arm: Ks[0], Ks[1])."""

import copy
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..plant.params import FrictionParams, MotorCableParams, PlantConfig

# path: (owner of the field within PlantConfig, field, unit, per joint, the scale of a value
# when the start is zero)
FITTABLE = {
    "plant.motor.J": ("motor", "J", "kg m^2", True, 0.1),
    "plant.motor.Dm": ("motor", "Dm", "N m s/rad", True, 0.01),
    "plant.motor.Ks": ("motor", "Ks", "N m/rad", True, 1e3),
    "plant.motor.Ds": ("motor", "Ds", "N m s/rad", True, 1.0),
    "plant.friction.Fv": ("friction", "Fv", "N m s/rad", True, 0.1),
    "plant.friction.Fc": ("friction", "Fc", "N m", True, 0.1),
    "plant.friction.v_smooth": ("friction", "v_smooth", "rad/s", False, 0.01),
    "plant.payload_mass": (None, "payload_mass", "kg", False, 0.1),
}
_BOUNDS = {
    "motor": MotorCableParams.BOUNDS,
    "friction": FrictionParams.BOUNDS,
    None: PlantConfig.BOUNDS,
}


@dataclass(frozen=True)
class Parameter:
    """One fitted number: its scenario path, joint (0-based; None for a scalar field), start
    value, allowed range [low, high] (open ends are kept off by ``margin``), unit and scale."""

    path: str
    joint: int | None
    start: float
    low: float
    high: float
    unit: str
    scale: float
    low_open: bool = True

    @property
    def label(self) -> str:
        return self.path if self.joint is None else f"{self.path}[{self.joint}]"


def parse_fit(text: str, plant: PlantConfig, num_joints: int) -> list[Parameter]:
    """The parameters of ``--fit PATH[,PATH...]`` on the scenario's ``plant``."""
    paths = [p.strip() for p in str(text).split(",") if p.strip()]
    if not paths:
        raise ConfigError(
            f"--fit = {text!r} names no field: give e.g. plant.motor.Ks,plant.payload_mass",
            path="--fit",
        )
    out = []
    for path in paths:
        if path not in FITTABLE:
            raise ConfigError(
                f"--fit {path!r} is not a field identify can fit: choose from "
                f"{', '.join(FITTABLE)}",
                path="--fit",
            )
        if paths.count(path) > 1:
            raise ConfigError(f"--fit names {path!r} twice", path="--fit")
        owner, name, unit, per_joint, zero_scale = FITTABLE[path]
        bounds = _BOUNDS[owner][name]
        value = getattr(plant if owner is None else getattr(plant, owner), name)
        low = bounds.get("low", -math.inf)
        high = bounds.get("high", math.inf)
        starts = (
            np.broadcast_to(np.atleast_1d(np.asarray(value, dtype=float)), (num_joints,))
            if per_joint
            else [float(value)]
        )
        for j, start in enumerate(starts):
            scale = abs(float(start)) if start != 0 else zero_scale
            out.append(
                Parameter(path, j if per_joint else None, float(start), low, high, unit, scale)
            )
    return out


def with_values(plant: PlantConfig, parameters, values, num_joints: int) -> PlantConfig:
    """A copy of ``plant`` with each parameter set to its value (a per-joint list written out
    per joint)."""
    config = copy.deepcopy(plant)
    for p, x in zip(parameters, values, strict=True):
        owner, name, _, per_joint, _ = FITTABLE[p.path]
        target = config if owner is None else getattr(config, owner)
        if per_joint:
            current = np.broadcast_to(
                np.atleast_1d(np.asarray(getattr(target, name), dtype=float)), (num_joints,)
            ).tolist()
            current[p.joint] = float(x)
            setattr(target, name, current)
        else:
            setattr(target, name, float(x))
    return config


def fitted_fields(parameters, values, plant: PlantConfig, num_joints: int) -> dict:
    """{path: value or per-joint list} of the fitted fields, as identified.yaml writes them."""
    config = with_values(plant, parameters, values, num_joints)
    fields = {}
    for p in parameters:
        owner, name, _, _, _ = FITTABLE[p.path]
        target = config if owner is None else getattr(config, owner)
        fields[p.path] = getattr(target, name)
    return fields
