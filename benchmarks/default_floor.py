"""Sections 1 and 2 of the speed benchmark: the default diagram of each controller and the
framework floor (the same plant, reference, disturbance, integrator and log sinks with Drake's
C++ PidController, or a minimal Python PD LeafSystem, in place of the controller)."""

import dataclasses
import time

import numpy as np

from common import PROPOSED, Settings, advance, load, rmse_deg, sim_config_dict

# --------------------------------------------------------------------------------------------
# Section 1: the default diagram


def bench_default_and_floor(s: Settings):
    """Sections 1 and 2, interleaved (each repeat runs every diagram once) so that a change of
    the machine's load hits all of them alike; best of ``s.repeats`` per diagram."""
    from drake_cable_arm.controllers import CONTROLLERS
    from drake_cable_arm.loop.closed_loop import MakeClosedLoop
    from drake_cable_arm.loop.simulate import run_loop
    from drake_cable_arm.scenario import resolve_run

    controller_names = tuple(CONTROLLERS)
    scenario = load(s.duration)
    # Warm-up: first build and run in a process pay for lazy initialisation.
    run_loop(MakeClosedLoop(resolve_run(scenario, PROPOSED)), 0.05, scenario.simulator)
    # The same two diagrams with the MultibodyPlant in the loop (PlantConfig.link_model
    # "multibody") instead of the scenarios' identified closed-form link model.
    multibody = dataclasses.replace(
        scenario, plant=dataclasses.replace(scenario.plant, link_model="multibody")
    )
    samples = {
        name: []
        for name in controller_names
        + ("floor:pid", "floor:python", f"{PROPOSED}@multibody", "floor:pid@multibody")
    }
    logs_of = {}
    for _ in range(s.repeats):
        for name in samples:
            start = time.perf_counter()
            case = multibody if name.endswith("@multibody") else scenario
            name_only = name.split("@")[0]
            if name.startswith("floor:"):
                diagram, context, _ = build_floor(case, name_only.split(":")[1])
                build = time.perf_counter() - start
                cpu = time.process_time()
                wall, _ = advance(
                    diagram, context, scenario.duration, scenario.simulator, scenario.period
                )
            else:
                loop = MakeClosedLoop(resolve_run(case, name_only))
                build = time.perf_counter() - start
                cpu = time.process_time()
                logs_of[name], wall = run_loop(loop, scenario.duration, scenario.simulator)
            samples[name].append((build, wall, time.process_time() - cpu))

    def row(name):
        builds, walls, cpus = zip(*samples[name], strict=True)
        return {
            "build_s": min(builds),
            "simulate_s": min(walls),
            "cpu_s": min(cpus),
            "simulate_all_s": list(walls),
            "cpu_all_s": list(cpus),
            "rtf": scenario.duration / min(walls),
            "rtf_cpu": scenario.duration / min(cpus),
        }

    rows = {}
    for name in controller_names:
        rows[name] = row(name)
        logs = logs_of[name]
        rows[name]["rmse_deg"] = rmse_deg(logs["q_ref"], logs["q"])
    default = {
        "duration": scenario.duration,
        "simulator": sim_config_dict(scenario.simulator),
        "repeats": s.repeats,
        "controllers": rows,
    }
    floor = {"pid": row("floor:pid"), "python": row("floor:python")}
    mb = logs_of[f"{PROPOSED}@multibody"]
    default["multibody"] = {
        PROPOSED: dict(
            row(f"{PROPOSED}@multibody"),
            rmse_deg=rmse_deg(mb["q_ref"], mb["q"]),
            max_dq_vs_closed_form_deg=float(
                np.rad2deg(np.max(np.abs(mb["q"] - logs_of[PROPOSED]["q"])))
            ),
        ),
        "floor_pid": row("floor:pid@multibody"),
    }
    return default, floor, logs_of


# --------------------------------------------------------------------------------------------
# Section 2: the framework floor


def make_python_pd(n, period):
    from pydrake.systems.framework import LeafSystem

    class PythonPD(LeafSystem):
        """The smallest Python controller with the package's port interface: one periodic
        discrete update per period, tau_m = Kp e + Kd e_d, held by its state output port."""

        def __init__(self):
            LeafSystem.__init__(self)
            self._x = self.DeclareVectorInputPort("estimated_state", 2 * n)
            self._r = self.DeclareVectorInputPort("desired_state", 2 * n)
            self._tau = self.DeclareDiscreteState(n)
            self.DeclareStateOutputPort("control", self._tau)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

        def _update(self, context, discrete_state):
            e = self._r.Eval(context) - self._x.Eval(context)
            discrete_state.set_value(self._tau, 400.0 * e[:n] + 40.0 * e[n:])

    return PythonPD()


def build_floor(scenario, kind="pid", log=True):
    """CableArmPlant + the scenario's reference and disturbance + a C++ PID behind a 1 ms ZOH
    (kind "pid") or a minimal Python PD LeafSystem (kind "python"), with the same six
    VectorLogSinks as the default diagram (controller signals: the held tau_m, three times)."""
    from pydrake.systems.controllers import PidController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, ZeroOrderHold

    from drake_cable_arm.plant.cable_arm import AddCableArmPlant
    from drake_cable_arm.scenario.sources import disturbance_factory, reference_factory

    h = scenario.period
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder, scenario.plant, disturbance_factory(scenario.disturbance))
    n = arm.num_joints
    ref = reference_factory(scenario.reference)(builder, n)
    if kind == "pid":
        pid = builder.AddSystem(PidController(kp=[400.0] * n, ki=[0.0] * n, kd=[40.0] * n))
        zoh = builder.AddSystem(ZeroOrderHold(h, n))
        split = builder.AddSystem(Demultiplexer([2 * n, n]))
        builder.Connect(ref.get_output_port(0), split.get_input_port())
        builder.Connect(split.get_output_port(0), pid.get_input_port_desired_state())
        builder.Connect(arm.GetOutputPort("state"), pid.get_input_port_estimated_state())
        builder.Connect(pid.get_output_port_control(), zoh.get_input_port())
        tau = zoh.get_output_port()
    else:
        pd = builder.AddSystem(make_python_pd(n, h))
        split = builder.AddSystem(Demultiplexer([2 * n, n]))
        builder.Connect(ref.get_output_port(0), split.get_input_port())
        builder.Connect(arm.GetOutputPort("state"), pd.GetInputPort("estimated_state"))
        builder.Connect(split.get_output_port(0), pd.GetInputPort("desired_state"))
        tau = pd.GetOutputPort("control")
    builder.Connect(tau, arm.GetInputPort("actuation"))
    if log:
        for port in (
            ref.get_output_port(0),
            arm.GetOutputPort("q"),
            arm.GetOutputPort("theta"),
            tau,
            tau,
            tau,
        ):
            LogVectorOutput(port, builder, h)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    arm.SetInitialState(context)
    return diagram, context, arm
