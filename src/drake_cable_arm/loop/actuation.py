"""What happens to the commanded motor torque before it reaches the motor: the loop's delay
(transport and computation, whole samples) and the motor's torque limit.

The controller computes tau_m,k at t_k; with ``tau_max`` the motor applies sat(tau_m,k) =
clip(tau_m,k, -tau_max, tau_max), and with ``delay_samples = d`` it does so over
[t_k+d, t_k+d+1). The clamped command (``tau_limited``) is what a controller can know of the
torque it gets: its motors' limit, not its loop's delay, which is why the TDE is fed it.
"""

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay, PassThrough, Saturation

from .._validation import check_scalar, joint_vector
from ..errors import ConfigError


class Actuation(Diagram):
    """The torque limit (Drake Saturation) followed by the loop delay (Drake
    DiscreteTimeDelay); either may be absent.

    ::

                 ┌───────────┐
        tau_m ──►│ Actuation ├──► tau_limited  sat(tau_m), not delayed (tau_m without a limit)
                 │           ├──► tau_applied  the torque at the plant: delayed tau_limited
                 └───────────┘

    The delay samples every ``period`` at the controller's own instants: a discrete update at
    t_k sees the controller's output before its update at t_k, i.e. tau_m,k-1, so a
    DiscreteTimeDelay of d - 1 steps delays tau_m,k by exactly d samples.

    Args:
        num_joints: n.
        period: the controller sample period h, s.
        tau_max: per-joint limit in N m (> 0), or None for none.
        delay_samples: d >= 0, whole samples.
    """

    def __init__(
        self,
        num_joints: int,
        period: float,
        tau_max: Sequence[float] | None = None,
        delay_samples: int = 0,
    ):
        Diagram.__init__(self)
        n = num_joints
        check_scalar("period", period, low=0.0)
        self.delay_samples = check_delay_samples(delay_samples)
        self.tau_max = (
            None if tau_max is None else joint_vector("plant.tau_max", tau_max, n, low=0.0)
        )
        builder = DiagramBuilder()
        if self.delay_samples == 0 and self.tau_max is None:
            raise ConfigError(
                "Actuation needs a delay or a torque limit (neither was given)", path=None
            )
        if self.tau_max is not None:
            limit = builder.AddNamedSystem("torque_limit", Saturation(-self.tau_max, self.tau_max))
            builder.ExportInput(limit.get_input_port(0), "tau_m")
            limited = limit.get_output_port(0)
        else:
            passthrough = builder.AddNamedSystem("tau_m", PassThrough(n))
            builder.ExportInput(passthrough.get_input_port(), "tau_m")
            limited = passthrough.get_output_port()
        builder.ExportOutput(limited, "tau_limited")
        if self.delay_samples > 0:
            delay = builder.AddNamedSystem(
                "loop_delay", DiscreteTimeDelay(period, self.delay_samples - 1, n)
            )
            builder.Connect(limited, delay.get_input_port())
            limited = delay.get_output_port()
        builder.ExportOutput(limited, "tau_applied")
        builder.BuildInto(self)
        self.set_name("actuation")


def check_delay_samples(delay_samples) -> int:
    """delay_samples as an int >= 0 (ValueError naming ``delay_samples`` otherwise)."""
    if (
        isinstance(delay_samples, bool)
        or not isinstance(delay_samples, (int, np.integer))
        or delay_samples < 0
    ):
        raise ConfigError(
            f"delay_samples = {delay_samples!r} is not allowed: it must be a "
            "whole number of samples >= 0",
            path="delay_samples",
        )
    return int(delay_samples)


def AddActuation(
    builder,
    num_joints: int,
    period: float,
    tau_max: Sequence[float] | None = None,
    delay_samples: int = 0,
):
    """Adds an Actuation to ``builder`` and returns it, or returns None (adding nothing) when
    there is neither a delay nor a limit (``tau_max`` None or empty)."""
    tau_max = None if tau_max is None or len(tau_max) == 0 else tau_max
    if check_delay_samples(delay_samples) == 0 and tau_max is None:
        return None
    return builder.AddSystem(Actuation(num_joints, period, tau_max, delay_samples))
