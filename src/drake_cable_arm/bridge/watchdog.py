"""The driver's watchdog: what torque reaches the motors when the controller falls silent or
sends what cannot be applied.

At every sample t_k the driver holds the newest command it has received; that command answers
the status of time t_c. Its age is t_k - t_c (one period h when the controller keeps up). While
the age is at most ``timeout`` the command is applied; beyond it, or at once for a command whose
torques are not finite, the watchdog *engages* and applies the safe behaviour until a fresh
finite command arrives (it then *releases*, and the arm continues from where it was held):

* ``hold`` (the default): a brake model, the motor held at its angle theta_h at engagement:
  tau_m = tau_s + K (theta_h - theta) - D theta_dot with K = J w^2, D = 2 J w
  (w = 2 pi ``HOLD_HZ``, J the motor inertia): the cable torque is carried and the motor
  servoed stiffly to theta_h (critically damped), within the torque limit;
* ``zero``: tau_m = 0 (the motor drives disabled: the arm coasts and falls under gravity);
* ``damping``: tau_m = -b theta_dot (a damping hold on the motor velocity, b in N m s/rad:
  the arm sinks slowly instead of swinging).

The age is counted on the status clock, not by arrival time, so a controller that answers old
statuses is caught as surely as a silent one. Every torque is clamped to tau_max and, where a
``step`` is given, moves at most that much per sample (commands, engagement and release alike:
``limits.limit_command``).
"""

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_scalar
from ..errors import ConfigError
from .limits import limit_command

SAFE_BEHAVIOURS = ("hold", "zero", "damping")
HOLD_HZ = 10.0


@dataclass
class WatchdogConfig:
    """timeout in s (5 ms by default), the safe ``behaviour`` and its damping b (N m s/rad)."""

    timeout: float = 5e-3
    behaviour: str = "hold"
    damping: float = 1.0

    def validate(self, period):
        check_scalar("watchdog timeout", self.timeout, low=period, low_open=False, high=1.0)
        if self.behaviour not in SAFE_BEHAVIOURS:
            raise ConfigError(
                f"watchdog behaviour = {self.behaviour!r} is unknown: choose one "
                f"of {', '.join(SAFE_BEHAVIOURS)}",
                path="behaviour",
            )
        check_scalar("watchdog damping", self.damping, low=0.0, low_open=False)
        return self


@dataclass
class WatchdogEvent:
    """The watchdog engaged or released at time t; age: the newest command's age then, s;
    ``why`` what engaged it."""

    t: float
    kind: str
    age: float
    why: str = ""

    def describe(self):
        if self.kind == "engaged":
            return f"watchdog engaged at t = {self.t:.3f} s: {self.why}"
        return f"watchdog released at t = {self.t:.3f} s: fresh command"


def hold_torque(theta_hold, theta, theta_dot, tau_s, inertia, hz=HOLD_HZ):
    """The brake model of the module docstring (per joint arrays)."""
    w = 2 * math.pi * hz
    return tau_s + inertia * w * w * (theta_hold - theta) - 2 * inertia * w * theta_dot


class Watchdog:
    """Chooses the torque for each sample (see the module docstring).

    Args:
        config: a WatchdogConfig.
        period: the driver's sample period h, s (the timeout must be at least h).
        tau_max: per-joint torque limit (N m) or None; the chosen torque is clamped to it.
        inertia: the motor inertias J (kg m^2), for ``hold``.
        step: the largest change of torque per sample, per joint (N m), or None.
    """

    def __init__(self, config: WatchdogConfig, period, tau_max=None, inertia=None, step=None):
        self.config = config.validate(period)
        self.tau_max = None if tau_max is None else np.asarray(tau_max, dtype=float)
        self.inertia = None if inertia is None else np.asarray(inertia, dtype=float)
        self.engaged = False
        self.events = []
        self.theta_hold = None
        self.step = None if step is None else np.asarray(step, dtype=float)
        self.previous = None  # the torque chosen at the previous sample
        self._tolerance = 1e-3 * period

    def torque(self, t, command, theta, theta_dot, tau_s):
        """(tau to apply at t, whether the safe behaviour is applied) given the newest Command
        (or None) and the motor's angle, velocity and cable torque."""
        age = math.inf if command is None else t - command.utime * 1e-6
        fresh = command is not None and command.finite
        fresh = fresh and age <= self.config.timeout + self._tolerance
        if fresh:
            if self.engaged:
                self.events.append(WatchdogEvent(t, "released", age))
            self.engaged = False
            tau = command.tau
        else:
            if not self.engaged:
                why = (
                    "command not finite: refused"
                    if command is not None and not command.finite
                    else f"newest command {age * 1e3:.1f} ms old"
                )
                self.events.append(WatchdogEvent(t, "engaged", age, why))
                self.theta_hold = np.array(theta, dtype=float)
            self.engaged = True
            tau = self.safe_torque(theta, theta_dot, tau_s)
        tau = limit_command(tau, self.previous, self.tau_max, self.step)
        self.previous = tau
        return tau, self.engaged

    def safe_torque(self, theta, theta_dot, tau_s):
        behaviour = self.config.behaviour
        if behaviour == "zero":
            return np.zeros(len(theta_dot))
        if behaviour == "damping":
            return -self.config.damping * np.asarray(theta_dot, dtype=float)
        return hold_torque(self.theta_hold, theta, theta_dot, tau_s, self.inertia)
