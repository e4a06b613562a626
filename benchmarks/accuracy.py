#!/usr/bin/env python
"""Accuracy: a scenario's integrator setting against a tight error-controlled run.

    .venv/bin/python benchmarks/accuracy.py --out benchmarks/results.json   (make bench, ~1 min)
    .venv/bin/python benchmarks/accuracy.py --scenario three-joint-demo
    .venv/bin/python benchmarks/accuracy.py --fixed-step runge_kutta3:5e-4 --quick

Claim: the default integrator (fixed-step RK2 at 0.25 ms) keeps every joint of the simulation
study within 1e-3 deg of error-controlled RK5 at accuracy 1e-9, for every controller, over the
whole run. For each controller ``loop.integrator_check.check_integrator`` (what ``simulate
--check-integrator`` runs) compares q of the two runs; the controller samples at 1 kHz in both,
so the difference is the integrator's alone. ``--scenario`` checks another scenario,
``--fixed-step SCHEME:STEP`` another setting. Exit 1 when a controller misses the goal.
"""

import dataclasses
import sys

from common import SCENARIO, arguments, machine, store


def main(argv=None):
    parser = arguments(__doc__, "the first second only")
    parser.add_argument("--scenario", default=SCENARIO)
    parser.add_argument("--fixed-step", default=None, metavar="SCHEME:STEP")
    args = parser.parse_args(argv)
    from pydrake.systems.analysis import SimulatorConfig

    from drake_cable_arm.controllers import CONTROLLERS
    from drake_cable_arm.loop.integrator_check import WARN_DEG, check_integrator
    from drake_cable_arm.scenario import load_scenario, resolve_run

    scenario = load_scenario(args.scenario)
    if args.fixed_step:
        scheme, step = args.fixed_step.split(":")
        config = SimulatorConfig(
            integration_scheme=scheme, max_step_size=float(step), use_error_control=False
        )
        scenario = dataclasses.replace(scenario, simulator=config)
    duration = 1.0 if args.quick else scenario.duration
    rows = {}
    for controller in CONTROLLERS:
        result = check_integrator(resolve_run(scenario, controller), duration=duration)
        rows[controller] = dataclasses.asdict(result)
    worst = max(r["max_dev_deg"] for r in rows.values())
    section = {
        "machine": machine(),
        "claim": f"largest |q - q_tight| <= {WARN_DEG:g} deg for every controller",
        "scenario": scenario.name,
        "duration_s": duration,
        "setting": next(iter(rows.values()))["setting"],
        "tight": next(iter(rows.values()))["tight"],
        "rows": rows,
        "worst_deg": worst,
        "met": worst <= WARN_DEG,
    }
    if args.out:
        name = "accuracy" if args.scenario == SCENARIO and not args.fixed_step else None
        store(
            args.out, name or f"accuracy {scenario.name} {args.fixed_step or ''}".strip(), section
        )
    from report import print_accuracy

    print_accuracy(section)
    return 0 if section["met"] else 1


if __name__ == "__main__":
    sys.exit(main())
