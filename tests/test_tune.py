"""drake-cable-arm tune: CMA-ES over gains, under the gain condition, resumable, reported.

Short scenarios (0.6 s, metrics over 0.3-0.6 s) and budgets of 4-14 simulations."""

import glob
import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from numpy.testing import assert_allclose
from pydrake.common.yaml import yaml_load

from conftest import TUNE, all_files, run_in_process
from drake_cable_arm.cli import main
from drake_cable_arm.controllers import load_gains
from drake_cable_arm.controllers.gain_condition import p1
from drake_cable_arm.studies.tune import run_tune_file

SPEC = """\
scenario: paper-experiment-1
set: {{duration: 0.6, metrics.windows: [[0.3, 0.6]]}}
controller: cnftsm_sta
start: paper-experiment
search:
  k1: [0.1, 10.0]
  k4: [0.0, 20.0]
  Mbar: [[0.003, 0.1], [0.003, 0.1]]
objective: {{rmse: 1.0, tau_total_variation: 1.0e-5}}
robust:
  samples: 2
  worst_weight: 0.5
  vary: {{plant.payload_mass: !Uniform {{min: 0.0, max: 1.0}}}}
gain_condition: {{delta1: 0.01, delta2: 0.01}}
popsize: 3
budget: {budget}
seed: {seed}
"""


def write_spec(folder, budget=14, seed=3, text=None):
    path = os.path.join(folder, f"tune-{budget}-{seed}.yaml")
    with open(path, "w") as f:
        f.write(text if text is not None else SPEC.format(budget=budget, seed=seed))
    return path


def quiet(*args, **kwargs):
    pass


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """One uninterrupted tune on 1 worker: 2 start runs + 2 generations x 3 candidates x 2."""
    folder = tmp_path_factory.mktemp("tune")
    spec = write_spec(str(folder))
    out = str(folder / "out")
    # Its figures in svg (png: the other tunes' figures; a png's size: test_figures.py).
    (result,) = run_tune_file(spec, out, workers=1, log=quiet, figure_format="svg")
    return spec, out, result


def k4_bound(k1, k2, k3, d1=0.01, d2=0.01):
    """(21)'s bound on k4, written out again from the paper (not the package's function)."""
    P1 = k1 * (k1**2 / 4 - d1) + k1 * (2 * k3 + k1**2 / 2) / 2
    return (k1**3 * (2 * k2 - d2) + (5 * k2**2 + 2 * d2) * P1) / (2 * P1 - k1**3)


def test_tuning_lowers_the_objective_below_the_start(tuned):
    _, out, result = tuned
    assert result.best_objective < result.start_objective
    rows = pq.read_table(os.path.join(out, "evaluations.parquet")).to_pylist()
    runs = [r for r in rows if r["sample"] >= 0]
    assert len(runs) <= 14 and len(runs) == 2 + 2 * sum(
        1 for r in rows if r["sample"] == 0 and r["generation"] > 0
    )
    # Every candidate's objective is mean + 0.5 worst of its two runs' costs.
    for g in (1, 2):
        for c in (1, 2, 3):
            mine = [r for r in runs if (r["generation"], r["candidate"]) == (g, c)]
            if mine:
                costs = [
                    r["rmse_deg_w0_j1"]
                    + r["rmse_deg_w0_j2"]
                    + 1e-5 * (r["tau_tv_j1"] + r["tau_tv_j2"])
                    for r in mine
                ]
                assert_allclose(mine[0]["objective"], np.mean(costs) + 0.5 * max(costs), rtol=1e-12)
    # The best gains file is a mapping of gain fields that the gains dataclass takes.
    path = os.path.join(out, "best_gains.yaml")
    best = yaml_load(filename=path)
    assert set(best) == set(result.best)
    assert_allclose(load_gains("cnftsm_sta", path).Mbar, result.best["Mbar"], rtol=0)
    assert main(["check-gains", "--gains", path, "--delta1", "0.01", "--delta2", "0.01"]) == 0
    for name in ("summary.md", "comparison.parquet"):
        assert os.path.getsize(os.path.join(out, name)) > 0
    figures = sorted(os.listdir(os.path.join(out, "figures")))
    assert figures == ["convergence.svg", "errors.svg", "objective.svg"]
    for name in figures:
        assert Path(out, "figures", name).read_bytes().startswith(b"<?xml")
    summary = Path(out, "summary.md").read_text()
    assert "Gain condition (21)-(22)" in summary and "FAILS" in summary  # the start's k4
    # The tune's page: its summary, both figures with captions, the best gains linked.
    page = Path(out, "index.html").read_text()
    assert '<img src="figures/objective.svg"' in page and '<img src="figures/errors.svg"' in page
    assert page.count("<figcaption>") == 2 and 'href="best_gains.yaml"' in page
    assert "Gain condition (21)-(22)" in page


