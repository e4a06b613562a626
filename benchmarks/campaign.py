#!/usr/bin/env python
"""Campaign benchmark: what the campaign engine costs per run, and what parallel workers buy.

    .venv/bin/python benchmarks/campaign.py --out benchmarks/campaign.json   (make bench)
    .venv/bin/python benchmarks/campaign.py --quick                          (smoke run)

The same 24 runs (experiment one shortened to 10 s, 8 samples of the robustness campaign's
plant uncertainty x the three controllers, as a campaign runs them) are timed side by side:

1. direct     in this process, a plain loop: load each sample's scenario, ``run_scenario``,
              ``compute_metrics`` (what a hand-written script does).
2. campaign 1 ``run_campaign(..., workers=1)`` in this process: the same runs plus drawing and
              checking the samples, writing samples/*.yaml, the Parquet parts, merging and the
              summary (no figures). Overhead per run, two ways: side by side, (CPU campaign -
              CPU direct) / runs; and accounted within the campaign run, its CPU time minus
              the CPU time spent inside run_scenario and compute_metrics (the part a direct
              loop also pays), which the machine's load does not skew (goal: < 5 %).
3. campaign 2 ``run_campaign(..., workers=2)``: wall-time speed-up over campaign 1 (goal:
              >= 1.8x on 2 cores), also without the pool's start-up (spawning 2 workers that
              import pydrake), which is timed on its own.
4. dask       the same on a ``distributed.LocalCluster`` of 2 single-threaded worker
              processes (its start-up timed apart), through ``--scheduler``'s code path.

The machine may be shared: the load average is recorded beside every number (wall-time
speed-ups under load are not the machine's), and nothing is asserted.
"""

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
if SRC not in sys.path:
    sys.path.insert(0, SRC)


def spec_text(samples, duration):
    return f"""\
name: bench
scenario: paper-experiment-1
set: {{duration: {duration}, metrics.windows: [[{duration / 2}, {duration}]]}}
controllers: [cnftsm_sta, sm_sta, nftsm_fast]
samples: {samples}
seed: 11
vary:
  plant.motor.J: !UniformVector {{min: [0.35, 0.14], max: [0.65, 0.26]}}
  plant.motor.Ks: !UniformVector {{min: [1.4e4, 7.0e3], max: [2.6e4, 1.3e4]}}
  plant.payload_mass: !Uniform {{min: 0.0, max: 1.0}}
"""


def _import_package():
    import drake_cable_arm.loop.simulate  # noqa: F401 - what a worker's first task imports

    return os.getpid()


class _account:
    """Wraps the named functions (module.attr) to sum the CPU time spent inside them."""

    def __init__(self, names):
        import importlib

        self.cpu, self.saved = 0.0, []
        for name in names:
            module_name, attr = name.rsplit(".", 1)
            module = importlib.import_module(module_name)
            original = getattr(module, attr)

            def timed(*args, _f=original, **kwargs):
                t = time.process_time()
                try:
                    return _f(*args, **kwargs)
                finally:
                    self.cpu += time.process_time() - t

            self.saved.append((module, attr, original))
            setattr(module, attr, timed)

    def restore(self):
        for module, attr, original in self.saved:
            setattr(module, attr, original)


def _children_cpu():
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def clocks():
    return time.perf_counter(), time.process_time()


