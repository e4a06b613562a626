#!/usr/bin/env python
"""Scenario loading: a load whose texts were read before in this process against a first load
(strict parse, Drake's typed load, validation), measured side by side.

    .venv/bin/python benchmarks/loading.py [--quick] [--out benchmarks/results.json]

Studies, reports and the first-run integrator check load the same few scenarios many times
in one process; the claim is that a load kept from before (``yaml_files.parse_text`` keeps
what a text gave, ``scenario.loading`` a built-in scenario by its files' texts) costs at most a
fifth of a first one. A first load is made by emptying both before it; the two kinds alternate,
so that a change in the machine's load falls on both alike. The figures are medians, per
scenario: each built-in one, and a user's file on a built-in base (``base:``, one key).
"""

import os
import statistics
import sys
import tempfile
import time

from common import machine, run_benchmark

RATIO = 5.0


def _forget():
    from drake_cable_arm import yaml_files
    from drake_cable_arm.scenario import loading

    yaml_files._PARSED.clear()
    loading._BUILTIN_LOADED.clear()


def _timed(load, ref):
    start = time.perf_counter()
    load(ref)
    return time.perf_counter() - start


def measure(repeats):
    from drake_cable_arm.loop.first_run import _builtin_keys
    from drake_cable_arm.scenario import BUILTIN, load_scenario

    folder = tempfile.mkdtemp(prefix="loading-")
    user = os.path.join(folder, "heavier.yaml")
    with open(user, "w", encoding="utf-8") as f:
        f.write("base: paper-experiment-1\nplant: {payload_mass: 0.7}\n")
    cases = {name: name for name in BUILTIN} | {"a user's file on paper-experiment-1": user}
    rows = {}
    for label, ref in cases.items():
        first, again = [], []
        for _ in range(repeats):
            _forget()
            first.append(_timed(load_scenario, ref))
            again.append(_timed(load_scenario, ref))
        rows[label] = {"first_ms": 1e3 * statistics.median(first),
                       "again_ms": 1e3 * statistics.median(again)}  # fmt: skip
    first, again = [], []
    for _ in range(repeats):  # what the first-run check of every study spent on the built-ins
        _forget()
        first.append(_timed(lambda _: _builtin_keys(), None))
        again.append(_timed(lambda _: _builtin_keys(), None))
    keys = {"first_ms": 1e3 * statistics.median(first), "again_ms": 1e3 * statistics.median(again)}
    worst = min(r["first_ms"] / r["again_ms"] for r in rows.values())
    return {
        "claim": f"a load kept from before costs at most 1/{RATIO:g} of a first one",
        "met": worst >= RATIO,
        "repeats": repeats,
        "scenarios": rows,
        "builtin_settings_keys": keys,
        "worst_ratio": worst,
        "machine": machine(),
    }


def print_loading(s):
    from report import header

    header(f"Scenario loading: first against again, median of {s['repeats']}", s)
    for label, r in s["scenarios"].items():
        print(f"  {label}: {r['first_ms']:.1f} ms first, {r['again_ms']:.2f} ms again "
              f"({r['first_ms'] / r['again_ms']:.0f}x)")  # fmt: skip
    k = s["builtin_settings_keys"]
    print(f"  the first-run check's built-in settings keys: {k['first_ms']:.1f} ms first, "
          f"{k['again_ms']:.1f} ms again")  # fmt: skip


def main():
    return run_benchmark(__doc__, "loading", measure, print_loading, (3, 15))


if __name__ == "__main__":
    sys.exit(main())
