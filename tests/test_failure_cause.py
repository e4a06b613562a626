"""A failed run names its verified cause: the two cases of the issue (a delay-unstable loop is
the closed loop's, a step-size failure the integrator's), each checked against an independent
run under the other integrator; what the loop holds that costs stability; the cause in campaign
rows, summaries and tunes; and never integrator advice when the evidence points to the loop."""

import pytest
from pydrake.systems.analysis import SimulatorConfig

from drake_cable_arm.errors import ClosedLoopUnstable, IntegratorFailed, SimulationDiverged
from drake_cable_arm.loop.closed_loop import MakeClosedLoop
from drake_cable_arm.loop.failure import TIGHT_SIMULATOR
from drake_cable_arm.loop.simulate import run_loop
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.run_spec import resolve_run

INTEGRATOR_ADVICE = ("max_step_size", "use_error_control", "simulator.", "check-integrator")


def _delayed(delay, controller="sm_sta", duration=0.5):
    s = load_scenario("paper-simulation")
    s.delay_samples, s.duration = delay, duration
    return s, MakeClosedLoop(resolve_run(s, controller))


def test_a_delay_unstable_loop_is_named_as_the_closed_loop():
    """Issue case 1: sm_sta with three samples of loop delay fails at 0.20 s under the default
    RK2; error-controlled RK5 at 1e-9, run here on its own, fails at the same time."""
    s, loop = _delayed(3)
    with pytest.raises(ClosedLoopUnstable) as info:
        run_loop(loop, s.duration, s.simulator)
    err = info.value
    with pytest.raises(SimulationDiverged) as tight:
        run_loop(loop, s.duration, TIGHT_SIMULATOR, diagnose=False)
    assert err.cause == "closed_loop" and err.joint == 2
    assert err.time == pytest.approx(0.20, abs=0.005)
    assert abs(err.time - tight.value.time) < 0.005  # the evidence, independently
    message = str(err)
    assert message.startswith("closed loop unstable at t = 0.2000 s (joint 2): it diverges ")
    assert "under error-controlled RK5 at accuracy 1e-09" in message
    assert "present in the loop and known to cost stability: loop delay 3 samples (3 ms)" in message
    for advice in INTEGRATOR_ADVICE:
        assert advice not in message, advice


def _stiff_three_joint():
    """A 3-link arm with 100 times stiffer cables, under the default RK2 at 0.25 ms."""
    s = load_scenario("three-joint-demo")
    s.duration = 0.2
    s.plant.motor.Ks = [100 * k for k in s.plant.motor.Ks]
    s.simulator = SimulatorConfig(
        integration_scheme="runge_kutta2", max_step_size=2.5e-4, use_error_control=False
    )
    return s


def test_a_step_size_failure_is_named_as_the_integrator():
    """Issue case 2: the stiff 3-link arm blows up under RK2 at 0.25 ms within 5 ms, while
    error-controlled RK3 (run here on its own) tracks it for the whole run."""
    s = _stiff_three_joint()
    loop = MakeClosedLoop(resolve_run(s, "cnftsm_sta"))
    with pytest.raises(IntegratorFailed) as info:
        run_loop(loop, s.duration, s.simulator)
    err = info.value
    rk3 = SimulatorConfig(
        integration_scheme="runge_kutta3",
        max_step_size=2.5e-4,
        accuracy=1e-6,
        use_error_control=True,
    )
    logs, _ = run_loop(loop, s.duration, rk3)  # no failure: the loop is fine
    assert abs(logs["q_ref"] - logs["q"]).max() < 0.05  # rad, tracking within 3 deg
    assert err.cause == "integrator" and 0.0 < err.time < 0.005
    message = str(err)
    assert message.startswith(f"integrator failed at t = {err.time:.4f} s (joint ")
    assert "RK2 at 0.25 ms diverges" in message
    assert "where error-controlled RK5 at accuracy 1e-09 tracks within " in message
    assert "not the controller" in message and "simulator.use_error_control: true" in message


@pytest.mark.slow
def test_the_stretch_is_re_simulated_from_a_saved_state_shortly_before_the_failure():
    """nftsm_fast with two samples of delay fails at 0.75 s: the check starts from the state
    saved at 0.25 s (not from the start) and still finds the loop unstable."""
    s, loop = _delayed(2, "nftsm_fast", 1.5)
    with pytest.raises(ClosedLoopUnstable) as info:
        run_loop(loop, s.duration, s.simulator)
    message = str(info.value)
    assert info.value.time == pytest.approx(0.753, abs=0.005)
    assert "re-simulated from t = 0.25 s" in message, message
    assert "loop delay 2 samples (2 ms)" in message
    for advice in INTEGRATOR_ADVICE:
        assert advice not in message, advice


