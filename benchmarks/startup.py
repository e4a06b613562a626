#!/usr/bin/env python
"""Start-up: `drake-cable-arm --help` against a bare import of the pydrake modules every run
needs (`pydrake.systems.framework, pydrake.multibody.plant`), measured side by side.

    .venv/bin/python benchmarks/startup.py [--quick] [--out benchmarks/results.json]

Every subprocess test, every spawned pool worker and every command pays what the package adds
on top of pydrake; the claim is that this is at most 0.3 s. The two commands alternate, each a
fresh interpreter, so that a change in the machine's load falls on both alike; the figure is
the median of the differences of each pair (wall time; the CPU time is recorded beside it).
"""

import resource
import statistics
import subprocess
import sys
import time

from common import machine, run_benchmark

LIMIT_S = 0.3
BARE = [sys.executable, "-c", "import pydrake.systems.framework, pydrake.multibody.plant"]
HELP = [sys.executable, "-m", "drake_cable_arm", "--help"]


def timed(command):
    """(wall, CPU) seconds of one run of ``command`` (CPU: user + system of the child)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def measure(repeats):
    timed(BARE), timed(HELP)  # warm the file cache
    pairs = [(timed(BARE), timed(HELP)) for _ in range(repeats)]
    bare_wall = [b[0] for b, _ in pairs]
    help_wall = [h[0] for _, h in pairs]
    over_wall = [h[0] - b[0] for b, h in pairs]
    over_cpu = [h[1] - b[1] for b, h in pairs]
    return {
        "claim": f"--help within {LIMIT_S} s of the bare pydrake import",
        "met": statistics.median(over_wall) <= LIMIT_S,
        "repeats": repeats,
        "bare_wall_s": statistics.median(bare_wall),
        "help_wall_s": statistics.median(help_wall),
        "over_wall_s": statistics.median(over_wall),
        "over_cpu_s": statistics.median(over_cpu),
        "machine": machine(),
    }


def print_startup(s):
    from report import header

    header(f"Start-up: drake-cable-arm --help, median of {s['repeats']} pairs", s)
    print(
        f"  bare pydrake import {s['bare_wall_s']:.2f} s, --help {s['help_wall_s']:.2f} s: "
        f"{s['over_wall_s']:+.2f} s wall ({s['over_cpu_s']:+.2f} s CPU) over the import"
    )


def main():
    return run_benchmark(__doc__, "startup", measure, print_startup, (3, 15))


if __name__ == "__main__":
    sys.exit(main())
