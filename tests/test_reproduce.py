"""``reproduce``'s tables and figures, and the whole study in this process and end to end.

These tests guard against ``write_tables`` / ``scenario_figures`` that do not produce their files
or write numbers other than the metrics of the logs (synthetic logs with a known error), and a
``reproduce`` that leaves a log, table or figure missing, in this process or as a real
subprocess.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from conftest import STUDY_DPI, all_files
from drake_cable_arm.controllers import BUILTIN
from drake_cable_arm.loop.records import RunResult
from drake_cable_arm.reporting.figures import scenario_figures
from drake_cable_arm.reporting.metrics import compute_metrics
from drake_cable_arm.reporting.report import write_tables
from drake_cable_arm.scenario import PAPER_SCENARIOS, load_scenario

CONTROLLERS = ("cnftsm_sta", "sm_sta", "nftsm_fast")
TITLE = {c: BUILTIN[c].title for c in CONTROLLERS}


# --- reproduce: tables and figures on synthetic logs ----------------------------------------


def _synthetic_logs(duration, h, e0_deg, tau_s, ripple_deg):
    """Aligned logs with error e0 exp(-t / tau) + ripple sin(2 pi 1.3 t) degrees."""
    t = np.arange(int(round(duration / h)) + 1) * h
    q_ref = np.column_stack([0.5 * np.sin(0.4 * t), 0.3 * np.sin(0.7 * t)])
    e = np.radians(
        np.outer(np.exp(-t / tau_s), e0_deg) + ripple_deg * np.sin(2 * np.pi * 1.3 * t)[:, None]
    )
    tau_m = np.column_stack([np.cos(t), 0.5 * np.sin(3 * t)])
    return {
        "t": t,
        "q_ref": q_ref,
        "q": q_ref - e,
        "tau_m": tau_m,
        "s": np.zeros_like(q_ref),
        "theta": q_ref - e,
        "H_hat": 0.9 * tau_m,
        "H_true": 0.9 * tau_m + 0.01 * np.cos(5 * t)[:, None],
    }


@pytest.fixture(scope="module")
def synthetic_runs():
    """{controller: logs} of paper-simulation, made to have the paper's ordering: below the
    0.05 deg threshold (e0 exp(-t / tau) + ripple < 0.05) first cnftsm_sta (t ~ 0.3 s), then
    nftsm_fast (~ 0.9 s), last sm_sta (~ 1.6 s); RMSE over 1-15 s, mostly the ripple:
    cnftsm_sta ~ 0.004, sm_sta ~ 0.02, nftsm_fast ~ 0.03 deg."""
    spec = {
        "cnftsm_sta": ([1.0, 0.8], 0.1, 0.005),
        "sm_sta": ([1.0, 0.8], 0.5, 0.01),
        "nftsm_fast": ([1.0, 0.8], 0.2, 0.04),
    }
    return {c: _synthetic_logs(15.0, 0.01, *args) for c, args in spec.items()}


def test_write_tables(tmp_path, synthetic_runs):
    scenario = load_scenario("paper-simulation")
    runs = {c: RunResult(scenario.name, c, logs, 0.0, 0.0) for c, logs in synthetic_runs.items()}
    md, metrics = write_tables(scenario, runs, str(tmp_path), ["Extra section line."])
    folder = tmp_path / scenario.name
    assert all_files(tmp_path) == [f"{scenario.name}/metrics.csv", f"{scenario.name}/metrics.md"]
    text = (folder / "metrics.md").read_text()
    assert text == md
    assert text.startswith(f"## {scenario.name}: {scenario.description}\n")
    assert (
        "| scenario | controller | joint | rmse_deg_0-15s | max_deg_0-15s | rmse_deg_1-15s "
        "| max_deg_1-15s | convergence_s_0.05deg | tau_rms_Nm | tau_total_variation_Nm |" in text
    )
    for joint in (1, 2):
        assert (
            f"- joint {joint}: most precise {TITLE['cnftsm_sta']}, least precise "
            f"{TITLE['nftsm_fast']}; fastest convergence {TITLE['cnftsm_sta']}, slowest "
            f"{TITLE['sm_sta']}"
        ) in text
    assert "Extra section line." in text
    csv = (folder / "metrics.csv").read_text().splitlines()
    assert len(csv) == 1 + 3 * 2
    # The CSV numbers are compute_metrics' on the same logs.
    expected = compute_metrics("sm_sta", synthetic_runs["sm_sta"], scenario.metrics)
    # CSV: the key in `controller` (what scripts read), the title beside it.
    row = next(
        line.split(",")
        for line in csv
        if line.startswith(f"paper-simulation,sm_sta,{TITLE['sm_sta']},2,")
    )
    assert_allclose(
        [float(x) for x in row[4:8]],
        [
            expected.rmse_deg[0, 1],
            expected.max_deg[0, 1],
            expected.rmse_deg[1, 1],
            expected.max_deg[1, 1],
        ],
        rtol=1e-9,
    )
    assert [m.controller for m in metrics] == list(synthetic_runs)


def _experiment_runs(duration):
    return {
        c: _synthetic_logs(duration, 0.02, [1.0, 1.0], 0.5, 0.01 * (i + 1))
        for i, c in enumerate(CONTROLLERS)
    }


def _assert_printed_size(path, dpi):
    """About 7 x 4.25 inches (tight bounding box) at ``dpi``: a row per joint; inputs and s a
    row per joint and controller (6 rows, about 7 x 7.3 inches)."""
    import matplotlib.image

    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000 * (dpi / 300) ** 2
    height, width = matplotlib.image.imread(path).shape[:2]
    stacked = path.endswith(("_inputs.png", "_sliding.png"))
    low, high = (6.5, 7.8) if stacked else (3.6, 4.6)
    assert 6.5 * dpi < width < 7.3 * dpi and low * dpi < height < high * dpi, (path, width, height)


# Every figure of the paper study, by scenario, in the order scenario_figures draws them.
FIGURES = {
    "paper-simulation": [
        "sim_fig1_tracking.png",
        "sim_fig2_errors.png",
        "sim_fig3_inputs.png",
        "sim_fig4_errors_initial.png",
        "sim_fig5_errors_peak.png",
        "sim_fig6_errors_steady.png",
        "sim_sliding.png",
        "sim_tde_estimate.png",
        "sim_tde_error.png",
    ],
    "paper-experiment-1": [
        "exp1_fig8_tracking.png",
        "exp1_fig9_errors.png",
        "exp1_fig10_inputs.png",
        "exp1_fig11_errors_peak.png",
        "exp1_sliding.png",
        "exp1_tde_estimate.png",
        "exp1_tde_error.png",
    ],
    "paper-experiment-2": [
        "exp2_fig12_errors.png",
        "exp2_fig13_inputs.png",
        "exp2_fig14_errors_peak.png",
        "exp2_sliding.png",
        "exp2_tde_estimate.png",
        "exp2_tde_error.png",
    ],
}


def test_plot_scenario_writes_pngs(tmp_path, synthetic_runs):
    """Every figure of the simulation study drawn from 15 s logs at 50 dpi, in order, each of
    its printed size; the experiments' figures (from real runs, at the same dpi) are checked
    the same way in the end-to-end study below, and the size at the default 300 dpi is the
    next test's (one figure: the suite's one check at that dpi)."""
    scenario = load_scenario("paper-simulation")
    files = FIGURES[scenario.name]
    out = tmp_path / "figures"
    paths = [e["path"] for e in scenario_figures(scenario, synthetic_runs, str(out), dpi=50)]
    assert [os.path.basename(p) for p in paths] == files
    # Exactly these files, no hidden temporaries.
    assert sorted(os.listdir(out)) == sorted(files + ["sim_captions.json"])
    for p in paths:
        _assert_printed_size(p, 50)


def test_a_figure_at_the_default_dpi_has_its_printed_size(tmp_path):
    """Experiment two's errors at the default dpi (300, unset): 7 x 4.25 inches at 300 dpi."""
    from drake_cable_arm.reporting.figures import plot_figure

    runs = _experiment_runs(load_scenario("paper-experiment-2").duration)
    path = plot_figure("errors", runs, str(tmp_path / "exp2_errors.png"), title="Errors")
    assert path == str(tmp_path / "exp2_errors.png") and os.listdir(tmp_path) == ["exp2_errors.png"]
    _assert_printed_size(path, 300)


