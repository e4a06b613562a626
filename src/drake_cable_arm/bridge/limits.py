"""The limits both bridge nodes enforce: the motor torque limit, the controller's step limit,
and the simulated robot's own state bounds.

* Torque: every torque that reaches a motor is finite and within tau_max. tau_max is the
  scenario's ``plant.tau_max``, else ``DEFAULT_TAU_MAX`` (the paper's robot: 1.27 N m rated
  motors behind a 1:33 reduction, 41.9 N m at the joint); ``--torque-limit none`` removes it on
  the driver only when asked in so many words.
* Step: the controller moves its command by at most ``STEP_FRACTION`` tau_max per sample
  (10.5 N m at 41.9 N m; the paper's simulation study never steps more than 2.2 N m), so the
  first command after a hold is within that of the hold torque.
* State: the simulated arm stops safely when a state is not finite, an angle leaves its joint
  limit (the URDF's, else +-``ANGLE_LIMIT``) or a speed exceeds ``VELOCITY_LIMIT``.
"""

import math

import numpy as np

from ..errors import ConfigError

DEFAULT_TAU_MAX = 41.9  # N m at the joint: 1.27 N m motor rating x 33 (the paper's robot)
STEP_FRACTION = 0.25  # of tau_max, per sample
ANGLE_LIMIT = 2 * math.pi  # rad, q and theta, where the URDF gives no finite limit
VELOCITY_LIMIT = 50.0  # rad/s, v and theta_dot


def parse_torque_limit(text):
    """``--torque-limit``: 'none', or one value, or comma-separated values in N m (> 0)."""
    if text.strip().lower() == "none":
        return "none"
    return parse_joint_values(text, "--torque-limit")


def parse_joint_values(text, field):
    """One value or comma-separated values per joint, each > 0 and finite (the option
    ``field``, e.g. ``--rejoin-speed 1.5`` or ``1.5,2``); ConfigError naming it otherwise."""
    values = []
    for item in text.split(","):
        try:
            x = float(item)
        except ValueError:
            raise ConfigError(f"{field} = {text!r}: {item!r} is not a number", path=field) from None
        if not (math.isfinite(x) and x > 0):
            raise ConfigError(
                f"{field} = {text!r}: {item.strip()} is outside the allowed range (0, inf)",
                path=field,
            )
        values.append(x)
    return values


def per_joint(values, num_joints, field):
    """``values`` (1 or ``num_joints`` of them) as an array of ``num_joints``."""
    if len(values) not in (1, num_joints):
        raise ConfigError(
            f"{field} has {len(values)} values: give 1 or {num_joints} (one per joint)", path=field
        )
    return np.broadcast_to(np.asarray(values, dtype=float), (num_joints,)).copy()


def torque_limit(scenario, num_joints, option=None, allow_none=True):
    """(tau_max per joint as an array or None, where it came from) for ``--torque-limit``
    ``option`` (None: the scenario's ``plant.tau_max``, else the default; 'none': no limit,
    allowed only where ``allow_none``; a list of values: those)."""
    if option == "none":
        if not allow_none:
            raise ConfigError(
                "--torque-limit = 'none' is not allowed here: give a limit in N m",
                path="--torque-limit",
            )
        return None, "asked for with --torque-limit none"
    if option is not None:
        values, source = option, "--torque-limit"
    elif len(getattr(scenario.plant, "tau_max", []) or []) > 0:
        values, source = scenario.plant.tau_max, "the scenario's plant.tau_max"
    else:
        values = [DEFAULT_TAU_MAX]
        source = "the default: 1.27 N m motor rating x 33 reduction"
    return per_joint(values, num_joints, "--torque-limit"), source


def describe_limit(tau_max):
    return "none" if tau_max is None else "[" + ", ".join(f"{x:g}" for x in tau_max) + "] N m"


def limit_command(tau, previous, tau_max, step):
    """tau moved at most ``step`` (per joint) from ``previous`` and clipped to +-tau_max;
    None for a torque that is not finite (never to be published)."""
    tau = np.asarray(tau, dtype=float)
    if not all(map(math.isfinite, tau.tolist())):
        return None
    if previous is not None and step is not None:
        tau = np.clip(tau, previous - step, previous + step)
    return tau if tau_max is None else np.clip(tau, -tau_max, tau_max)


class StateGuard:
    """Checks the simulated arm's state every sample (see the module docstring).

    Args:
        joints: the arm's revolute joints (their URDF position limits are used where finite).
    """

    def __init__(self, joints):
        low = np.array([j.position_lower_limits()[0] for j in joints], dtype=float)
        high = np.array([j.position_upper_limits()[0] for j in joints], dtype=float)
        self.low = np.where(np.isfinite(low), low, -ANGLE_LIMIT)
        self.high = np.where(np.isfinite(high), high, ANGLE_LIMIT)

    def violation(self, values):
        """None, or one line naming the first state out of bounds; ``values`` holds q, v,
        theta, theta_dot (arrays)."""
        for name in ("q", "v", "theta", "theta_dot"):
            x = np.asarray(values[name], dtype=float)
            bad = np.flatnonzero(~np.isfinite(x))
            if bad.size:
                return f"{name}[{bad[0]}] = {x[bad[0]]} is not finite"
        for name in ("q", "theta"):
            x = values[name]
            bad = np.flatnonzero((x < self.low) | (x > self.high))
            if bad.size:
                i = bad[0]
                return (
                    f"{name}[{i}] = {x[i]:.4g} rad leaves the joint limit "
                    f"[{self.low[i]:.4g}, {self.high[i]:.4g}] rad"
                )
        for name in ("v", "theta_dot"):
            x = values[name]
            bad = np.flatnonzero(np.abs(x) > VELOCITY_LIMIT)
            if bad.size:
                i = bad[0]
                return f"{name}[{i}] = {x[i]:.4g} rad/s exceeds +-{VELOCITY_LIMIT:g} rad/s"
        return None
