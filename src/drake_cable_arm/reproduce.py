"""The paper's study from one call: every built-in scenario x every controller, then the metric
tables (Markdown and CSV, with the paper's numbers beside ours) and the figures."""

import os
import time
import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor, as_completed

from .controllers import CONTROLLERS
from .figures import plot_scenario
from .metrics import (PAPER_SIMULATION_CLAIM, clip_windows, compute_metrics, metrics_rows,
                      ordering_verdict, paper_table2_rows, payload_change_rows, rows_to_csv,
                      rows_to_markdown)
from .scenario import BUILTIN, load_scenario
from .simulate import atomic_write, run_scenario

WHY_DIFFERENT = (
    "Why ours differ: the paper's Tables 2-3 are hardware measurements on the Polaris-I robot, "
    "whose link model, friction, drives and noise are not published; ours emulate them on the "
    "model card's arm (MODEL.md), with encoder quantisation as the only sensor imperfection and "
    "the experiment gains (Mbar = 0.011-0.012) tuned for that hardware, not for this arm. The "
    "largest single effect we measured is the velocity estimate: the backward difference of "
    "0.045 deg encoders at 1 kHz moves in steps of 0.785 rad/s, and the model card takes it "
    "unfiltered. With a 20 Hz first-order low-pass on it (examples/experiment-1-lowpass.yaml, "
    "sensor.velocity_cutoff_hz: 20) the RMSE over 20-40 s falls to 0.39/0.13 deg (proposed), "
    "0.84/0.26 (Controller 2) and 0.18/0.07 (Controller 3): paper-sized errors, but Controller "
    "3 then leads. Compare the ordering, not the values, and note that it depends on that "
    "filter.\n")


def _run(scenario_ref, controller, duration, out_dir):
    """One run in a worker: simulate, save its logs, return the RunResult."""
    return run_scenario(load_scenario(scenario_ref), controller, duration=duration,
                        out_dir=out_dir)


def _plot(scenario_ref, runs, folder):
    return plot_scenario(load_scenario(scenario_ref), runs, folder)


class _Serial:
    """The executor interface, run in this process (jobs = 1)."""

    def submit(self, fn, *args):
        future = Future()
        future.set_result(fn(*args))
        return future

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def executor(jobs):
    """``jobs`` worker processes (spawned: pydrake is not fork-safe), or this process."""
    if jobs == 1:
        return _Serial()
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))


def run_all(pool, scenarios, controllers, duration=None, out_dir=None, log=print):
    """Runs every (scenario, controller) pair on ``pool``, saving each log into ``out_dir``
    (if given); returns {scenario name: {controller: RunResult}} in the given order.

    ``scenarios`` maps what a worker loads (a built-in name or a YAML path) to the Scenario.
    """
    tasks = [(s, c) for s in scenarios for c in controllers]
    # The longest runs first, so that the workers finish together.
    order = sorted(tasks, key=lambda sc: -scenarios[sc[0]].duration)
    results = {scenario.name: {} for scenario in scenarios.values()}
    start = time.perf_counter()
    futures = [pool.submit(_run, s, c, duration, out_dir) for s, c in order]
    for done, future in enumerate(as_completed(futures), start=1):
        result = future.result()
        results[result.scenario][result.controller] = result
        log(f"[{done}/{len(tasks)}] {result.scenario} / {result.controller}: simulated in "
            f"{result.wall_time:.2f} s (built in {result.build_time:.2f} s)", flush=True)
    log(f"{len(tasks)} runs in {time.perf_counter() - start:.1f} s wall", flush=True)
    return {name: {c: by_c[c] for c in controllers if c in by_c}
            for name, by_c in results.items()}


