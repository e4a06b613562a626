"""Tunes that stop on convergence, restart, and resume from data only.

These tests guard against a tune that spends its whole budget when it has converged, a
``stopped:`` line or convergence.csv that does not say what happened, a resumed converging tune
that differs from an uninterrupted one, restarts that do not run or report, and a resume that
unpickles a planted file. Short scenarios (0.5 s, metrics over 0.25-0.5 s; 0.3 s for restarts and
the study), one run a candidate.
"""

import os
import pickle
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from drake_cable_arm.studies.tune import run_tune_file
from drake_cable_arm.studies.tune.search import plateau

SMOOTH = """\
scenario: paper-experiment-1
set: {duration: 0.5, metrics.windows: [[0.25, 0.5]]}
controller: sm_sta
start: paper-experiment
search:
  k1: [0.1, 10.0]
  eta1: [0.5, 20.0]
objective: {rmse: 1.0}
popsize: 4
budget: 400
stop: {plateau_generations: 3, plateau_tolerance: 0.01}
seed: 2
"""


# Where what is asserted is the machinery (restarts, the paired comparison), not how far a
# tune gets: 0.3 s runs (the smooth tune's convergence keeps its 0.5 s).
SHORT = (
    "set: {duration: 0.5, metrics.windows: [[0.25, 0.5]]}",
    "set: {duration: 0.3, metrics.windows: [[0.15, 0.3]]}",
)


def quiet(*args, **kwargs):
    pass


def write(folder, text, name="smooth.yaml"):
    path = Path(folder) / name
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def converged(tmp_path_factory):
    """The smooth 2-gain tune run through on 1 worker, with its log lines."""
    folder = tmp_path_factory.mktemp("smooth")
    spec = write(folder, SMOOTH)
    lines = []
    (result,) = run_tune_file(
        spec, str(folder / "out"), workers=1, log=lambda s, **k: lines.append(s), dpi=50
    )
    return spec, str(folder / "out"), result, lines


def evaluations(folder):
    return (
        pq.read_table(os.path.join(folder, "evaluations.parquet"))
        .drop(["wall_time", "build_time"])
        .to_pylist()
    )


def test_plateau_rule():
    assert plateau([10.0, 5.0, 4.0], 3, 0.01) == ""  # not yet K generations back
    assert plateau([10.0, 5.0, 4.0, 3.0], 3, 0.01) == ""  # 70 % better than 3 generations ago
    assert "plateau" in plateau([10.0, 4.0, 4.0, 4.0, 3.99], 3, 0.01)  # 0.25 % < 1 %
    assert plateau([10.0, 4.0, 4.0, 4.0, 3.99], 0, 0.01) == ""  # rule off


@pytest.mark.slow
def test_a_smooth_two_gain_tune_stops_on_convergence_well_before_its_budget(converged):
    _, out, result, lines = converged
    (record,) = result.records
    rows = pq.read_table(os.path.join(out, "evaluations.parquet")).to_pylist()
    simulations = sum(1 for r in rows if r["sample"] >= 0)
    assert record.stopped.startswith(("plateau", "pycma"))
    assert simulations <= 400 // 4  # a quarter of the budget at most
    assert len(record.generations) < record.ceiling == 99
    summary = Path(out, "summary.md").read_text()
    assert f"stopped: {record.stopped}" in summary and "stopped: budget" not in summary
    assert result.best_objective < 0.5 * result.start_objective
    # convergence.csv: one row per generation; the best never rises and is the candidates' min.
    import csv

    with open(os.path.join(out, "convergence.csv")) as f:
        conv = list(csv.DictReader(f))
    assert len(conv) == len(record.generations)
    best = [float(r["best"]) for r in conv]
    assert all(b <= a for a, b in zip(best, best[1:]))
    rows = evaluations(out)
    for c in conv:
        g = int(c["generation"])
        values = [r["objective"] for r in rows if r["generation"] == g]
        assert float(c["median"]) == pytest.approx(np.median(values), rel=1e-9)
        assert float(c["best"]) == pytest.approx(
            min(r["objective"] for r in rows if 1 <= r["generation"] <= g), rel=1e-9
        )
    # The plateau rule holds at the stop and did not hold one generation earlier.
    k, tol = 3, 0.01
    assert best[-1 - k] - best[-1] <= tol * best[-1 - k]
    assert best[-2 - k] - best[-2] > tol * best[-2 - k]
    assert os.path.getsize(os.path.join(out, "figures", "convergence.png")) > 0
    assert any("stopped: plateau" in line for line in lines)


@pytest.mark.slow
def test_a_resumed_converging_tune_equals_an_uninterrupted_one(converged, tmp_path):
    spec, out, whole, _ = converged

    def stop_in_the_middle(line, **kwargs):
        if line.startswith("[4/"):
            raise KeyboardInterrupt

    again = str(tmp_path / "out")
    with pytest.raises(KeyboardInterrupt):
        run_tune_file(spec, again, workers=1, log=stop_in_the_middle)
    # A planted pickle where older versions kept their state: resuming must never load it.
    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (os.mkdir, (str(marker),))

    Path(again, "state.pkl").write_bytes(pickle.dumps(Payload()))
    lines = []
    (resumed,) = run_tune_file(
        spec, again, workers=1, log=lambda s, **k: lines.append(s), figures=False
    )
    assert not marker.exists()
    assert "resuming at generation 4" in lines[0]
    assert resumed.best == whole.best and resumed.records[0].stopped == whole.records[0].stopped
    assert evaluations(again) == evaluations(out) or _equal_with_nan(
        evaluations(again), evaluations(out)
    )
    assert Path(again, "convergence.csv").read_text() == Path(out, "convergence.csv").read_text()


