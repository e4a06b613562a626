#!/usr/bin/env python
"""Figures: the CPU of one figure of each kind, and of the figures of each `reproduce` study,
with how many times each figure is drawn.

    .venv/bin/python benchmarks/figures.py [--quick] [--out benchmarks/results.json]

Each figure is drawn from synthetic data the shape of a real study's (the paper scenarios'
durations at their 1 ms period, three controllers, two joints): the run figures of
reporting/figures.py at 300 dpi (the default), a campaign's box plots, metric lines, heat maps
and winners, a margin study's bars, a tune's three figures and identify's validation figure.
The CPU time (``time.process_time``) of each is the median of ``repeats`` drawings; the draws
are the calls of ``Figure.draw`` one figure costs (a layout measured by drawing, or a saving
that draws twice, shows as 2). The claim: every figure is drawn once.
"""

import os
import statistics
import sys
import tempfile
import time
from types import SimpleNamespace

import numpy as np

from common import machine, run_benchmark

CONTROLLERS = ("cnftsm_sta", "sm_sta", "nftsm_fast")


def synthetic_runs(duration, period=1e-3, n=2, seed=0):
    """{controller: logs} with the signals a run figure reads, ``duration`` s at ``period``."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration / period)) + 1) * period
    runs = {}
    for k, name in enumerate(CONTROLLERS):
        q_ref = np.column_stack([0.5 * np.sin((i + 1) * 0.4 * t) for i in range(n)])
        e = np.radians(0.3 * (k + 1)) * np.exp(-t)[:, None] + 1e-4 * rng.standard_normal(
            (t.size, n)
        )
        tau = np.column_stack([np.cos(t + 0.1 * k)] * n) + 0.05 * rng.standard_normal((t.size, n))
        runs[name] = {
            "t": t,
            "q_ref": q_ref,
            "q": q_ref - e,
            "tau_m": tau,
            "s": e * 10,
            "H_hat": 0.9 * tau,
            "H_true": 0.9 * tau + 0.01 * np.sin(50 * t)[:, None],
        }
    return runs


def counting_draws():
    """A list that ``Figure.draw`` appends to each time it is called (patched in place)."""
    from matplotlib.figure import Figure

    calls = []
    original = Figure.draw
    if not getattr(original, "_counted", False):

        def draw(self, renderer):
            calls.append(1)
            return original(self, renderer)

        draw._counted = True
        Figure.draw = draw
        Figure._draw_calls = calls
    return Figure._draw_calls


def timed(draw, repeats):
    """(median CPU s, draws per figure) of ``repeats`` calls of ``draw()``."""
    calls = counting_draws()
    cpu, draws = [], []
    for _ in range(repeats):
        before, start = len(calls), time.process_time()
        draw()
        cpu.append(time.process_time() - start)
        draws.append(len(calls) - before)
    return statistics.median(cpu), max(draws)


def run_figures(folder):
    """{kind: callable drawing one figure} of the simulation study at 300 dpi."""
    from drake_cable_arm.reporting.figures import plot_figure

    runs = synthetic_runs(15.0)
    kinds = ("tracking", "errors", "inputs", "sliding", "tde_estimate", "tde_error")
    out = {}
    for kind in kinds:
        path = os.path.join(folder, f"{kind}.png")
        out[f"run: {kind}"] = lambda kind=kind, path=path: plot_figure(kind, runs, path, title=kind)
    out["run: errors_peak"] = lambda: plot_figure(
        "errors_peak", runs, os.path.join(folder, "peak.png"), title="peak", window=[1.0, 3.0]
    )
    return out


def campaign_inputs():
    from drake_cable_arm.scenario import load_scenario

    masses, noises = [0.0, 0.5, 1.0], [0.01, 0.05, 0.1]
    campaign = SimpleNamespace(
        controllers=list(CONTROLLERS),
        name="bench",
        num_samples=4,
        vary={"plant.motor.Ks[0]": None},
        grid={"plant.payload_mass": masses, "sensor.noise_std_deg": noises},
        scenario=load_scenario("paper-experiment-1"),
    )
    rng = np.random.default_rng(1)
    rows = []
    for m in masses:
        for s in noises:
            for k in range(4):
                for i, c in enumerate(CONTROLLERS):
                    base = (1.0 + i) * (1 + m) * (1 + 10 * s) * (1 + 0.1 * rng.uniform())
                    rows.append({
                        "controller": c, "diverged": False, "plant.payload_mass": m,
                        "sensor.noise_std_deg": s, "plant.motor.Ks[0]": 1.5e4 + 1e3 * k,
                        "rmse_deg_w0_j1": base, "rmse_deg_w0_j2": 0.5 * base,
                        "max_deg_w0_j1": 3 * base, "max_deg_w0_j2": 2 * base,
                    })  # fmt: skip
    verdicts = {("rmse_deg_w0_j1", (m, s)): "cnftsm_sta" for m in masses for s in noises}
    return campaign, rows, verdicts


def campaign_figures(folder):
    import matplotlib.pyplot as plt

    from drake_cable_arm.reporting import campaign_figures as cf

    campaign, rows, verdicts = campaign_inputs()
    joints = cf._joints(rows)
    args = (plt, campaign, rows, joints, folder, "png", 300)
    return {
        "campaign: rmse_distribution": lambda: cf._plot_distribution(*args),
        "campaign: metrics_vs_parameter": lambda: cf._plot_metric_lines(
            plt, campaign, rows, "plant.payload_mass", folder, "png", 300
        ),
        "campaign: rmse_grid": lambda: cf._plot_grid(*args, verdicts),
        "campaign: winners_grid": lambda: cf._plot_winners(*args, verdicts),
    }


def margin_figure(folder):
    from drake_cable_arm.reporting.margin_figure import plot_margins

    criteria = ("diverged", "growing", "limit_cycle", "saturated")
    margins = [
        {"controller": c, "title": c, "stable_up_to": 2.0 + i, "unstable_from": 2.5 + i,
         "criterion": criteria[(i + j) % 4], "payload": j}
        for i, c in enumerate(CONTROLLERS) for j in range(3)
    ]  # fmt: skip
    path = os.path.join(folder, "margin.png")
    return {
        "margin: bars": lambda: plot_margins(
            margins, "plant.payload_mass", (0, 8), ["payload"], path
        )
    }


def tune_figures(folder):
    from drake_cable_arm.reporting import tune_figures as tf

    rng = np.random.default_rng(2)
    history = [(g, list(10.0 / (1 + g) * (1 + rng.uniform(size=8)))) for g in range(30)]
    records = [
        SimpleNamespace(restart=r, popsize=8 * (r + 1), generations=[
            {"restart_generation": g, "best": 5.0 / (1 + g), "median": 9.0 / (1 + g),
             "sigma": 0.3 * 0.9**g} for g in range(15)])
        for r in range(2)
    ]  # fmt: skip
    t = np.arange(5001) * 1e-3
    traces = {
        "start": (t, np.column_stack([np.sin(t), np.cos(t)])),
        "tuned": (t, 0.3 * np.column_stack([np.sin(t), np.cos(t)])),
    }
    problem = SimpleNamespace(
        spec=SimpleNamespace(compare_unmodified=False), scenario=SimpleNamespace(name="bench")
    )
    result = SimpleNamespace(history=history, start_objective=12.0, traces=traces, problem=problem)
    return {
        "tune: objective": lambda: tf.plot_objective(
            result, os.path.join(folder, "objective.png"), "bench"
        ),
        "tune: convergence": lambda: tf.plot_convergence(
            records, 12.0, "bench", os.path.join(folder, "convergence.png")
        ),
        "tune: errors": lambda: tf.plot_errors(
            result, os.path.join(folder, "tune_errors.png"), "bench"
        ),
    }


def identify_figure(folder):
    from drake_cable_arm.reporting.identify_figure import plot_validation

    t = np.arange(10001) * 1e-3
    measured = np.column_stack([np.sin(t), np.cos(t)])
    predicted = {"start": measured * 1.1, "identified": measured * 1.01}
    path = os.path.join(folder, "identify.png")
    return {"identify: validation": lambda: plot_validation(t, measured, predicted, path)}


def reproduce_studies(folder, sizes):
    """{scenario: callable drawing all its figures} of the paper scenarios at 300 dpi, each
    time into a fresh folder (no figure kept), the bytes of its pngs stored in ``sizes``."""
    from drake_cable_arm.reporting.figures import scenario_figures
    from drake_cable_arm.scenario import PAPER_SCENARIOS, load_scenario

    out = {}
    for ref in PAPER_SCENARIOS:
        scenario = load_scenario(ref)
        runs = synthetic_runs(scenario.duration)
        name = f"{ref} ({len(scenario.figures)} figures)"

        def draw(scenario=scenario, runs=runs, name=name):
            with tempfile.TemporaryDirectory(dir=folder) as where:
                paths = [e["path"] for e in scenario_figures(scenario, runs, where)]
                sizes[name] = sum(os.path.getsize(p) for p in paths)

        out[name] = draw
    return out


def measure(repeats):
    with tempfile.TemporaryDirectory() as folder:
        figures = {}
        for make in (run_figures, campaign_figures, margin_figure, tune_figures, identify_figure):
            figures.update(make(folder))
        per_figure = {}
        for name, draw in figures.items():
            draw()  # warm: imports, fonts, caches
            cpu, draws = timed(draw, repeats)
            per_figure[name] = {"cpu_s": cpu, "draws": draws}
        studies, sizes = {}, {}
        for name, draw in reproduce_studies(folder, sizes).items():
            cpu, draws = timed(draw, 1)
            studies[name] = {"cpu_s": cpu, "draws": draws, "png_bytes": sizes[name]}
    return {
        "claim": "every figure drawn once (one Figure.draw per figure saved)",
        "met": all(f["draws"] == 1 for f in per_figure.values()),
        "repeats": repeats,
        "per_figure": per_figure,
        "reproduce": studies,
        "reproduce_cpu_s": sum(s["cpu_s"] for s in studies.values()),
        "machine": machine(),
    }


def print_figures(s):
    from report import header

    header(f"Figures: CPU per figure, median of {s['repeats']}", s)
    for name, f in s["per_figure"].items():
        print(f"  {name:32s} {f['cpu_s']:6.2f} s CPU, drawn {f['draws']}x")
    for name, f in s["reproduce"].items():
        print(
            f"  reproduce {name:32s} {f['cpu_s']:6.2f} s CPU ({f['draws']} draws, "
            f"{f['png_bytes'] / 1e6:.2f} MB of png)"
        )
    print(f"  reproduce, all figures           {s['reproduce_cpu_s']:6.2f} s CPU")


def main():
    return run_benchmark(__doc__, "figures", measure, print_figures, (1, 3))


if __name__ == "__main__":
    sys.exit(main())
