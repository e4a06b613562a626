#!/usr/bin/env python
"""Speed: the default diagram against the all-C++ floor of the same loop.

    .venv/bin/python benchmarks/speed.py --out benchmarks/results.json    (make bench, ~1 min)
    .venv/bin/python benchmarks/speed.py --quick                          (a smoke run)

Claim: the default diagram (``MakeClosedLoop(resolve_run(...))`` of the simulation study,
Python controller updates at 1 kHz) runs at least 10x real time, within 1.5x of the framework
floor: the same CableArmPlant, reference, disturbance, integrator and logged signals (11, through
one Multiplexer and one VectorLogSink, as the default diagram logs them) with Drake's C++
PidController behind a 1 ms ZeroOrderHold in place of our controller. The same
pair is timed with the MultibodyPlant in the loop (``link_model: multibody``) instead of the
closed-form link model the scenario's ``auto`` picks. Interleaved (each repeat runs every
diagram once, so a change of the machine's load hits all alike), best of the repeats, CPU time
beside wall time.
"""

import dataclasses
import sys

from common import PROPOSED, arguments, clocks, load, machine, since, store


def build_floor(scenario):
    """The default diagram's plant, reference, disturbance and log sinks around Drake's
    PidController (kp 400, kd 40) behind a 1 ms ZeroOrderHold; returns (diagram, context)."""
    from pydrake.systems.controllers import PidController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Demultiplexer, ZeroOrderHold

    from drake_cable_arm.loop.closed_loop import add_signal_logs
    from drake_cable_arm.loop.signals import measured_signal_ports
    from drake_cable_arm.plant.cable_arm import AddCableArmPlant
    from drake_cable_arm.scenario.sources import disturbance_factory, reference_factory

    builder = DiagramBuilder()
    arm = AddCableArmPlant(builder, scenario.plant, disturbance_factory(scenario.disturbance))
    n, h = arm.num_joints, scenario.period
    ref = reference_factory(scenario.reference)(builder, n)
    pid = builder.AddSystem(PidController(kp=[400.0] * n, ki=[0.0] * n, kd=[40.0] * n))
    zoh = builder.AddSystem(ZeroOrderHold(h, n))
    split = builder.AddSystem(Demultiplexer([2 * n, n]))
    builder.Connect(ref.get_output_port(0), split.get_input_port())
    builder.Connect(split.get_output_port(0), pid.get_input_port_desired_state())
    builder.Connect(arm.GetOutputPort("state"), pid.get_input_port_estimated_state())
    builder.Connect(pid.get_output_port_control(), zoh.get_input_port())
    builder.Connect(zoh.get_output_port(), arm.GetInputPort("actuation"))
    tau = zoh.get_output_port()
    port = arm.GetOutputPort
    # The signals the default diagram logs, of the same sizes, through the same one sink (tau
    # stands in for the controller's tau_m, s and H_hat).
    add_signal_logs(
        builder,
        {
            "reference": ref.get_output_port(0),
            "q": port("q"),
            "theta": port("theta"),
            **measured_signal_ports(arm),
            **{k: tau for k in ("tau_m", "s", "H_hat")},
        },
        h,
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    arm.SetInitialState(context)
    return diagram, context


def run_floor(scenario):
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    diagram, context = build_floor(scenario)
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator, simulator)
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration + 0.5 * scenario.period)  # run_loop's end time


def main(argv=None):
    args = arguments(__doc__, "1 s runs, one repeat").parse_args(argv)
    from drake_cable_arm import MakeClosedLoop, resolve_run
    from drake_cable_arm.controllers import CONTROLLERS
    from drake_cable_arm.loop.simulate import run_loop

    scenario = load(1.0 if args.quick else None)
    repeats = 1 if args.quick else 3
    multibody = dataclasses.replace(
        scenario, plant=dataclasses.replace(scenario.plant, link_model="multibody")
    )
    cases = {name: (scenario, name) for name in CONTROLLERS}
    cases["floor"] = (scenario, None)
    cases[f"{PROPOSED} multibody"] = (multibody, PROPOSED)
    cases["floor multibody"] = (multibody, None)
    run_loop(MakeClosedLoop(resolve_run(scenario, PROPOSED)), 0.05, scenario.simulator)  # warm-up
    times = {name: [] for name in cases}
    for _ in range(repeats):
        for name, (case, controller) in cases.items():
            if controller is None:
                start = clocks()
                run_floor(case)
            else:
                loop = MakeClosedLoop(resolve_run(case, controller))
                start = clocks()
                run_loop(loop, case.duration, case.simulator)
            times[name].append(since(start))
    rows = {}
    for name, samples in times.items():
        wall, cpu = min(w for w, _ in samples), min(c for _, c in samples)
        rows[name] = {"wall_s": wall, "cpu_s": cpu, "real_time": scenario.duration / wall}
    for name, row in rows.items():
        floor = rows["floor multibody" if name.endswith("multibody") else "floor"]
        row["over_floor_cpu"] = row["cpu_s"] / floor["cpu_s"]
    section = {
        "machine": machine(),
        "claim": "default diagram >= 10x real time and within 1.5x of the C++ floor (CPU)",
        "scenario": scenario.name,
        "duration_s": scenario.duration,
        "repeats": repeats,
        "rows": rows,
        "met": rows[PROPOSED]["real_time"] >= 10 and rows[PROPOSED]["over_floor_cpu"] <= 1.5,
    }
    if args.out:
        store(args.out, "speed", section)
    from report import print_speed

    print_speed(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