def _equal_with_nan(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_equal(x, y)
    return True


def test_a_folder_whose_evaluations_do_not_replay_is_refused(converged, tmp_path, capsys):
    """A part edited behind the tune's back (another candidate's point) is refused, not
    silently continued from a state that is not the optimiser's."""
    import shutil

    import pyarrow as pa

    from drake_cable_arm.cli import main

    spec, out, _, _ = converged
    again = tmp_path / "out"
    shutil.copytree(out, again)
    part = again / "evaluations.parquet" / "part-00002.parquet"
    table = pq.read_table(part).to_pylist()
    for r in table:
        r["x0"] += 1e-9
    stamp = pq.read_schema(part).metadata  # the tune's hash, as the store wrote it
    pq.write_table(pa.Table.from_pylist(table).replace_schema_metadata(stamp), part)
    assert main(["tune", spec, "--out", str(again)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "part-00002.parquet does not replay" in err[0], err
    # The same part without the stamp is not this tune's: refused as such.
    pq.write_table(pa.Table.from_pylist(table), part)
    assert main(["tune", spec, "--out", str(again)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "part-00002.parquet is not a part of this tune" in err[0], err


@pytest.mark.slow
def test_restarts_run_with_twice_the_population_and_report_their_agreement(tmp_path):
    text = (
        SMOOTH.replace("budget: 400", "budget: 25")
        .replace("seed: 2", "seed: 2\nrestarts: 1\nrestart_mode: ipop")
        .replace(SHORT[0], SHORT[1])
    )
    (result,) = run_tune_file(
        write(tmp_path, text), str(tmp_path / "out"), workers=1, log=quiet, figures=False
    )
    first, second = result.records
    assert (first.popsize, second.popsize) == (4, 8) and (first.seed, second.seed) == (2, 3)
    assert second.ceiling == (25 - 1) // 8 == 3
    rows = pq.read_table(str(tmp_path / "out" / "evaluations.parquet")).to_pylist()
    assert {r["restart"] for r in rows if r["generation"] > len(first.generations)} == {1}
    assert max(r["candidate"] for r in rows if r["restart"] == 1) == 8
    summary = Path(tmp_path, "out", "summary.md").read_text()
    assert "2 CMA-ES runs (restart_mode ipop)" in summary
    assert "The runs' bests agree within" in summary
    assert result.best_objective == min(first.best, second.best)


STUDY = """\
scenario: paper-experiment-1
set: {duration: 0.5, metrics.windows: [[0.25, 0.5]]}
start: paper-experiment
objective: {rmse: 1.0, tau_total_variation: 1.0e-5}
robust:
  samples: 2
  worst_weight: 0.5
  vary: {plant.payload_mass: !Uniform {min: 0.0, max: 1.0}}
held_out: {samples: 6, seed: 11}
popsize: 3
budget: 8
seed: 3
controllers:
  sm_sta:
    search: {k1: [0.1, 10.0], eta1: [0.5, 20.0]}
  nftsm_fast:
    search: {K1: [0.1, 20.0], K2: [0.0, 20.0]}
"""


@pytest.mark.slow
def test_a_study_compares_every_arm_on_the_same_held_out_samples_with_scipy(tmp_path):
    import csv

    from scipy.stats import wilcoxon

    out = tmp_path / "out"
    # One worker: the same tune on two workers is tests/test_tune.py's (two_workers_give_...).
    study = write(tmp_path, STUDY.replace(SHORT[0], SHORT[1]), "study.yaml")
    results = run_tune_file(study, str(out), workers=1, log=quiet, figures=False)
    arms = {}
    for c in ("sm_sta", "nftsm_fast"):
        for r in pq.read_table(out / c / "comparison.parquet").to_pylist():
            if r["set"] == "held_out":
                label = f"{c} {'paper' if r['gains'] == 'start' else 'tuned'}"
                arms.setdefault(label, {})[r["sample"]] = r
    assert all(sorted(v) == list(range(6)) for v in arms.values())
    # The same held-out arms for both tunes: sample i is the same scenario whatever the tune.
    from drake_cable_arm.studies.evaluate import scenario_text

    first, second = ([(i, scenario_text(s)) for i, s in r.problem.held_out] for r in results)
    assert first == second and len({text for _, text in first}) == 6

    def metric(label, m):
        rows = [arms[label][i] for i in range(6)]
        if m == "rmse_deg_w0_sum":
            return np.array([r["rmse_deg_w0_j1"] + r["rmse_deg_w0_j2"] for r in rows])
        return np.array([r["tau_tv_j1"] + r["tau_tv_j2"] for r in rows])

    with open(out / "paired.csv") as f:
        paired = list(csv.DictReader(f))
    assert len(paired) == 3 * 6  # 3 metrics x 6 pairs of 4 arms
    checked = 0
    for r in paired:
        if r["metric"] in ("rmse_deg_w0_sum", "tau_tv_sum"):
            a, b = metric(r["a"], r["metric"]), metric(r["b"], r["metric"])
            assert float(r["median_diff"]) == pytest.approx(np.median(a - b), rel=1e-9)
            assert float(r["p_value"]) == pytest.approx(wilcoxon(a, b).pvalue, rel=1e-9)
            checked += 1
    assert checked == 12
    text = (out / "comparison.md").read_text()
    assert "## Paired comparisons on the held-out samples" in text
    assert text.count("stopped: budget") == 2  # budget 8: one generation each, the ceiling