def write_tables(scenario, runs, out_dir, extra_sections=()):
    """Writes <out>/<scenario>/metrics.md and .csv; returns the Markdown text."""
    m = scenario.metrics
    metrics = [compute_metrics(c, r.logs, m, clip_windows(m.windows, r.logs["t"][-1]))
               for c, r in runs.items()]
    rows = metrics_rows(scenario.name, metrics, m)
    folder = os.path.join(out_dir, scenario.name)
    os.makedirs(folder, exist_ok=True)
    text = [f"## {scenario.name}: {scenario.description}", "",
            "Errors in degrees, torques in N m (tau RMS and total variation over the run); "
            f"convergence: the first time from which |e| < {m.convergence_threshold_deg:g} deg "
            + ("to the end of the run." if m.convergence_hold_s is None
               else f"for {m.convergence_hold_s:g} s."), "",
            rows_to_markdown(rows), ""]
    text += ["Ordering on our runs (RMSE over the last window):"]
    text += [f"- {line}" for line in ordering_verdict(metrics)]
    text += [""] + list(extra_sections)
    md = "\n".join(text).rstrip() + "\n"
    atomic_write(os.path.join(folder, "metrics.md"), lambda f: f.write(md))
    atomic_write(os.path.join(folder, "metrics.csv"), lambda f: f.write(rows_to_csv(rows)))
    return md, metrics


def reproduce(out_dir="results", jobs=None, duration=None, figures=True, log=print):
    """Runs the whole study into ``out_dir`` on ``jobs`` processes (default: one per CPU);
    returns the text of ``out_dir``/tables.md."""
    start = time.perf_counter()
    controllers = list(CONTROLLERS)
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(BUILTIN) * len(controllers)))
    log(f"reproduce: {len(BUILTIN)} scenarios x {len(controllers)} controllers on {jobs} "
        f"process{'es' if jobs > 1 else ''}", flush=True)
    scenarios = {name: load_scenario(name) for name in BUILTIN}
    with executor(jobs) as pool:
        all_runs = run_all(pool, scenarios, controllers, duration=duration, out_dir=out_dir,
                           log=log)
        plots = []
        if figures:
            fig_start = time.perf_counter()
            folder = os.path.join(out_dir, "figures")
            os.makedirs(folder, exist_ok=True)
            plots = [pool.submit(_plot, name, {c: r.logs for c, r in
                                               all_runs[scenario.name].items()}, folder)
                     for name, scenario in scenarios.items()]
        text = _tables(scenarios.values(), all_runs, out_dir)
        if figures:
            paths = [p for future in plots for p in future.result()]
            log(f"{len(paths)} figures in {folder} ({time.perf_counter() - fig_start:.1f} s)",
                flush=True)
    log(f"reproduce finished in {time.perf_counter() - start:.1f} s", flush=True)
    return text


def _tables(scenarios, all_runs, out_dir):
    """Every table of the study, written into ``out_dir``; returns tables.md's text."""
    sections, metrics_of = [], {}
    for scenario in scenarios:
        extra = []
        if scenario.name == "paper-simulation":
            extra = [f"Paper (section V-B, qualitative): {PAPER_SIMULATION_CLAIM}.", ""]
        md, metrics = write_tables(scenario, all_runs[scenario.name], out_dir, extra)
        metrics_of[scenario.name] = metrics
        sections.append(md)
    if "paper-experiment-1" in metrics_of:
        rows = paper_table2_rows(metrics_of["paper-experiment-1"])
        sections.append("## Experiment one beside the paper's Table 2 (20-40 s, degrees)\n\n"
                        + rows_to_markdown(rows) + "\n\n" + WHY_DIFFERENT + "\n")
    if {"paper-experiment-1", "paper-experiment-2"} <= set(metrics_of):
        rows = payload_change_rows(metrics_of["paper-experiment-1"],
                                   metrics_of["paper-experiment-2"])
        sections.append("## Experiment two vs one: change with the 0.5 kg payload (cf. the "
                        "paper's Table 3, which reports the proposed controller)\n\n"
                        + rows_to_markdown(rows) + "\n")
    text = "\n".join(sections)
    atomic_write(os.path.join(out_dir, "tables.md"), lambda f: f.write(text))
    return text