def test_what_costs_stability_is_named_only_when_present():
    """A torque limit is named once the logged command exceeded it (with the joint and the
    first time), sensor noise when its std is not zero, the delay when there is one."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    from drake_cable_arm.loop.failure import stability_costs

    def costs(tau_max, noise, delay, t=0.2):
        s = load_scenario("paper-simulation")
        s.plant.tau_max, s.sensor.noise_std_deg, s.delay_samples = tau_max, noise, delay
        loop = MakeClosedLoop(resolve_run(s, "sm_sta"))
        context = loop.CreateDefaultContext(0)
        simulator = Simulator(loop.diagram, context)
        ApplySimulatorConfig(s.simulator, simulator)
        simulator.AdvanceTo(t)
        tau = loop.loggers["tau_m"].FindLog(context).data()
        return stability_costs(loop, context), abs(tau).max(axis=1)

    found, peak = costs([1000.0], [], 0)
    assert found == [] and peak.max() < 1000.0  # a limit that never engaged is not named
    found, peak = costs([2.0, 1000.0], [0.002], 1)
    assert peak[0] > 2.0  # joint 1 passes 2 N m in the first 0.2 s (independently, the log)
    assert found[0] == "loop delay 1 sample (1 ms)"
    assert found[1].startswith("torque limit engaged (joint 1, 2 N m, first at t = ")
    assert found[2] == "sensor noise (std 0.002 deg)"


def test_a_campaign_row_carries_the_cause_the_time_and_the_text():
    from drake_cable_arm.studies.evaluate import evaluate

    row = evaluate({"name": "d3", "duration": 0.5, "delay_samples": 3}, "sm_sta")
    assert row["diverged"] and row["failure"] == "closed_loop"
    assert row["diverged_at"] == pytest.approx(0.2, abs=0.005)
    assert row["failure_error"].startswith("closed loop unstable at t = 0.2000 s")
    ok = evaluate({"name": "d1", "duration": 0.2, "delay_samples": 1}, "sm_sta")
    assert not ok["diverged"] and ok["failure"] == "" and ok["failure_error"] == ""


def test_summaries_count_each_cause():
    from drake_cable_arm.studies.campaign.spec import Campaign
    from drake_cable_arm.studies.campaign.summary import markdown, summary_rows

    def row(sample, failure):
        return {
            "sample": sample,
            "controller": "sm_sta",
            "diverged": bool(failure),
            "diverged_at": 0.1 if failure else float("nan"),
            "failure": failure,
            "failure_error": f"{failure} text" if failure else "",
            "rmse_deg_w0_j1": float("nan") if failure else 1.0,
        }

    rows = [row(0, ""), row(1, "closed_loop"), row(2, "closed_loop"), row(3, "integrator")]
    c = Campaign(scenario=load_scenario("paper-simulation"), controllers=["sm_sta"], samples=4)
    (entry,) = summary_rows(c, rows)
    assert (entry["runs"], entry["diverged"]) == (4, 3)
    assert (entry["closed_loop"], entry["integrator"], entry["controller_error"]) == (2, 1, 0)
    text = markdown(c, rows, [entry])
    assert "closed_loop 2, integrator 1" in text
    title = "Controller 2 (TDE + SM + STA)"  # summary.md names sm_sta by its title
    assert f"- integrator: 1 run; e.g. sample 3 {title}: integrator text" in text


def test_a_tune_stops_on_an_integrator_failure_and_scores_the_others():
    from drake_cable_arm.studies.tune.objective import DIVERGED_COST, run_cost
    from drake_cable_arm.studies.tune.search import stop_on_integrator
    from drake_cable_arm.studies.tune.spec import Objective

    closed = {"sample": 0, "controller": "sm_sta", "diverged": True, "failure": "closed_loop"}
    assert stop_on_integrator([closed]) == [closed]
    assert run_cost(closed, Objective()) == DIVERGED_COST  # a bad candidate
    bad = dict(
        closed,
        sample=3,
        failure="integrator",
        failure_error="integrator failed at t = 0.0040 s",
        diverged_at=0.004,
    )
    with pytest.raises(IntegratorFailed) as info:
        stop_on_integrator([closed, bad])
    assert str(info.value).startswith("tune stopped: a run failed by the integrator")
    assert "(sample 3, sm_sta): integrator failed at t = 0.0040 s" in str(info.value)