def test_no_evaluated_candidate_violates_the_gain_condition(tuned):
    _, out, _ = tuned
    rows = pq.read_table(os.path.join(out, "evaluations.parquet")).to_pylist()
    simulated = [r for r in rows if r["sample"] >= 0 and r["generation"] > 0]
    assert simulated
    for r in simulated:
        k1, k2 = r["gains.k1[0]"], r["gains.k2[0]"]
        for j in (0, 1):
            k3, k4 = r[f"gains.k3[{j}]"], r[f"gains.k4[{j}]"]
            assert 2 * p1(k1, k3, 0.01) > k1**3
            assert k4 > k4_bound(k1, k2, k3)
            assert k1 > 2 * 0.01**0.5 and k2 > (2 * 0.01) ** 0.5 / 2 and k3 > 0.01
    # The start violates it (k4 = 1.5 against a bound of ~5.49): run, but never the best.
    start = [r for r in rows if r["generation"] == 0]
    assert not start[0]["feasible"] and 1.5 < k4_bound(1.2, 0.35, 0.15)


def test_two_workers_give_the_same_best_gains(tuned, tmp_path):
    spec, _, serial = tuned
    (parallel,) = run_tune_file(spec, str(tmp_path / "out"), workers=2, log=quiet, figures=False)
    assert parallel.best == serial.best
    assert parallel.best_objective == serial.best_objective
    assert_same_rows(tuned[1], str(tmp_path / "out"))


def test_a_resumed_tune_equals_an_uninterrupted_one(tuned, tmp_path):
    spec, out, whole = tuned

    def stop_after_first_generation(line, **kwargs):
        if line.startswith("[2/3]"):
            raise KeyboardInterrupt

    resumed_dir = str(tmp_path / "out")
    with pytest.raises(KeyboardInterrupt):
        run_tune_file(spec, resumed_dir, workers=1, log=stop_after_first_generation)
    assert not os.path.exists(os.path.join(resumed_dir, "best_gains.yaml"))
    lines = []
    (resumed,) = run_tune_file(
        spec, resumed_dir, workers=1, log=lambda s, **k: lines.append(s), figures=False
    )
    assert "resuming at generation 2" in lines[0]
    assert resumed.best == whole.best
    assert_same_rows(out, resumed_dir)


def assert_same_rows(a, b):
    """The two tunes' evaluations, row by row, bit for bit (NaN equal to NaN), wall times
    aside."""
    rows = [
        pq.read_table(os.path.join(d, "evaluations.parquet"))
        .drop(["wall_time", "build_time"])
        .to_pylist()
        for d in (a, b)
    ]
    assert len(rows[0]) == len(rows[1])
    for x, y in zip(*rows):
        np.testing.assert_equal(x, y)


