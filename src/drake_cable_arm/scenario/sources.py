"""The Drake sources a scenario's configuration describes: its reference and its disturbance,
as ``f(builder, n)`` factories that ``loop.closed_loop.BuildClosedLoop`` calls."""

import math

from pydrake.systems.primitives import Sine

from ..errors import ConfigError
from .references import (
    AddChirpReference,
    AddJointSinusoidReference,
    AddQuinticReference,
    AddStepReference,
    AddSumOfSinesReference,
)
from .schema import (
    ChirpReference,
    Disturbance,
    JointSinusoidReference,
    QuinticReference,
    StepReference,
)


def reference_factory(reference):
    """``f(builder, n)`` adding the source of a reference configuration (schema.REFERENCES)."""
    if isinstance(reference, QuinticReference):

        def add(builder, n):
            rows = reference.waypoints_deg
            if len(rows) == 1:
                rows = rows * n
            if len(rows) != n:
                raise ConfigError(
                    f"reference.waypoints_deg has {len(rows)} rows but the arm has {n} joints",
                    path="reference.waypoints_deg",
                )
            return AddQuinticReference(builder, reference.times, [_radians(r) for r in rows])

        return add
    if isinstance(reference, JointSinusoidReference):
        return lambda builder, n: AddJointSinusoidReference(
            builder,
            _radians(reference.amplitudes_deg),
            [2.0 * math.pi * f for f in reference.frequencies_hz],
            _radians(reference.phases_deg),
            n,
        )
    if isinstance(reference, StepReference):
        return lambda builder, n: AddStepReference(
            builder,
            _radians(reference.initial_deg),
            _radians(reference.final_deg),
            reference.start_s,
            reference.rise_time_s,
            n,
        )
    if isinstance(reference, ChirpReference):
        return lambda builder, n: AddChirpReference(
            builder,
            _radians(reference.amplitudes_deg),
            reference.start_hz,
            reference.end_hz,
            reference.sweep_s,
            n,
        )
    return lambda builder, n: AddSumOfSinesReference(
        builder,
        _radians(reference.amplitudes_deg),
        [2.0 * math.pi * f for f in reference.frequencies_hz],
        n,
    )


def _radians(values_deg):
    return [math.radians(x) for x in values_deg]


def disturbance_factory(disturbance: Disturbance):
    """``f(builder, n)`` adding tau_d = A sin(2 pi f t), or None when A = 0."""
    if disturbance.amplitude == 0.0:
        return None

    def add(builder, n):
        sine = builder.AddNamedSystem(
            "disturbance",
            Sine(disturbance.amplitude, 2.0 * math.pi * disturbance.frequency_hz, 0.0, n),
        )
        return sine.get_output_port(0)

    return add
