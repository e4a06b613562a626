"""Where each simulated millisecond of the default proposed-controller run goes."""

import time

import numpy as np

from common import PROPOSED, Settings, advance, load


def bench_breakdown(s: Settings):
    """Where each simulated millisecond of the default proposed-controller run goes: the same
    diagram with and without its loggers, and the plant alone, interleaved, best of
    ``s.repeats`` in CPU time; plus the simulator's counters and the per-call cost of the
    Python discrete update."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_cable_arm.loop.closed_loop import BuildClosedLoop, MakeClosedLoop
    from drake_cable_arm.plant.cable_arm import AddCableArmPlant
    from drake_cable_arm.scenario import resolve_run
    from drake_cable_arm.scenario.sources import disturbance_factory, reference_factory

    scenario = load(s.duration)
    full = MakeClosedLoop(resolve_run(scenario, PROPOSED))
    # The same closed loop as build_scenario_loop builds, without its VectorLogSinks.
    nolog = BuildClosedLoop(
        PROPOSED,
        scenario.gains,
        reference=reference_factory(scenario.reference),
        plant_config=scenario.plant,
        disturbance=disturbance_factory(scenario.disturbance),
        sensor=scenario.sensor,
        period=scenario.period,
        log=False,
    )
    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder, scenario.plant, None)
    builder.ExportInput(arm.GetInputPort("actuation"), "tau_m")
    plant_only = builder.Build()

    def plant_context():
        context = plant_only.CreateDefaultContext()
        arm.SetInitialState(context)
        plant_only.get_input_port(0).FixValue(context, np.zeros(arm.num_joints))
        return context

    cases = {
        "with loggers": (full.diagram, full.CreateDefaultContext),
        "without loggers": (nolog.diagram, nolog.CreateDefaultContext),
        "plant alone": (plant_only, plant_context),
    }
    cpu_of = {k: [] for k in cases}
    counters = {}
    for _ in range(s.repeats):
        for name, (diagram, make_context) in cases.items():
            cpu = time.process_time()
            _, sim = advance(
                diagram, make_context(), scenario.duration, scenario.simulator, scenario.period
            )
            cpu_of[name].append(time.process_time() - cpu)
            integrator = sim.get_integrator()
            counters[name] = {
                "steps": integrator.get_num_steps_taken(),
                "derivative_evaluations": integrator.get_num_derivative_evaluations(),
                "discrete_updates": sim.get_num_discrete_updates(),
                "publishes": sim.get_num_publishes(),
            }
    out = {
        "duration": scenario.duration,
        "cpu_s": {k: min(v) for k, v in cpu_of.items()},
        "counters": counters,
    }

    # TdeController._update per call, on a context whose inputs are already computed.
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    context = full.CreateDefaultContext()
    simulator = Simulator(full.diagram, context)
    ApplySimulatorConfig(scenario.simulator, simulator)
    simulator.AdvanceTo(min(0.5, scenario.duration / 2))
    ctrl = full.controller
    update = getattr(ctrl, "_update", None)
    if update is not None:
        ctrl_context = ctrl.GetMyContextFromRoot(context)
        values = ctrl.AllocateDiscreteVariables()
        update(ctrl_context, values)
        best = float("inf")
        for _ in range(3):
            start = time.perf_counter()
            for _ in range(s.update_calls):
                update(ctrl_context, values)
            best = min(best, (time.perf_counter() - start) / s.update_calls * 1e6)
        out["update_us_per_call"] = best
    ms = scenario.duration / scenario.period
    c = {k: v / ms * 1e6 for k, v in out["cpu_s"].items()}  # us per simulated ms
    updates = counters["with loggers"]["discrete_updates"] / ms
    total = "total (CPU)"
    per_ms = {
        total: c["with loggers"],
        "plant derivatives + integrator steps (plant alone)": c["plant alone"],
        "Python discrete update (standalone per-call cost)": out.get(
            "update_us_per_call", float("nan")
        )
        * updates,
        "logging (6 VectorLogSinks)": c["with loggers"] - c["without loggers"],
    }
    per_ms["rest (event dispatch, upstream port evaluation, sources)"] = per_ms[total] - sum(
        v for k, v in per_ms.items() if k != total
    )
    out["us_per_simulated_ms"] = per_ms
    return out
