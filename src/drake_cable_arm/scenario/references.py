"""Reference trajectories [q_r; q_r_d; q_r_dd] as C++ Drake sources.

* Table 1 of the paper: a fifth-order polynomial per segment through waypoints, with zero
  velocity and acceleration at every waypoint (a Drake PiecewisePolynomial in a
  TrajectorySource).
* The experiments' combined sinusoid sum_j A_j sin(w_j t) (Drake Sine systems).
* Per-joint sinusoids A_i sin(w_i t + phi_i) (a Drake Sine).
* A smoothed step per joint: rest, then the rest-to-rest quintic of a given rise time (a Drake
  StackedTrajectory of one PiecewisePolynomial per joint in a TrajectorySource).
* A linear chirp (a Drake SymbolicVectorSystem of time: evaluated in C++).
"""

from collections.abc import Sequence

import numpy as np
from pydrake import symbolic
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    MatrixGain,
    Multiplexer,
    Sine,
    SymbolicVectorSystem,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial, StackedTrajectory

from .._validation import check_scalar, joint_vector
from ..errors import ConfigError


def quintic_through_waypoints(times, waypoints):
    """The PiecewisePolynomial through ``waypoints`` at ``times`` that rests at each waypoint.

    On a segment of duration T from p0 to p1, with tau = (t - t0) / T,
        q(t) = p0 + (p1 - p0) (10 tau^3 - 15 tau^4 + 6 tau^5),
    the unique quintic with zero velocity and acceleration at both ends.

    Args:
        times: K strictly increasing break times, s.
        waypoints: n x K positions (rad), one row per joint.
    """
    times = np.asarray(times, dtype=float)
    waypoints = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if times.ndim != 1 or times.size < 2:
        raise ConfigError(
            f"times = {times.tolist()} must hold at least two break times", path="times"
        )
    if not np.all(np.diff(times) > 0):
        raise ConfigError(f"times = {times.tolist()} must be strictly increasing", path="times")
    if waypoints.shape[1] != times.size:
        raise ConfigError(
            f"waypoints has {waypoints.shape[1]} columns but times has "
            f"{times.size} entries: one waypoint per break time",
            path="waypoints",
        )
    if not np.all(np.isfinite(waypoints)):
        raise ConfigError("waypoints must be finite", path="waypoints")
    segments = []
    for j in range(times.size - 1):
        T = times[j + 1] - times[j]
        p0, dp = waypoints[:, j], waypoints[:, j + 1] - waypoints[:, j]
        segments.append(
            np.array(
                [
                    [
                        Polynomial(
                            [
                                p0[i],
                                0.0,
                                0.0,
                                10.0 * dp[i] / T**3,
                                -15.0 * dp[i] / T**4,
                                6.0 * dp[i] / T**5,
                            ]
                        )
                    ]
                    for i in range(waypoints.shape[0])
                ]
            )
        )
    return PiecewisePolynomial(segments, times.tolist())


def AddQuinticReference(
    builder: DiagramBuilder, times: Sequence[float], waypoints: Sequence[Sequence[float]]
) -> TrajectorySource:
    """Adds a TrajectorySource giving [q_r; q_r_d; q_r_dd] of ``quintic_through_waypoints``."""
    source = builder.AddSystem(
        TrajectorySource(quintic_through_waypoints(times, waypoints), output_derivative_order=2)
    )
    source.set_name("reference")
    return source


class SumOfSines(Diagram):
    """q_r(t) = sum_j A_j sin(w_j t) on every joint, with its two derivatives.

    ::

        ┌────────────┐
        │ SumOfSines ├──► reference  [q_r; q_r_d; q_r_dd] (3n)
        └────────────┘

    Args:
        amplitudes: A_j in rad (one per component).
        frequencies: w_j in rad/s (one per component).
        num_joints: n; every joint gets the same signal.
    """

    def __init__(self, amplitudes, frequencies, num_joints):
        Diagram.__init__(self)
        a = np.atleast_1d(np.asarray(amplitudes, dtype=float))
        w = np.atleast_1d(np.asarray(frequencies, dtype=float))
        if a.size != w.size or a.size == 0:
            raise ConfigError(
                f"amplitudes ({a.size}) and frequencies ({w.size}) must have the "
                "same non-zero length",
                path="amplitudes",
            )
        for j, x in enumerate(w):
            check_scalar(f"frequencies[{j}]", x, low=0.0, low_open=False)
        n, K = num_joints, a.size
        builder = DiagramBuilder()
        # Component j of joint i is entry j n + i.
        sine = builder.AddSystem(Sine(np.repeat(a, n), np.repeat(w, n), np.zeros(K * n)))
        mux = builder.AddSystem(Multiplexer([K * n] * 3))
        total = np.kron(np.eye(3), np.tile(np.eye(n), (1, K)))  # 3n x 3Kn
        gain = builder.AddSystem(MatrixGain(total))
        for d in range(3):
            builder.Connect(sine.get_output_port(d), mux.get_input_port(d))
        builder.Connect(mux.get_output_port(), gain.get_input_port())
        builder.ExportOutput(gain.get_output_port(), "reference")
        builder.BuildInto(self)
        self.set_name("reference")


def AddSumOfSinesReference(
    builder: DiagramBuilder,
    amplitudes: Sequence[float],
    frequencies: Sequence[float],
    num_joints: int,
) -> "SumOfSines":
    """Adds a SumOfSines and returns it."""
    return builder.AddSystem(SumOfSines(amplitudes, frequencies, num_joints))