def _check_reproduced(folder, text, figures=True):
    """The whole study's outputs in ``folder`` after 0.2 s runs: logs, tables, 22 figures at
    STUDY_DPI (none with ``figures`` False)."""
    for name in PAPER_SCENARIOS:
        for controller in CONTROLLERS:
            with np.load(folder / name / f"{controller}.npz") as data:
                assert data["t"].shape == (201,) and np.all(np.isfinite(data["q"]))
        assert (folder / name / "metrics.csv").is_file()
    # Windows cut to the 0.2 s run: experiments fall back to [0, 0.2].
    assert "rmse_deg_0-0.2s" in text and "Table 2" in text
    assert (
        "Windows cut to this 0.2 s run (of 40 s): 0-0.2 s instead of the scenario's "
        "20-40 s." in text
    )
    if figures:
        names = sorted(p.name for p in (folder / "figures").iterdir())
        names = [f for f in names if f.endswith(".png")]
        captions = sorted((folder / "figures").glob("*_captions.json"))
        assert [p.name for p in captions] == [
            "exp1_captions.json",
            "exp2_captions.json",
            "sim_captions.json",
        ]
        # At STUDY_DPI (50) the smallest measured is 7.0 kB; a blank figure is under 2 kB.
        sizes = [(folder / "figures" / f).stat().st_size for f in names]
        assert len(names) == 22 and min(sizes) > 5_000, sizes
    else:
        assert not (folder / "figures").exists()
    # No temporary file left behind; the folder's lock stays (empty: its kernel lock went
    # with the run), as the study store's manifest and one record per run.
    assert [p.name for p in folder.rglob(".*")] == [".lock"]
    assert (folder / ".lock").read_text() == ""
    # The manifest holds the study's identity: its hash, every input file's SHA-256 (the
    # paper's three scenarios and the arm's URDF), the canonical study.
    held = json.loads((folder / "reproduce.json").read_text())
    assert held["kind"] == "reproduce" and len(held["hash"]) == 16
    assert sorted(held["inputs"]) == sorted(
        [f"drake_cable_arm/scenario/builtin/{name}.yaml" for name in PAPER_SCENARIOS]
        + ["drake_cable_arm/models/cable_arm_2dof.urdf"]
    )
    assert len(json.loads(held["study"])["runs"]) == 9
    assert len(list((folder / "runs.parquet").glob("part-*.parquet"))) == 9


