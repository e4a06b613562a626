#!/usr/bin/env python
"""Campaign scaling: what the campaign engine costs per run, and what parallel workers buy.

    .venv/bin/python benchmarks/campaign.py --out benchmarks/results.json   (make bench, ~2 min)
    .venv/bin/python benchmarks/campaign.py --quick                         (6 runs of 1 s)

Claim: the engine adds < 5 % of CPU per run, and 2 workers on 2 cores run a campaign >= 1.8x
faster than 1. The same 24 runs (experiment one shortened to 10 s, 8 samples of plant
uncertainty x the three controllers) are timed as a plain loop in this process
(``run_scenario`` + ``compute_metrics``), as ``run_campaign(workers=1)`` with the CPU time
spent inside those two functions accounted as it goes (what is left is the engine's own cost,
robust to the machine's load), as ``run_campaign(workers=2)``, and on a Dask ``LocalCluster``
of 2 workers when dask is installed. The workers' CPU seconds per wall second say how many
cores the pool actually got. Timed apart: a 2-worker pool's start and 2 tasks that import what
a run needs, spawned, forked from a forkserver that starts then, and from the one running
(what ``workers=2`` pays), side by side.
"""

import os
import resource
import shutil
import sys
import tempfile

from common import arguments, clocks, machine, since, store

SPEC = """\
name: bench
scenario: paper-experiment-1
set: {{duration: {d}, metrics.windows: [[{h}, {d}]]}}
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
samples: {samples}
seed: 11
vary:
  plant.motor.J: !UniformVector {{min: [0.35, 0.14], max: [0.65, 0.26]}}
  plant.motor.Ks: !UniformVector {{min: [1.4e4, 7.0e3], max: [2.6e4, 1.3e4]}}
  plant.payload_mass: !Uniform {{min: 0.0, max: 1.0}}
"""
INSIDE = ("loop.simulate.run_scenario", "reporting.metrics.compute_metrics")


class Accounted:
    """Sums the CPU time spent inside the functions ``INSIDE`` of the package while active."""

    def __enter__(self):
        import importlib
        import time

        self.cpu, self.saved = 0.0, []
        for name in INSIDE:
            module_name, attr = name.rsplit(".", 1)
            module = importlib.import_module("drake_cable_arm." + module_name)
            original = getattr(module, attr)

            def timed(*a, _f=original, **k):
                t = time.process_time()
                try:
                    return _f(*a, **k)
                finally:
                    self.cpu += time.process_time() - t

            self.saved.append((module, attr, original))
            setattr(module, attr, timed)
        return self

    def __exit__(self, *exc):
        for module, attr, original in self.saved:
            setattr(module, attr, original)


def _import_package():
    import drake_cable_arm.loop.simulate  # noqa: F401 - what a worker's first task imports


def children_cpu():
    """CPU s of the ended children, and of the forkserver's (it reaps the workers it forked;
    /proc/PID/stat: cutime and cstime, fields 16 and 17, in clock ticks)."""
    from multiprocessing.forkserver import _forkserver

    usage, ticks = resource.getrusage(resource.RUSAGE_CHILDREN), 0
    if os.path.exists(stat := f"/proc/{_forkserver._forkserver_pid}/stat"):
        with open(stat) as f:
            ticks = sum(map(int, f.read().rsplit(")", 1)[1].split()[13:15]))
    return usage.ru_utime + usage.ru_stime + ticks / os.sysconf("SC_CLK_TCK")


def main(argv=None):
    args = arguments(__doc__, "6 runs of 1 s").parse_args(argv)
    samples, duration = (2, 1.0) if args.quick else (8, 10.0)
    from drake_cable_arm.loop.simulate import run_scenario
    from drake_cable_arm.reporting.metrics import compute_metrics
    from drake_cable_arm.scenario import resolve_run
    from drake_cable_arm.studies.campaign import load_campaign, plan, run_campaign
    from drake_cable_arm.studies.execution import TaskPool

    quiet = lambda *a, **k: None  # noqa: E731
    tmp = tempfile.mkdtemp(prefix="campaign-bench-")
    r = {"machine": machine(), "runs": 3 * samples, "duration_s": duration}
    r["claim"] = "engine < 5 % CPU per run; 2 workers >= 1.8x over 1"
    try:
        spec = os.path.join(tmp, "bench.yaml")
        with open(spec, "w") as f:
            f.write(SPEC.format(d=duration, h=duration / 2, samples=samples))
        campaign = load_campaign(spec)
        run_scenario(resolve_run(plan(campaign)[0].scenario, "cnftsm_sta"))  # warm-up
        start = clocks()
        for sample in plan(campaign):
            for controller in campaign.controllers:
                run = resolve_run(sample.scenario, controller)
                compute_metrics(controller, run_scenario(run).logs, run.metrics)
        r["direct_wall_s"], r["direct_cpu_s"] = since(start)
        with Accounted() as inside:
            start = clocks()
            run_campaign(campaign, os.path.join(tmp, "w1"), workers=1, log=quiet, figures=False)
            r["workers1_wall_s"], r["workers1_cpu_s"] = since(start)
        r["engine_pct"] = 100 * (r["workers1_cpu_s"] - inside.cpu) / inside.cpu
        for key in ("spawn", "forkserver_cold", "forkserver"):
            start = clocks()
            with TaskPool(2, key.split("_")[0]) as pool:
                pool.map(_import_package, [(), ()])
            r[f"pool_{key}_s"] = since(start)[0]
        r["pool_startup_s"] = r["pool_forkserver_s"]  # what workers=2 pays
        start, child = clocks(), children_cpu()
        run_campaign(campaign, os.path.join(tmp, "w2"), workers=2, log=quiet, figures=False)
        r["workers2_wall_s"] = since(start)[0]
        r["workers2_cores_used"] = (children_cpu() - child) / r["workers2_wall_s"]
        r["speedup_2_over_1"] = r["workers1_wall_s"] / r["workers2_wall_s"]
        try:
            from distributed import LocalCluster
        except ImportError:
            r["dask"] = "not installed"
        else:
            with LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster:
                start = clocks()
                out = os.path.join(tmp, "dask")
                run_campaign(
                    campaign, out, scheduler=cluster.scheduler_address, log=quiet, figures=False
                )
                r["dask_speedup_over_1"] = r["workers1_wall_s"] / since(start)[0]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    r["met"] = r["engine_pct"] < 5 and r["speedup_2_over_1"] >= 1.8
    if args.out:
        store(args.out, "campaign", r)
    from report import print_campaign

    print_campaign(r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
