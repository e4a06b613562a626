#!/usr/bin/env python
"""Scenario loading: a load whose texts were read before in this process against a first load
(strict parse, Drake's typed load, validation), measured side by side.

    .venv/bin/python benchmarks/loading.py [--quick] [--out benchmarks/results.json]

Studies, reports and the first-run check load the same few scenarios many times in one
process; the claim is that a kept load (``yaml_files.parse_text`` keeps what a text gave,
``scenario.loading`` a built-in scenario by its files' texts) costs at most a fifth of a first
one, for each built-in and for a user's file on a built-in base. A first load is made by
emptying both; the two kinds alternate, so that a change in the machine's load falls on both
alike. The figures are medians.
"""

import os
import statistics
import sys
import tempfile
import time

from common import machine, run_benchmark

RATIO = 5.0


def _first_and_again(load, repeats):
    """Median ms of ``load()`` after the kept loads are emptied, and right after that."""
    from drake_cable_arm import yaml_files
    from drake_cable_arm.scenario import loading

    times = []
    for _ in range(repeats):
        yaml_files._PARSED.clear()
        loading._BUILTIN_LOADED.clear()
        pair = []
        for _ in range(2):
            start = time.perf_counter()
            load()
            pair.append(1e3 * (time.perf_counter() - start))
        times.append(pair)
    return {
        k: statistics.median(t[i] for t in times) for i, k in enumerate(("first_ms", "again_ms"))
    }


def measure(repeats):
    from drake_cable_arm.loop.first_run import _builtin_keys
    from drake_cable_arm.scenario import BUILTIN, load_scenario

    user = os.path.join(tempfile.mkdtemp(prefix="loading-"), "heavier.yaml")
    with open(user, "w", encoding="utf-8") as f:
        f.write("base: paper-experiment-1\nplant: {payload_mass: 0.7}\n")
    cases = {name: name for name in BUILTIN} | {"a user's file on paper-experiment-1": user}
    rows = {k: _first_and_again(lambda r=r: load_scenario(r), repeats) for k, r in cases.items()}
    worst = min(r["first_ms"] / r["again_ms"] for r in rows.values())
    return {
        "claim": f"a load kept from before costs at most 1/{RATIO:g} of a first one",
        "met": worst >= RATIO,
        "repeats": repeats,
        "scenarios": rows,
        "builtin_settings_keys": _first_and_again(_builtin_keys, repeats),  # every study's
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