def test_reproduce_in_this_process(tmp_path):
    """The Python API: reproduce() on 0.2 s runs without worker processes (jobs = 1), its
    tables without figures (drawn by the command in the next test and, in this process, by
    tests/test_study_pages.py's run into a copy of that study)."""
    from drake_cable_arm.studies.reproduce import reproduce

    lines = []
    text = reproduce(
        str(tmp_path),
        jobs=1,
        duration=0.2,
        figures=False,
        log=lambda *a, **k: lines.append(" ".join(map(str, a))),
    )
    assert any("9 runs in" in line for line in lines)
    _check_reproduced(tmp_path, text, figures=False)


@pytest.mark.xdist_group("reproduced_study")
def test_reproduce_end_to_end_in_a_subprocess(reproduced_study):
    """The command as a user runs it (conftest's reproduced_study): two worker processes, 0.2 s
    runs, every figure (each scenario's, of its printed size)."""
    out, proc = reproduced_study
    assert "9 runs in" in proc.stdout and "on 2 processes" in proc.stdout
    assert sorted(os.listdir(out.parent)) == ["results"]
    _check_reproduced(out, proc.stdout)
    # Each scenario's figures, each of its printed size at the study's dpi.
    names = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert names == sorted(f for files in FIGURES.values() for f in files)
    for name in names:
        _assert_printed_size(str(out / "figures" / name), STUDY_DPI)