class JointSinusoids(Diagram):
    """q_r,i(t) = A_i sin(w_i t + phi_i), one sinusoid per joint, with its two derivatives.

    ::

        ┌────────────────┐
        │ JointSinusoids ├──► reference  [q_r; q_r_d; q_r_dd] (3n)
        └────────────────┘

    Args:
        amplitudes: A_i in rad, frequencies: w_i in rad/s (>= 0), phases: phi_i in rad; each
            one value per joint or one for every joint.
        num_joints: n.
    """

    def __init__(self, amplitudes, frequencies, phases, num_joints):
        Diagram.__init__(self)
        n = num_joints
        a = joint_vector("reference.amplitudes", amplitudes, n)
        w = joint_vector("reference.frequencies", frequencies, n, low=0.0, low_open=False)
        phi = joint_vector("reference.phases", phases, n)
        builder = DiagramBuilder()
        sine = builder.AddSystem(Sine(a, w, phi))
        mux = builder.AddSystem(Multiplexer([n] * 3))
        for d in range(3):
            builder.Connect(sine.get_output_port(d), mux.get_input_port(d))
        builder.ExportOutput(mux.get_output_port(), "reference")
        builder.BuildInto(self)
        self.set_name("reference")


def AddJointSinusoidReference(
    builder: DiagramBuilder,
    amplitudes: Sequence[float],
    frequencies: Sequence[float],
    phases: Sequence[float],
    num_joints: int,
) -> "JointSinusoids":
    """Adds a JointSinusoids and returns it."""
    return builder.AddSystem(JointSinusoids(amplitudes, frequencies, phases, num_joints))


def smoothed_step(initial, final, start, rise_time):
    """The trajectory of a smoothed step per joint (a StackedTrajectory of one
    PiecewisePolynomial per joint): q_i rests at initial[i] until start[i], follows the
    rest-to-rest quintic of ``quintic_through_waypoints`` to final[i] over rise_time, then
    rests there (Drake holds a trajectory's end values outside its time span)."""
    T = check_scalar("rise_time", rise_time, low=0.0)
    end = max(start) + T  # every joint's trajectory spans [0, end]
    stacked = StackedTrajectory(rowwise=True)
    for p0, p1, t0 in zip(initial, final, start):
        times, points = [0.0, t0, t0 + T, end], [p0, p0, p1, p1]
        keep = [0] + [j for j in range(1, 4) if times[j] > times[j - 1] + 1e-12]
        stacked.Append(
            quintic_through_waypoints([times[j] for j in keep], [[points[j] for j in keep]])
        )
    return stacked


def AddStepReference(builder, initial, final, start, rise_time, num_joints):
    """Adds a TrajectorySource giving [q_r; q_r_d; q_r_dd] of ``smoothed_step`` (lists per
    joint or one value for every joint; radians and seconds) and returns it."""
    n = num_joints
    source = builder.AddSystem(
        TrajectorySource(
            smoothed_step(
                joint_vector("reference.initial", initial, n),
                joint_vector("reference.final", final, n),
                joint_vector("reference.start_s", start, n, low=0.0, low_open=False),
                rise_time,
            ),
            output_derivative_order=2,
        )
    )
    source.set_name("reference")
    return source


def chirp_expressions(t, amplitudes, f0, f1, sweep):
    """[q_r; q_r_d; q_r_dd] of q_r,i = A_i sin(phi(t)) as symbolic expressions of ``t``, with
    phi(t) = 2 pi (f0 t + (f1 - f0) t^2 / (2 sweep)) up to t = sweep and a constant
    frequency f1 after: with tt = min(t, sweep) and k = (f1 - f0) / sweep,
    phi = 2 pi (f0 tt + k tt^2 / 2 + f1 (t - tt)), phi' = 2 pi (f0 + k tt),
    phi'' = 2 pi k before sweep and 0 after."""
    k = (f1 - f0) / sweep
    tt = symbolic.min(t, sweep)
    phi = 2.0 * np.pi * (f0 * tt + 0.5 * k * tt * tt + f1 * (t - tt))
    phi_d = 2.0 * np.pi * (f0 + k * tt)
    phi_dd = symbolic.if_then_else(t < sweep, 2.0 * np.pi * k, 0.0)
    sin, cos = symbolic.sin(phi), symbolic.cos(phi)
    q = [A * sin for A in amplitudes]
    qd = [A * cos * phi_d for A in amplitudes]
    qdd = [A * (cos * phi_dd - sin * phi_d * phi_d) for A in amplitudes]
    return q + qd + qdd


def AddChirpReference(builder, amplitudes, start_hz, end_hz, sweep_s, num_joints):
    """Adds the chirp of ``chirp_expressions`` (amplitudes in rad, per joint or one value) as
    a SymbolicVectorSystem of time (C++, no state) and returns it."""
    a = joint_vector("reference.amplitudes", amplitudes, num_joints)
    f0 = check_scalar("reference.start_hz", start_hz, low=0.0, low_open=False)
    f1 = check_scalar("reference.end_hz", end_hz, low=0.0, low_open=False)
    sweep = check_scalar("reference.sweep_s", sweep_s, low=0.0)
    t = symbolic.Variable("t")
    source = builder.AddSystem(
        SymbolicVectorSystem(time=t, output=chirp_expressions(t, a.tolist(), f0, f1, sweep))
    )
    source.set_name("reference")
    return source
