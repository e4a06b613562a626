"""Multiple shooting on the Drake plant: the arm the runs use (``plant.cable_arm``, with the
scenario's disturbance and integrator) driven open-loop by the logged torques over short
segments, each from its own initial state.

The plant's parameters are constants compiled into its C++ SymbolicVectorSystem, not Drake
parameters of a context, so a parameter vector is a plant: a worker builds one per parameter
vector it is given (about 20 ms) and keeps the last, and simulates every segment of its task
on that one diagram by resetting the context's time, state and input (no rebuild per segment).
Tasks are plain data so that a spawned worker (``studies.execution.TaskPool``) can run them.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder

from ..plant.cable_arm import AddCableArmPlant
from ..plant.params import PlantConfig
from ..scenario.schema import Disturbance
from ..scenario.sources import disturbance_factory

SIMULATOR_FIELDS = (
    "integration_scheme",
    "max_step_size",
    "accuracy",
    "use_error_control",
)


@dataclass
class ModelSpec:
    """What a worker needs to build the plant of one parameter vector: the plant, the
    disturbance and the integrator (as a tuple of SimulatorConfig fields: pydrake's
    SimulatorConfig cannot be pickled) and the motor torque limit (empty: none)."""

    plant: PlantConfig
    disturbance: Disturbance
    simulator: tuple
    tau_max: tuple = ()

    @staticmethod
    def of(plant, disturbance, simulator: SimulatorConfig, tau_max=()):
        return ModelSpec(
            plant,
            disturbance,
            tuple(getattr(simulator, f) for f in SIMULATOR_FIELDS),
            tuple(float(x) for x in tau_max),
        )


class SegmentSimulator:
    """One plant, its context and simulator, reused for every segment."""

    def __init__(self, spec: ModelSpec):
        builder = DiagramBuilder()
        self.arm = AddCableArmPlant(builder, spec.plant, disturbance_factory(spec.disturbance))
        builder.ExportInput(self.arm.GetInputPort("actuation"), "tau_m")
        builder.ExportOutput(self.arm.GetOutputPort("q"), "q")
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.input = self.diagram.get_input_port(0)
        self.output = self.diagram.get_output_port(0)
        self.simulator = Simulator(self.diagram, self.context)
        config = SimulatorConfig()
        for name, value in zip(SIMULATOR_FIELDS, spec.simulator, strict=True):
            setattr(config, name, value)
        ApplySimulatorConfig(config, self.simulator)
        self.n = self.arm.num_joints
        self.tau_max = np.asarray(spec.tau_max, dtype=float) if spec.tau_max else None

    def run(self, t0, period, tau, x0):
        """q at t0, t0 + h, ..., t0 + L h from the state ``x0`` = [q; v; theta; theta_dot] at
        t0 with ``tau`` (L, n) held over each period: (L + 1, n)."""
        if self.tau_max is not None:
            tau = np.clip(tau, -self.tau_max, self.tau_max)
        n = self.n
        self.context.SetTime(t0)
        self.arm.SetInitialState(self.context, *np.split(np.asarray(x0, dtype=float), 4))
        out = np.empty((len(tau) + 1, n))
        out[0] = self.output.Eval(self.context)
        self.input.FixValue(self.context, tau[0])
        self.simulator.Initialize()
        for k in range(len(tau)):
            self.input.FixValue(self.context, tau[k])
            self.simulator.AdvanceTo(t0 + (k + 1) * period)
            out[k + 1] = self.output.Eval(self.context)
        return out


_CACHE: dict = {}


def simulator_for(spec: ModelSpec) -> SegmentSimulator:
    """The SegmentSimulator of ``spec``, built on first use and kept (the last one only: a fit
    moves on from each parameter vector)."""
    key = repr(spec)
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = SegmentSimulator(spec)
    return _CACHE[key]


def simulate_segments(spec: ModelSpec, t0s, period, taus, x0s):
    """The task of one worker: q of every segment (S, L + 1, n) on the plant of ``spec``;
    ``t0s`` (S,), ``taus`` (S, L, n), ``x0s`` (S, 4n)."""
    sim = simulator_for(spec)
    return np.stack(
        [sim.run(t0, period, tau, x0) for t0, tau, x0 in zip(t0s, taus, x0s, strict=True)]
    )
