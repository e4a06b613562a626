"""Accuracy of a scenario's integrator settings over the whole run, for every controller.

    .venv/bin/python benchmarks/integrator_accuracy.py --scenario three-joint-demo
    .venv/bin/python benchmarks/integrator_accuracy.py --fixed-step runge_kutta2:2.5e-4

For each controller, ``loop.integrator_check.check_integrator`` runs the scenario with its own
``simulator`` settings (or the ``--fixed-step`` ones) and with error-controlled RK5 at
accuracy 1e-9, and reports the largest |q - q_tight| in degrees against the 1e-3 deg goal (the
controller samples at 1 kHz in both runs: the difference is the integrator's alone). This is
``simulate --check-integrator`` over the full duration and all controllers; ``--out`` writes
the table as JSON. Wall times are for orientation only (a shared machine makes them noisy).
Exit 1 when a controller misses the goal.
"""

import argparse
import dataclasses
import json
import sys

from pydrake.systems.analysis import SimulatorConfig

from drake_cable_arm.controllers import CONTROLLERS
from drake_cable_arm.loop.integrator_check import WARN_DEG, check_integrator
from drake_cable_arm.scenario import load_scenario, resolve_run


def check(scenario_ref, controllers, duration=None, simulator=None, log=print):
    """{scenario, setting, tight, worst_deg, rows}; ``simulator`` replaces the scenario's."""
    scenario = load_scenario(scenario_ref)
    if simulator is not None:
        scenario.simulator = simulator
    rows = []
    for controller in controllers:
        result = check_integrator(
            resolve_run(scenario, controller), duration=duration or scenario.duration
        )
        rows.append({"controller": controller, **dataclasses.asdict(result)})
        log(
            f"{controller:<11} {result.max_dev_deg:.2e} deg (joint {result.joint}, "
            f"t = {result.time:.3f} s); tight run {result.tight_wall_s:.1f} s wall",
            flush=True,
        )
    return {
        "scenario": scenario.name,
        "setting": rows[0]["setting"],
        "tight": rows[0]["tight"],
        "goal_deg": WARN_DEG,
        "worst_deg": max(r["max_dev_deg"] for r in rows),
        "rows": rows,
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="three-joint-demo")
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time compared (default: the scenario's)",
    )
    p.add_argument(
        "--fixed-step",
        default=None,
        metavar="SCHEME:STEP",
        help="try a fixed-step setting instead of the scenario's, e.g. runge_kutta2:2.5e-4",
    )
    p.add_argument("--out", default=None, help="JSON file to write")
    args = p.parse_args(argv)
    simulator = None
    if args.fixed_step:
        scheme, step = args.fixed_step.split(":")
        simulator = SimulatorConfig(
            integration_scheme=scheme, max_step_size=float(step), use_error_control=False
        )
    result = check(args.scenario, args.controllers.split(","), args.duration, simulator)
    print(
        f"{result['scenario']}: {result['setting']} against {result['tight']}: worst "
        f"{result['worst_deg']:.2e} deg (goal <= {WARN_DEG:g} deg)"
    )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
    return 0 if result["worst_deg"] <= WARN_DEG else 1


if __name__ == "__main__":
    sys.exit(main())
