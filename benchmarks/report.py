#!/usr/bin/env python
"""The report of the benchmarks: prints every section of the results JSON.

    .venv/bin/python benchmarks/report.py [benchmarks/results.json]       (make bench ends so)

Each benchmark module prints its own section the same way when it has measured it.
"""

import json
import sys

from common import PROPOSED, RESULTS


def verdict(met):
    return "MET" if met else "NOT MET"


def header(title, section):
    m = section["machine"]
    print(
        f"\n{title}  ({m['time']}; drake {m['drake']}, {m['cpus']} CPUs, load average "
        f"{m['load_average']:.1f})\n  claim: {section['claim']}: {verdict(section['met'])}"
    )
    if "source" in m:
        print(f"  ({m['source']})")


def print_speed(s):
    header(f"Speed: {s['scenario']}, {s['duration_s']:g} s, best of {s['repeats']}", s)
    print(f"  {'diagram':<24}{'wall s':>8}{'CPU s':>8}{'real time':>11}{'CPU / floor':>13}")
    for name, r in s["rows"].items():
        print(
            f"  {name:<24}{r['wall_s']:>8.2f}{r['cpu_s']:>8.2f}{r['real_time']:>10.1f}x"
            f"{r['over_floor_cpu']:>12.2f}x"
        )
    mb, cf = s["rows"][f"{PROPOSED} multibody"], s["rows"][PROPOSED]
    print(f"  closed-form link model over MultibodyPlant: {mb['cpu_s'] / cf['cpu_s']:.2f}x faster")


def print_accuracy(s):
    header(f"Accuracy: {s['scenario']}, {s['duration_s']:g} s, {s['setting']}", s)
    print(f"  against {s['tight']}")
    for name, r in s["rows"].items():
        print(
            f"  {name:<12}{r['max_dev_deg']:>10.2e} deg  (joint {r['joint']}, "
            f"t = {r['time']:.3f} s)"
        )


def print_campaign(r):
    header(f"Campaign: {r['runs']} runs of {r['duration_s']:g} s, experiment one", r)
    n = r["runs"]
    print(
        f"  direct loop        {r['direct_wall_s']:7.2f} s wall "
        f"({1e3 * r['direct_cpu_s'] / n:.0f} ms CPU per run)\n"
        f"  workers 1          {r['workers1_wall_s']:7.2f} s wall, engine "
        f"{r['engine_pct']:.2f} % of the CPU inside the runs\n"
        f"  workers 2          {r['workers2_wall_s']:7.2f} s wall, {r['speedup_2_over_1']:.2f}x "
        f"over 1 (pool start-up {r['pool_startup_s']:.1f} s included; the workers got "
        f"{r['workers2_cores_used']:.2f} cores)"
    )
    if "pool_spawn_s" in r:
        p = [r[f"pool_{k}_s"] for k in ("spawn", "forkserver_cold", "forkserver")]
        print(f"  pool of 2, 2 tasks spawn {p[0]:.2f} s, forkserver {p[1]:.2f} s (server starting)")
        print(f"                     then {p[2]:.2f} s: {p[0] / p[2]:.1f}x faster than spawn")
    if "dask_speedup_over_1" in r:
        print(f"  Dask LocalCluster  {r['dask_speedup_over_1']:.2f}x over 1 (start-up excluded)")
    else:
        print(f"  Dask LocalCluster  {r.get('dask', 'not measured')}")


def print_startup(s):
    from startup import print_startup as printer

    printer(s)


def print_figures(s):
    from figures import print_figures as printer

    printer(s)


def print_loading(s):
    from loading import print_loading as printer

    printer(s)


PRINTERS = {
    "speed": print_speed,
    "campaign": print_campaign,
    "startup": print_startup,
    "figures": print_figures,
    "loading": print_loading,
}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    path = argv[0] if argv else RESULTS
    with open(path, encoding="utf-8") as f:
        results = json.load(f)
    for name, section in results.items():
        printer = print_accuracy if name.startswith("accuracy") else PRINTERS.get(name)
        if printer is None:
            print(f"\n{name}: (no printer for this section)")
        else:
            printer(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