def test_a_different_spec_into_the_folder_is_refused(tuned, capsys):
    _, out, _ = tuned
    other = write_spec(os.path.dirname(out), budget=14, seed=4)
    assert main(["tune", other, "--out", out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a different tune" in err[0]


@pytest.mark.parametrize(
    "change, expected",
    [
        (("  k1: [0.1, 10.0]", "  k9: [0.1, 10.0]"), "search.k9 is not a gain field"),
        (
            ("  k4: [0.0, 20.0]", "  k4: [20.0, 20.0]"),
            "search.k4 = [20, 20] is not a range: low must be below high",
        ),
        (("controller: cnftsm_sta", "controller: sm_sta\n"), "search.k4 is not a gain field"),
        (
            ("  Mbar: [[0.003, 0.1], [0.003, 0.1]]", "  Mbar: [[0.003, 0.1]]"),
            "search.Mbar has 1 ranges but the arm has 2 joints",
        ),
        (("budget: 14", "budget: 5"), "budget = 5 is too small"),
        (
            ("min: 0.0, max: 1.0", "min: 0.9"),
            "robust.vary.plant.payload_mass: !Uniform needs 'max'",
        ),
        (("seed: 3", "seed: 3\nbogus: 1"), "bogus is not a tune key"),
    ],
)
def test_bad_spec_files_are_refused_by_path(tmp_path, capsys, change, expected):
    text = SPEC.format(budget=14, seed=3).replace(*change)
    assert text != SPEC.format(budget=14, seed=3)
    spec = write_spec(str(tmp_path), text=text)
    assert main(["tune", spec, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and spec in err[0] and expected in err[0], err
    assert not os.path.exists(tmp_path / "out")


def test_a_gain_condition_for_a_controller_without_one_is_refused(tmp_path):
    text = (
        SPEC.format(budget=14, seed=3)
        .replace("controller: cnftsm_sta", "controller: sm_sta")
        .replace("  k4: [0.0, 20.0]\n", "")
    )
    spec = write_spec(str(tmp_path), text=text)
    # In this process: a tune in a fresh interpreter is tests/test_plugin_api.py's.
    done = run_in_process("tune", spec, "--out", tmp_path / "out", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1
    assert f"{spec}: gain_condition: controller sm_sta has no gain condition" in done.stderr
    assert not os.path.exists(tmp_path / "out")


def test_a_dask_cluster_gives_the_same_tune(tuned, tmp_path):
    """The same generations on a real distributed.LocalCluster (in-process workers)."""
    from distributed import Client, LocalCluster

    spec, out, serial = tuned
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        (on_dask,) = run_tune_file(
            spec, str(tmp_path / "out"), scheduler=client, log=quiet, figures=False
        )
    assert on_dask.best == serial.best
    assert_same_rows(out, str(tmp_path / "out"))


def test_start_and_tuned_are_rerun_on_held_out_samples_and_the_unmodified_scenario(tmp_path):
    """held_out and compare_unmodified: every comparison row equals the same run done alone."""
    from drake_cable_arm.scenario import load_scenario
    from drake_cable_arm.studies.evaluate import evaluate, scenario_text

    short = load_scenario("paper-experiment-1")
    short.duration, short.metrics.windows = 1.0, [[0.5, 1.0]]  # the tune's set: 0.6 s
    (tmp_path / "short.yaml").write_text(scenario_text(short))
    # One run a candidate (the held-out arms are drawn from robust.vary all the same): the
    # start and one generation of 3, the smallest budget.
    text = (
        SPEC.format(budget=4, seed=3)
        .replace("  samples: 2\n", "  samples: 1\n")
        .replace("scenario: paper-experiment-1", "scenario: short.yaml")
        + "held_out: {samples: 2, seed: 11}\ncompare_unmodified: true\n"
    )
    (result,) = run_tune_file(
        write_spec(str(tmp_path), text=text),
        str(tmp_path / "out"),
        workers=1,
        log=quiet,
        figures=False,
    )
    rows = pq.read_table(str(tmp_path / "out" / "comparison.parquet")).to_pylist()
    assert [(r["gains"], r["set"], r["sample"]) for r in rows] == [
        ("start", "held_out", 0),
        ("start", "held_out", 1),
        ("start", "unmodified", 0),
        ("tuned", "held_out", 0),
        ("tuned", "held_out", 1),
        ("tuned", "unmodified", 0),
    ]
    for r in rows:
        if r["set"] == "unmodified":
            gains = result.problem.start if r["gains"] == "start" else result.best
            alone = evaluate(
                scenario_text(load_scenario(str(tmp_path / "short.yaml"))), "cnftsm_sta", gains, 0
            )
            for key in ("rmse_deg_w0_j1", "rmse_deg_w0_j2", "tau_tv_j1", "tau_tv_j2"):
                assert r[key] == alone[key]
    held = [r for r in rows if r["set"] == "held_out"]
    assert held[0]["tau_tv_j1"] != held[1]["tau_tv_j1"]  # two different arms
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "Held-out: 2 samples drawn with seed 11" in summary
    assert "duration 1 s" in summary


def test_a_damaged_evaluations_part_is_refused_by_name(tuned, tmp_path, capsys):
    """A truncated evaluations part (a disk full, a copy cut short): resuming names the file
    in one line, exit 2, and touches nothing; removing it lets the tune run again."""
    import shutil

    from drake_cable_arm.cli import main

    spec, out, _ = tuned
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    part = copy / "evaluations.parquet" / "part-00000.parquet"
    part.write_bytes(part.read_bytes()[:100])
    before = sorted(p.name for p in copy.iterdir())
    assert main(["tune", spec, "--out", str(copy), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "evaluations.parquet/part-00000.parquet is damaged" in err[0]
    assert sorted(p.name for p in copy.iterdir()) == before


@pytest.mark.parametrize(
    "content, says",
    [("{}", "tune.json holds no tune hash"), ('{"dig', "tune.json is damaged")],
)
def test_a_damaged_tune_json_is_named_in_one_line(tuned, tmp_path, capsys, content, says):
    import shutil

    from drake_cable_arm.cli import main

    spec, out, _ = tuned
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    (copy / "tune.json").write_text(content)
    assert main(["tune", spec, "--out", str(copy), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0] and "empty the folder" in err[0]


def test_runs_carry_their_verdict_and_a_folder_without_it_continues_its_own_columns(
    tuned, tmp_path
):
    """Every evaluation has its run's verdict; a folder written before runs had verdicts
    (its parts lacking them) continues with the columns its first generation stored, so that
    its parts keep one schema, and tunes to the same gains (the objective does not use it)."""
    import shutil

    import pyarrow as pa

    _, out, whole = tuned
    rows = pq.read_table(os.path.join(out, "evaluations.parquet")).to_pylist()
    runs = [r for r in rows if r["sample"] >= 0]
    assert {r["verdict"] for r in runs} <= {"diverged", "growing", "limit_cycle", "bounded"}
    assert all((r["verdict"] == "diverged") == r["diverged"] for r in runs)
    assert runs[0]["verdict"] == "bounded"  # the start: the paper's gains
    old = str(tmp_path / "old")
    shutil.copytree(out, old)
    parts = sorted(glob.glob(os.path.join(old, "evaluations.parquet", "part-*.parquet")))
    os.unlink(parts[-1])  # the last generation is run again
    for part in parts[:-1]:
        table = pq.read_table(part)
        keep = [n for n in table.schema.names if not n.startswith("verdict")]
        pq.write_table(
            pa.Table.from_pylist(table.select(keep).to_pylist()).replace_schema_metadata(
                table.schema.metadata
            ),
            part,
        )
    spec = write_spec(str(tmp_path))
    (resumed,) = run_tune_file(spec, old, workers=1, log=quiet, figures=False)
    assert resumed.best == whole.best
    last = pq.read_table(parts[-1])
    assert not [n for n in last.schema.names if n.startswith("verdict")]


def test_a_tunes_tasks_carry_runs_resolved_in_the_parent(tmp_path):
    """A worker gets a whole RunSpec (the sample's arm, the candidate's gains, checked), never
    scenario text to parse and resolve again."""
    from drake_cable_arm.scenario.run_spec import RunSpec
    from drake_cable_arm.studies.evaluate import Task
    from drake_cable_arm.studies.tune import load_tune_file
    from drake_cable_arm.studies.tune.run import prepare

    problem = prepare(load_tune_file(write_spec(str(tmp_path))))
    # search k1 [0.1, 10] (log: 0.1 * 100^0.5 = 1), k4 [0, 20] (linear: 10), Mbar[j] log
    mapping = problem.space.mapping([0.5, 0.5, 0.0, 1.0])
    tasks = problem.tasks(mapping, {"restart": 0, "generation": 1, "candidate": 2})
    assert [t.sample for t in tasks] == [0, 1]
    masses = set()
    for task in tasks:
        assert isinstance(task, Task) and isinstance(task.run, RunSpec)
        gains = task.run.gains_mapping()
        assert_allclose(gains["k1"], [1.0, 1.0], rtol=1e-12)
        assert_allclose(gains["k4"], [10.0, 10.0], rtol=1e-12)
        assert_allclose(gains["Mbar"], [0.003, 0.1], rtol=1e-12)
        assert task.columns["candidate"] == 2 and task.run.duration == 0.6
        masses.add(task.run.scenario.plant.payload_mass)
    assert len(masses) == 2 and all(0.0 <= m <= 1.0 for m in masses)  # two drawn arms


def test_no_figures_skips_each_tunes_figures_and_keeps_the_rest(tmp_path):
    """``tune --no-figures`` (as campaign's and margin's): no figures/, the page without them;
    the gains, summary and convergence table written as ever (the figures with the option
    left out: tests of the module fixture above)."""
    (tmp_path / "t.yaml").write_text(TUNE)
    done = run_in_process(
        "tune", "t.yaml", "--out", "out", "--workers", "1", "--no-figures", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    files = all_files(tmp_path / "out")
    assert {"best_gains.yaml", "summary.md", "convergence.csv", "index.html"} <= set(files)
    assert not [f for f in files if f.startswith("figures")], files
    assert "<img" not in (tmp_path / "out" / "index.html").read_text()
