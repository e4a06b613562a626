"""One run, one truth: the same scenario file gives the same run under every command.

Guards the resolved run (``scenario.resolve_run``): `simulate`, `reproduce`, a one-sample
campaign and the tune's start evaluation each resolve the scenario, its joint count (read from
the URDF) and its gains once and the same way, so they compute the same q (to 1e-12 rad) and the
same metrics. Two arms: the paper's planar 2-joint arm, and the 3-joint arm whose scenario
gives one-value motor lists (which a campaign used to refuse, guessing the joint count from
``len(motor.J)``).
"""

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
from numpy.testing import assert_allclose

from drake_cable_arm.cli import main
from drake_cable_arm.loop.records import saved_gains
from drake_cable_arm.reporting.metrics import compute_metrics
from drake_cable_arm.scenario import load_scenario, resolve_run
from drake_cable_arm.studies.campaign import load_campaign, run_campaign
from drake_cable_arm.studies.evaluate import evaluate, evaluate_task, scenario_text
from drake_cable_arm.studies.reproduce import reproduce
from drake_cable_arm.studies.tune import load_tune_file
from drake_cable_arm.studies.tune.run import prepare

CASES = {
    "three-joint-one-value-lists": """\
base: three-joint-demo
name: three-one
duration: 0.3
metrics: {windows: [[0.0, 0.3], [0.1, 0.3]]}
plant:
  motor: {J: [0.5], Ks: [2.0e4], Ds: [30.0]}
""",
    "paper-simulation": """\
base: paper-simulation
name: paper-short
duration: 0.3
metrics: {windows: [[0.0, 0.3], [0.1, 0.3]]}
""",
}
CONTROLLER = "cnftsm_sta"


def quiet(*args, **kwargs):
    pass


def metric_row(metrics, num_joints):
    return {
        f"rmse_deg_w{w}_j{j + 1}": float(metrics.rmse_deg[w, j])
        for w in range(metrics.rmse_deg.shape[0])
        for j in range(num_joints)
    } | {f"tau_tv_j{j + 1}": float(metrics.tau_tv[j]) for j in range(num_joints)}


@pytest.mark.parametrize("case", list(CASES))
def test_every_command_runs_the_same_run(tmp_path, case):
    scenario_file = tmp_path / f"{case}.yaml"
    scenario_file.write_text(CASES[case])
    run = resolve_run(load_scenario(str(scenario_file)), CONTROLLER)
    n = run.num_joints
    assert n == (3 if case.startswith("three") else 2)
    if n == 3:
        assert run.scenario.plant.motor.J == [0.5] * 3
        assert run.scenario.plant.motor.Dm == [0.1, 0.1, 0.02]  # the base's, one per joint

    # simulate
    assert (
        main(
            [
                "simulate",
                "--scenario",
                str(scenario_file),
                "--controller",
                CONTROLLER,
                "--out",
                str(tmp_path / "sim"),
            ]
        )
        == 0
    )
    with np.load(tmp_path / "sim" / run.scenario.name / f"{CONTROLLER}.npz") as data:
        q_sim, logs = data["q"].copy(), {k: data[k].copy() for k in data.files}
    assert q_sim.shape == (301, n)
    expected = metric_row(compute_metrics(CONTROLLER, logs, run.metrics, run.windows), n)

    # reproduce
    reproduce(
        str(tmp_path / "rep"),
        jobs=1,
        figures=False,
        log=quiet,
        scenarios=[str(scenario_file)],
        controllers=[CONTROLLER],
    )
    folder = tmp_path / "rep" / run.scenario.name
    with np.load(folder / f"{CONTROLLER}.npz") as data:
        assert_allclose(data["q"], q_sim, rtol=0, atol=1e-12)
    assert saved_gains(folder / f"{CONTROLLER}.npz") == run.gains_mapping()

    # a one-sample campaign: no vary, no grid, the scenario once
    spec = tmp_path / "campaign.yaml"
    spec.write_text(f"scenario: {scenario_file}\ncontrollers: [{CONTROLLER}]\nsamples: 1\n")
    rows = run_campaign(
        load_campaign(str(spec)), str(tmp_path / "camp"), workers=1, log=quiet, figures=False
    )
    (row,) = rows
    assert not row["diverged"]
    for key, value in expected.items():
        assert row[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
    stored = pq.read_table(tmp_path / "camp" / "runs.parquet").to_pylist()
    assert {k for k in stored[0] if k.startswith("rmse_deg_")} == {
        k for k in expected if k.startswith("rmse_deg_")
    }  # the schema holds every joint of the arm (3 for the 3-joint arm), none guessed

    # the tune's start evaluation (the same scenario, its own gains as the start)
    tune_spec = tmp_path / "tune.yaml"
    tune_spec.write_text(
        f"scenario: {scenario_file}\ncontroller: {CONTROLLER}\nstart: paper-simulation\n"
        "search: {k1: [0.1, 10.0]}\npopsize: 3\nbudget: 7\n"
    )
    problem = prepare(load_tune_file(str(tune_spec)))
    (task,) = problem.tasks(problem.start)
    start_row = evaluate_task(task)
    for key, value in expected.items():
        assert start_row[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key

    # and the campaign's sample, re-run alone, is the simulate run
    alone = evaluate(scenario_text(run.scenario), CONTROLLER, None, 0, keep_error=True)
    assert_allclose(
        alone["e_deg"], np.rad2deg(logs["q_ref"] - q_sim), rtol=0, atol=math.degrees(1e-12)
    )
