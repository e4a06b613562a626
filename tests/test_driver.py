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


def _margin_rounds(study, boundary, done, workers, stop_after=None):
    """Drives ``study.ask`` as the driver does, each task's row stable below ``boundary``
    (a row the judging reads: diverged, verdicts); returns the tasks asked, in rounds."""
    rounds = []
    while (tasks := study.ask(done, workers)) is not None:
        assert tasks and not [t for t in tasks if (t.sample, t.controller) in done]
        rounds.append(tasks)
        for t in tasks:
            value = t.columns["value"]
            done[t.sample, t.controller] = {
                "sample": t.sample,
                "controller": t.controller,
                "diverged": False,
                "verdicts": "growing" if value >= boundary else "bounded",
            }
        if stop_after is not None and len(rounds) == stop_after:
            break
    return rounds


@pytest.mark.parametrize("boundary", [1, 5, 9, 20])
def test_a_margin_asks_round_by_round_and_a_resume_replays_the_same_path(boundary):
    from drake_cable_arm.studies.margin.run import MarginStudy
    from drake_cable_arm.studies.margin.spec import margin_from_data

    spec = margin_from_data(
        {
            "scenario": "paper-experiment-1",
            "controllers": ["sm_sta"],
            "parameter": "delay_samples",
            "range": [0, 12],
        }
    )
    answers = []
    for workers in (1, 3):
        done = {}
        _margin_rounds(MarginStudy(spec), boundary, done, workers)
        (search,) = MarginStudy(spec).searches(done)
        answers.append((search.outcome, search.stable, search.unstable))
    assert answers[0] == answers[1]
    if 0 < boundary <= 12:
        assert answers[0] == ("boundary", boundary - 1, boundary)
    else:
        assert answers[0][0] == "stable"
    # Stopped after two rounds, then resumed from the rows done: nothing asked twice, the
    # same answer, and the rows the plain run asks for.
    done = {}
    first = _margin_rounds(MarginStudy(spec), boundary, done, 1, stop_after=2)
    rest = _margin_rounds(MarginStudy(spec), boundary, done, 1)
    plain = {}
    every = _margin_rounds(MarginStudy(spec), boundary, plain, 1)
    asked = [(t.sample, t.controller) for r in first + rest for t in r]
    assert len(asked) == len(set(asked))
    assert sorted(asked) == sorted((t.sample, t.controller) for r in every for t in r)
    (search,) = MarginStudy(spec).searches(done)
    assert (search.outcome, search.stable, search.unstable) == answers[0]
