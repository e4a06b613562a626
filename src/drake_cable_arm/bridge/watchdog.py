"""The driver's watchdog: what torque reaches the motors when the controller falls silent.

At every sample t_k the driver holds the newest command it has received; that command answers
the status of time t_c. Its age is t_k - t_c (one period h when the controller keeps up). While
the age is at most ``timeout`` the command is applied; beyond it the watchdog *engages* and
applies the safe behaviour until a fresh command arrives (it then *releases*):

* ``zero``: tau_m = 0 (the motor drives disabled: the arm coasts and falls under gravity);
* ``damping``: tau_m = -b theta_dot (a damping hold on the motor velocity, b in N m s/rad:
  the arm sinks slowly instead of swinging).

Before the first command arrives the safe behaviour holds too, but that is not an engagement.
The age is counted on the status clock, not by arrival time, so a controller that answers old
statuses is caught as surely as a silent one.
"""

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_scalar
from ..errors import ConfigError

SAFE_BEHAVIOURS = ("zero", "damping")


@dataclass
class WatchdogConfig:
    """timeout in s (5 ms by default), the safe ``behaviour`` and its damping b (N m s/rad)."""

    timeout: float = 5e-3
    behaviour: str = "zero"
    damping: float = 1.0

    def validate(self, period):
        check_scalar("watchdog timeout", self.timeout, low=period, low_open=False)
        if self.behaviour not in SAFE_BEHAVIOURS:
            raise ConfigError(
                f"watchdog behaviour = {self.behaviour!r} is unknown: choose one "
                f"of {', '.join(SAFE_BEHAVIOURS)}"
            )
        check_scalar("watchdog damping", self.damping, low=0.0, low_open=False)
        return self


@dataclass
class WatchdogEvent:
    """The watchdog engaged or released at time t; age: the newest command's age then, s."""

    t: float
    kind: str
    age: float

    def describe(self):
        if self.kind == "engaged":
            return (
                f"watchdog engaged at t = {self.t:.3f} s: newest command {self.age * 1e3:.1f}"
                f" ms old"
            )
        return f"watchdog released at t = {self.t:.3f} s: fresh command"


class Watchdog:
    """Chooses the torque for each sample (see the module docstring).

    Args:
        config: a WatchdogConfig.
        period: the driver's sample period h, s (the timeout must be at least h).
        tau_max: per-joint torque limit (N m) or None; the chosen torque is clamped to it.
    """

    def __init__(self, config: WatchdogConfig, period, tau_max=None):
        self.config = config.validate(period)
        self.tau_max = None if tau_max is None else np.asarray(tau_max, dtype=float)
        self.engaged = True  # nothing received yet: safe torque, not an engagement
        self.started = False
        self.events = []
        self._tolerance = 1e-3 * period

    def torque(self, t, command, theta_dot):
        """(tau to apply at t, whether the safe behaviour is applied) given the newest Command
        (or None) and the motor velocities."""
        age = math.inf if command is None else t - command.utime * 1e-6
        fresh = age <= self.config.timeout + self._tolerance
        if fresh:
            if self.engaged and self.started:
                self.events.append(WatchdogEvent(t, "released", age))
            self.engaged, self.started = False, True
            tau = command.tau
        else:
            if not self.engaged:
                self.events.append(WatchdogEvent(t, "engaged", age))
            self.engaged = True
            if self.config.behaviour == "zero":
                tau = np.zeros(len(theta_dot))
            else:
                tau = -self.config.damping * np.asarray(theta_dot, dtype=float)
        if self.tau_max is not None:
            tau = np.clip(tau, -self.tau_max, self.tau_max)
        return tau, self.engaged