def since(start):
    wall, cpu = clocks()
    return wall - start[0], cpu - start[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write the numbers as JSON here")
    ap.add_argument("--quick", action="store_true", help="6 runs of 1 s (a smoke run)")
    args = ap.parse_args(argv)
    samples, duration = (2, 1.0) if args.quick else (8, 10.0)
    runs = 3 * samples

    from drake_cable_arm.files import atomic_write
    from drake_cable_arm.loop.simulate import run_scenario
    from drake_cable_arm.reporting.metrics import clip_windows, compute_metrics
    from drake_cable_arm.scenario import resolve_run
    from drake_cable_arm.studies.campaign import load_campaign, plan, run_campaign
    from drake_cable_arm.studies.campaign.run import _local_pool

    tmp = tempfile.mkdtemp(prefix="campaign-bench-")
    quiet = lambda *a, **k: None  # noqa: E731
    result = {"runs": runs, "duration_s": duration, "load_before": os.getloadavg()}
    try:
        spec = os.path.join(tmp, "bench.yaml")
        with open(spec, "w") as f:
            f.write(spec_text(samples, duration))
        campaign = load_campaign(spec)

        # Warm up imports and caches once, outside every timing.
        run_scenario(resolve_run(plan(campaign)[0].scenario, "cnftsm_sta"))

        start = clocks()
        for sample in plan(campaign):
            s = sample.scenario
            for controller in campaign.controllers:
                r = run_scenario(resolve_run(s, controller))
                compute_metrics(
                    controller, r.logs, s.metrics, clip_windows(s.metrics.windows, s.duration)
                )
        result["direct_wall_s"], result["direct_cpu_s"] = since(start)

        # The campaign in this process, with the CPU time spent inside the simulations
        # (run_scenario, compute_metrics) accounted as it goes: what is left is the engine's
        # own cost, measured interleaved with the runs (robust to the machine's load).
        inside = _account(
            [
                "drake_cable_arm.loop.simulate.run_scenario",
                "drake_cable_arm.reporting.metrics.compute_metrics",
            ]
        )
        start = clocks()
        try:
            run_campaign(campaign, os.path.join(tmp, "w1"), workers=1, log=quiet, figures=False)
        finally:
            inside.restore()
        result["campaign1_wall_s"], result["campaign1_cpu_s"] = since(start)
        result["engine_cpu_per_run_ms"] = 1e3 * (result["campaign1_cpu_s"] - inside.cpu) / runs
        result["engine_pct"] = 100 * (result["campaign1_cpu_s"] - inside.cpu) / inside.cpu
        per_run = result["direct_cpu_s"] / runs
        result["overhead_per_run_ms"] = (
            1e3 * (result["campaign1_cpu_s"] - result["direct_cpu_s"]) / runs
        )
        result["overhead_pct"] = 100 * result["overhead_per_run_ms"] / 1e3 / per_run

        start = clocks()
        with _local_pool(2) as pool:  # spawn 2 workers and import the package in each
            pool.map(_import_package, [(), ()])
        result["pool2_startup_s"] = since(start)[0]
        start, children = clocks(), _children_cpu()
        run_campaign(campaign, os.path.join(tmp, "w2"), workers=2, log=quiet, figures=False)
        result["campaign2_wall_s"] = since(start)[0]
        # The workers' CPU time per wall second: the cores the pool actually got (2.0 on an
        # idle 2-core machine; less when other jobs share it, which caps the speed-up).
        result["campaign2_cores_used"] = (_children_cpu() - children) / result["campaign2_wall_s"]
        result["speedup_2_over_1"] = result["campaign1_wall_s"] / result["campaign2_wall_s"]
        result["speedup_2_over_1_without_startup"] = result["campaign1_wall_s"] / max(
            result["campaign2_wall_s"] - result["pool2_startup_s"], 1e-9
        )
        result["load_after_pool"] = os.getloadavg()

        try:
            from distributed import LocalCluster

            start = clocks()
            with LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster:
                result["dask_startup_s"] = since(start)[0]
                start = clocks()
                run_campaign(
                    campaign,
                    os.path.join(tmp, "dask"),
                    scheduler=cluster.scheduler_address,
                    log=quiet,
                    figures=False,
                )
                result["dask_wall_s"] = since(start)[0]
            result["dask_speedup_over_1"] = result["campaign1_wall_s"] / result["dask_wall_s"]
        except Exception as err:  # noqa: BLE001 - reported, the rest stands
            result["dask_error"] = f"{type(err).__name__}: {err}"
        result["load_after"] = os.getloadavg()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    r = result
    lines = [
        f"campaign benchmark: {runs} runs of {duration:g} s, experiment one (load average "
        f"{r['load_before'][0]:.1f} before, {r['load_after'][0]:.1f} after)",
        f"  direct loop, 1 process        {r['direct_wall_s']:7.2f} s wall  "
        f"{r['direct_cpu_s']:7.2f} s CPU  ({1e3 * r['direct_cpu_s'] / runs:.0f} ms CPU per run)",
        f"  campaign, workers 1           {r['campaign1_wall_s']:7.2f} s wall  "
        f"{r['campaign1_cpu_s']:7.2f} s CPU  side by side: {r['overhead_per_run_ms']:+.1f} ms "
        f"per run = {r['overhead_pct']:+.1f} %; accounted in the run: "
        f"{r['engine_cpu_per_run_ms']:.1f} ms per run = {r['engine_pct']:.1f} % "
        f"(goal < 5 %: {'MET' if r['engine_pct'] < 5 else 'NOT MET'})",
        f"  campaign, workers 2           {r['campaign2_wall_s']:7.2f} s wall  speed-up "
        f"{r['speedup_2_over_1']:.2f}x (goal >= 1.8x: "
        f"{'MET' if r['speedup_2_over_1'] >= 1.8 else 'NOT MET'}); without the pool's "
        f"{r['pool2_startup_s']:.1f} s start-up {r['speedup_2_over_1_without_startup']:.2f}x; "
        f"the workers got {r['campaign2_cores_used']:.2f} cores of CPU time per wall second",
    ]
    if "dask_wall_s" in r:
        lines.append(
            f"  Dask LocalCluster, 2 workers  {r['dask_wall_s']:7.2f} s wall  speed-up "
            f"{r['dask_speedup_over_1']:.2f}x (cluster start-up "
            f"{r['dask_startup_s']:.1f} s, not included)"
        )
    else:
        lines.append(f"  Dask LocalCluster: FAILED ({r['dask_error']})")
    print("\n".join(lines))
    if args.out:
        atomic_write(args.out, lambda f: json.dump(r, f, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
