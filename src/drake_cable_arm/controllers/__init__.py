"""The controllers behind one port interface, built by name or reference.

    make_controller("cnftsm_sta", gains="paper-simulation", arm=arm)
    make_controller("sm_sta", gains="paper-experiment", num_joints=3)

builds a controller with the given gains (a preset, a gains file, a mapping or a gains object).
``CONTROLLERS`` lists the built-ins; ``registry`` resolves plug-ins (``package.module:NAME``,
``file.py:NAME``, the entry-point group ``drake_cable_arm.controllers``); ``gains`` turns gains
data into gains objects and back. A plug-in imports from ``drake_cable_arm.plugins``, the kept
API (docs/controllers.md); the modules here may move.
"""

from .gains import gains_to_mapping, load_gains
from .law import ControlLaw
from .registry import (
    BUILTIN,
    ENTRY_POINT_GROUP,
    canonical_reference,
    controller_name,
    controller_spec,
    controller_title,
    find_spec,
    presets,
    registered,
)
from .spec import ControllerSpec

CONTROLLERS = BUILTIN  # the built-in controllers, {name: ControllerSpec}

__all__ = [
    "CONTROLLERS",
    "ENTRY_POINT_GROUP",
    "ControlLaw",
    "ControllerSpec",
    "TdeController",
    "canonical_reference",
    "controller_name",
    "controller_spec",
    "controller_title",
    "find_spec",
    "gains_to_mapping",
    "load_gains",
    "make_controller",
    "presets",
    "registered",
]


def __getattr__(name):
    # TdeController (a pydrake LeafSystem) is imported when first asked for, so that the plug-in
    # API (ControllerSpec, ControlLaw, the gain checks) imports without pydrake.systems.
    if name == "TdeController":
        from .tde import TdeController

        return TdeController
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_controller(
    name: str,
    gains="paper-simulation",
    num_joints: int | None = None,
    period: float = 1e-3,
    warmup: float | None = None,
    *,
    arm=None,
    **kwargs,
) -> "TdeController":  # noqa: F821 - imported lazily
    """Builds the TdeController of the reference ``name`` with ``gains`` (see ``load_gains``).

    Args:
        name: a controller name or plug-in reference.
        gains: a preset name, a gains file, a mapping of gain fields or a gains object.
        num_joints: n; or give ``arm``.
        period: the sample period h, s.
        warmup: T of eq. (8), s (None: 2 L).
        arm: the arm it controls (anything with ``num_joints``, e.g. a CableArmPlant), which
            gives n when ``num_joints`` is None.
        kwargs: passed to TdeController (divergence_limit, qdd_cutoff_hz, tau_applied_input).

    Raises:
        TypeError: neither num_joints nor arm given (the joint count is never guessed), or
            they disagree.
    """
    if arm is not None:
        if num_joints is not None and num_joints != arm.num_joints:
            raise TypeError(
                f"make_controller: num_joints = {num_joints} but the arm has {arm.num_joints}"
            )
        num_joints = arm.num_joints
    if num_joints is None:
        raise TypeError(
            "make_controller needs num_joints or arm: it does not guess the joint count"
        )
    from .tde import TdeController

    spec = controller_spec(name)
    validated = load_gains(name, gains, num_joints=num_joints)  # validated once, for n
    return TdeController(spec.law, validated, num_joints, period=period, warmup=warmup, **kwargs)
