"""The one study driver (``studies.driver``) and the single-run engine (``studies.evaluate``):
a task travels as a resolved RunSpec, the old import names still work with a warning."""

import pickle
import warnings

import pytest

from drake_cable_arm.scenario import load_scenario, resolve_run
from drake_cable_arm.studies import driver
from drake_cable_arm.studies.evaluate import RunTask, Task, evaluate_task, scenario_text


def test_a_task_pickles_whole_with_its_run_spec():
    scenario = load_scenario("paper-experiment-1")
    run = resolve_run(scenario, "cnftsm_sta", {"k4": [5.0]})
    task = pickle.loads(pickle.dumps(Task(run, 3, {"x": 1.0})))
    assert task.run.key == run.key
    assert task.run.gains_mapping() == run.gains_mapping()
    assert (task.sample, task.columns, task.controller) == (3, {"x": 1.0}, "cnftsm_sta")


def test_a_run_task_is_resolved_in_the_parent_to_the_same_run():
    scenario = load_scenario("paper-experiment-1")
    text = scenario_text(scenario)
    task = RunTask(text, "sm_sta", {"k1": [2.0]}, 4, values={"duration": 0.1}).resolved()
    assert isinstance(task, Task)
    scenario.duration = 0.1
    preset = resolve_run(scenario, "sm_sta").gains_mapping()  # the gains laid over
    direct = resolve_run(scenario, "sm_sta", {**preset, "k1": [2.0]})
    assert task.run.key == direct.key
    assert task.sample == 4


def test_the_runner_refuses_a_task_that_is_not_one():
    with driver.Runner(workers=1) as runner, pytest.raises(TypeError, match=r"tasks\[0\]"):
        runner.map([("not", "a task")])


def test_a_tasks_row_is_the_same_through_the_runner_as_in_process():
    run = resolve_run(load_scenario("paper-experiment-1"), "sm_sta", duration=0.05)
    with driver.Runner(workers=1) as runner:
        (row,) = runner.map([Task(run, 7)])
    direct = evaluate_task(Task(run, 7))
    assert row["sample"] == direct["sample"] == 7
    assert row["rmse_deg_w0_j1"] == direct["rmse_deg_w0_j1"]


@pytest.mark.parametrize("name", ["RunTask", "Runner", "evaluate", "evaluate_task"])
def test_the_old_engine_names_still_load_with_a_deprecation_warning(name):
    from drake_cable_arm.studies import campaign, evaluate

    with pytest.warns(DeprecationWarning, match=f"campaign.{name} is deprecated"):
        old = getattr(campaign, name)
    new = getattr(driver if name == "Runner" else evaluate, name)
    assert old is new
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        from drake_cable_arm.studies.campaign import load_campaign  # not moved: no warning

    assert callable(load_campaign)
