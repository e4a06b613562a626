"""The paper's results are kept through refactoring: the simulation study's q and the emulated
experiments' RMSE, against numbers recorded before the resolved run and Drake's port names came
in (tests/data/paper_reference.json: q every 100 ms of each 15 s simulation run, and the RMSE
per window and joint of each experiment run, all three controllers).

q must agree to 1e-9 rad and the RMSE to 0.1 % (what the restructuring promised: the same
equations, gains and integrator, only wired and resolved differently).
"""

import json
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from drake_cable_arm.reporting.metrics import compute_metrics

# The runs are conftest's paper_logs. The simulation study's are shared with
# tests/test_closed_loop.py (its tests and these share one xdist worker: the group
# "paper_runs"); each experiment run is used by one test alone, so those spread over workers.
REFERENCE = json.loads((Path(__file__).parent / "data" / "paper_reference.json").read_text())
CONTROLLERS = ("cnftsm_sta", "sm_sta", "nftsm_fast")


@pytest.mark.slow
@pytest.mark.xdist_group("paper_runs")
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_simulation_study_q_is_kept(paper_logs, controller):
    q = paper_logs("paper-simulation", controller)[1]["q"][::100]
    assert q.shape == (151, 2)
    assert_allclose(q, REFERENCE["q_every_100ms"][controller], rtol=0, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["paper-experiment-1", "paper-experiment-2"])
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_experiment_rmse_is_kept(paper_logs, scenario, controller):
    run, logs = paper_logs(scenario, controller)
    metrics = compute_metrics(controller, logs, run.metrics, run.windows)
    assert_allclose(metrics.rmse_deg, REFERENCE["rmse_deg"][scenario][controller], rtol=1e-3)
