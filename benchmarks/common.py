"""Shared code of the benchmarks: the results file, the record of the machine, clocks, and the
scenario every timing runs.

Each benchmark module measures one claim and stores its numbers as one section of
``benchmarks/results.json`` (``store``); ``report.py`` prints that file.
"""

import argparse
import dataclasses
import json
import os
import platform
import time

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results.json")
SCENARIO = "paper-simulation"
PROPOSED = "cnftsm_sta"


def arguments(doc, quick_help):
    """The benchmark's command line: ``--quick`` (a smoke run) and ``--out`` (the results
    file whose section it replaces; default: print only)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    parser.add_argument("--out", default=None, help=f"results JSON to update (e.g. {RESULTS})")
    return parser


def run_benchmark(doc, name, measure, show, repeats):
    """The ``main`` of a one-section benchmark: ``measure(repeats)`` (``repeats = (quick,
    full)``, by ``--quick``), ``show`` it, and store it as section ``name`` under ``--out``."""
    quick, full = repeats
    args = arguments(doc, f"{quick} repeats instead of {full}").parse_args()
    section = measure(quick if args.quick else full)
    show(section)
    if args.out:
        store(args.out, name, section)
    return 0


def machine():
    """What the numbers were measured on, and when: stored beside every section."""
    from importlib.metadata import version

    return {
        "drake": version("drake"),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg()[0],
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def store(path, name, section):
    """Replaces section ``name`` of the results file ``path`` (created if missing), atomically;
    the other sections are kept."""
    from drake_cable_arm.files import atomic_write

    results = {}
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            results = json.load(f)
    results[name] = section
    text = json.dumps(results, indent=1, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text))


def clocks():
    return time.perf_counter(), time.process_time()


def since(start):
    """(wall, CPU) seconds since ``start = clocks()``."""
    wall, cpu = clocks()
    return wall - start[0], cpu - start[1]


def load(duration=None, **changes):
    """The simulation study, its duration (and any other field) replaced."""
    from drake_cable_arm.scenario import load_scenario

    scenario = load_scenario(SCENARIO)
    if duration is not None:
        changes["duration"] = duration
    return dataclasses.replace(scenario, **changes)
