"""Gains for another arm: ``joints`` takes a preset's per-joint gains to an arm with another
joint count (entry i names the preset's joint whose gains joint i takes), checked against the
arm with one-line errors naming ``gains.<controller>.joints``; the 3-joint example scenario runs
the paper's experiment gains."""

import pytest
from numpy.testing import assert_allclose

from conftest import run_in_process
from drake_cable_arm.controllers import load_gains
from drake_cable_arm.controllers.cnftsm_sta import PRESETS
from drake_cable_arm.scenario import load_scenario, resolve_run

EXPERIMENT = PRESETS["paper-experiment"]  # two joints: mu [0.2, 0.1], Mbar [0.011, 0.012], ...


def test_each_joint_takes_the_gains_of_the_preset_joint_it_names():
    g = load_gains("cnftsm_sta", {"preset": "paper-experiment", "joints": [1, 1, 2]})
    for field in ("mu", "k3", "Mbar"):
        paper = list(getattr(EXPERIMENT, field))
        assert list(getattr(g, field)) == [paper[0], paper[0], paper[1]], field
    assert list(g.mu) == [0.2, 0.2, 0.1] and list(g.Mbar) == [0.011, 0.011, 0.012]
    assert g.L == EXPERIMENT.L
    assert list(EXPERIMENT.alpha) == [0.8] and list(g.alpha) == [0.8] * 3  # one: every joint
    swapped = load_gains("cnftsm_sta", {"preset": "paper-experiment", "joints": [2, 1]})
    assert list(swapped.Mbar) == [0.012, 0.011]


def test_fields_listed_with_the_map_are_laid_over_it():
    g = load_gains("sm_sta", {"preset": "paper-experiment", "joints": [2, 1, 1], "k1": [9.0]})
    assert list(g.k1) == [9.0] and list(g.Mbar) == [0.012, 0.011, 0.011]


def test_a_three_joint_arm_runs_the_experiment_gains_mapped():
    run = resolve_run(load_scenario("examples/three-joint-experiment-gains.yaml"), "nftsm_fast")
    assert run.num_joints == 3
    paper = load_gains("nftsm_fast", "paper-experiment")
    assert_allclose(run.gains.Mbar, [paper.Mbar[0], paper.Mbar[0], paper.Mbar[1]])
    assert run.gains_source == "preset paper-experiment with joints"


@pytest.mark.parametrize(
    "joints, message",
    [
        (
            [1, 2],
            "gains.sm_sta.joints = [1, 2] has 2 entries but the arm has 3 joints: give one "
            "source joint per joint of the arm",
        ),
        (
            [1, 1, 3],
            "gains.sm_sta.joints[2] = 3 is outside the allowed range [1, 2]: preset "
            "paper-experiment has gains for 2 joints",
        ),
        ([1, 0, 2], "gains.sm_sta.joints[1] = 0 is outside the allowed range [1, 2]"),
        ([1, 1.5, 2], "gains.sm_sta.joints[1] = 1.5 must be a whole joint number (from 1)"),
        ("x", "gains.sm_sta.joints = 'x' must be a non-empty list of joint numbers"),
    ],
)
def test_a_map_that_does_not_fit_the_arm_or_the_preset_is_one_line(joints, message):
    scenario = load_scenario("three-joint-demo")
    scenario.gains = {"sm_sta": {"preset": "paper-experiment", "joints": joints}}
    with pytest.raises(ValueError) as info:
        resolve_run(scenario, "sm_sta")
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_a_scenario_file_with_a_wrong_map_exits_2_on_one_line(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        "base: three-joint-demo\ngains: {cnftsm_sta: {preset: paper-experiment, joints: [1, 2]}}\n"
    )
    done = run_in_process("validate", path, "--controller", "cnftsm_sta", cwd=tmp_path)
    assert done.returncode == 2
    assert "gains.cnftsm_sta.joints = [1.0, 2.0] has 2 entries but the arm has 3 joints" in (
        done.stdout + done.stderr
    )
    assert "Traceback" not in done.stderr
