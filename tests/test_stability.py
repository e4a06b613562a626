"""Stability verdicts (``reporting.stability``): each verdict on a constructed signal whose
growth rate, cycle amplitude and frequency, and share at the torque limit are known in closed
form; then on real closed loops: a bounded run, a diverging one (its verified cause), and the
3-joint arm with the experiment gains, 150 samples of loop delay and a 10 N m limit, a
saturated limit cycle."""

import math
import re

import numpy as np
import pytest

from drake_cable_arm.reporting import stability as st
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.studies.evaluate import evaluate

H = 1e-3  # the loop's sample period


def _t(duration):
    return np.arange(0.0, duration + H / 2, H)


def _deg(x):
    return np.deg2rad(x)


def test_a_decaying_error_is_bounded():
    t = _t(10.0)
    e = 3.0 * np.exp(-t) * np.sin(2 * np.pi * 0.5 * t) + 0.2 * np.sin(2 * np.pi * 0.4 * t)
    tau = np.c_[5.0 + np.sin(t), 2.0 * np.cos(t)]
    v = st.judge(t, _deg(np.c_[e, 0.5 * e]), tau, [10.0, 10.0])
    assert (v.name, v.names) == ("bounded", ["bounded"])
    assert v.saturated_share == 0.0 and v.cycle_deg == 0.0
    assert v.evidence.startswith("bounded: peak |e| ")


def test_a_slow_exponential_growth_under_2_pi_is_growing_at_its_rate():
    # e = 0.5 exp(0.3 t) sin(2 pi 1.5 t) deg: 10 deg at 10 s, far below the 2 pi rad limit.
    t = _t(10.0)
    rate = 0.3
    e = 0.5 * np.exp(rate * t) * np.sin(2 * np.pi * 1.5 * t)
    assert np.abs(e).max() < 11.0
    fitted, factor, envelope = st.growth(t, e)
    assert fitted[0] == pytest.approx(rate, abs=0.02)
    # The windows' mid-times span 5/6 of the last two thirds: 10 * 2/3 * 5/6 s.
    assert factor[0] == pytest.approx(math.exp(rate * 10 * 2 / 3 * 5 / 6), rel=0.05)
    assert envelope.shape == (st.GROWTH_WINDOWS, 1)
    v = st.judge(t, _deg(e), np.zeros_like(t))
    assert v.name == "growing" and "growing" in v.names
    assert v.growth_ratio == pytest.approx(factor[0])
    assert "joint 1 error envelope x" in v.evidence and "1/s" in v.evidence
    slower = 0.5 * np.exp(0.05 * t) * np.sin(2 * np.pi * 1.5 * t)  # x1.3 over the span
    assert st.judge(t, _deg(slower), np.zeros_like(t)).name == "bounded"
    tiny = 1e-3 * e  # grows as fast but ends below GROWTH_FLOOR_DEG: not a concern
    assert st.judge(t, _deg(tiny), np.zeros_like(t)).name == "bounded"


def test_a_saturated_oscillation_is_a_limit_cycle_at_its_frequency_and_saturated():
    # 5 deg at 2 Hz about a slow drift (the trend is removed); whole periods in the last third
    # [4, 6] s, over which the cosine is orthogonal to a line.
    t = _t(6.0)
    f, amp = 2.0, 5.0
    e = amp * np.cos(2 * np.pi * f * t) + 0.3 * t
    tau = np.clip(40.0 * np.sin(2 * np.pi * f * t), -10.0, 10.0)  # bang-bang at the limit
    v = st.judge(t, _deg(e), tau, [10.0])
    assert v.names == ["limit_cycle", "saturated"] and v.name == "limit_cycle"
    # The moving mean over 20 ms keeps sinc(f T) of a sine's amplitude.
    x = math.pi * f * st.LIMIT_CYCLE_SMOOTH_S
    assert v.cycle_deg == pytest.approx(amp * math.sin(x) / x, rel=0.01)
    assert v.cycle_hz == pytest.approx(f, rel=0.01)
    # |40 sin| >= 10 on the share of a period where |sin| >= 1/4.
    share = 1.0 - 2.0 * math.asin(0.25) / math.pi
    assert v.saturated_share == pytest.approx(share, abs=0.01)
    assert "joint 1 error 4.9" in v.evidence and "at 2 Hz" in v.evidence
    assert f"on {100 * share:.0f}% of the samples" in v.evidence
    small = st.judge(t, _deg(0.3 * e), tau / 4.0, [10.0])  # 1.5 deg, 2.5 N m: none counts
    assert small.names == ["bounded"]


def test_a_torque_cycle_counts_and_chattering_noise_does_not():
    t = _t(3.0)
    rng = np.random.default_rng(1)
    quiet = np.zeros((t.size, 1))
    # A sliding mode's chattering: +-30 N m switching at 250 Hz (5 periods per 20 ms), noisy.
    square = 30.0 * np.sign(np.sin(2 * np.pi * 250.0 * t + 0.1))
    chatter = (square + 5.0 * rng.standard_normal(t.size))[:, None]
    assert st.judge(t, quiet, chatter).name == "bounded"
    wave = 8.0 * np.sin(2 * np.pi * 5.0 * t)[:, None]
    v = st.judge(t, quiet, wave + chatter)
    assert v.name == "limit_cycle" and "joint 1 torque" in v.evidence
    amp, hz = map(float, re.search(r"torque ([0-9.]+) N m at ([0-9.]+) Hz", v.evidence).groups())
    assert amp == pytest.approx(8.0, rel=0.1) and hz == pytest.approx(5.0, rel=0.03)
    assert v.cycle_deg == 0.0  # the error does not cycle


def test_cycles_count_only_full_swings_through_both_levels():
    t = _t(2.0)
    x = np.cos(2 * np.pi * 5.0 * t)  # 10 periods: 10 crossings down through -0.9, 10 up
    n, amp, hz = st.cycles(t, x, 0.9)
    assert n == 10 and hz == pytest.approx(5.0, rel=1e-3)
    assert amp == pytest.approx(1.0, rel=1e-3)
    assert st.cycles(t, 0.5 + x, 0.9)[:2] == (n, amp)  # the mean is removed with the trend
    assert st.cycles(t, x, 1.1)[:2] == (0, 0.0)  # never reaches the level


def test_saturation_is_the_share_of_samples_at_each_joints_limit():
    tau = np.array([[1.0, -3.0], [2.0, 3.0], [-2.0, 0.0], [0.5, 2.9]])
    assert st.saturation(tau, [1.0, 3.0]).tolist() == [0.75, 0.5]
    assert st.saturation(tau, None).tolist() == [0.0, 0.0]
    assert st.saturation(tau, []).tolist() == [0.0, 0.0]


def test_a_failed_run_is_diverged_with_its_cause():
    v = st.judge(None, None, None, None, "closed_loop", 0.2)
    assert (v.name, v.names) == ("diverged", ["diverged"])
    assert v.evidence == "failed at t = 0.2 s (closed_loop)"
    assert set(v.columns()) == set(st.COLUMNS)


def test_a_run_too_short_for_the_windows_is_not_growing():
    t = np.array([0.0, 0.001, 0.002])
    rate, factor, _ = st.growth(t, np.ones((3, 1)))
    assert rate.tolist() == [0.0] and factor.tolist() == [1.0]


# -- real closed loops ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def simulation():
    return load_scenario("paper-simulation")


def test_the_simulation_study_is_bounded(simulation):
    row = evaluate(simulation, "cnftsm_sta", values={"duration": 2.0})
    assert (row["verdict"], row["verdicts"]) == ("bounded", "bounded")
    assert row["saturated_share"] == 0.0 and row["growth_ratio"] < st.GROWTH_FACTOR


def test_a_diverging_loop_is_diverged_by_its_verified_cause(simulation):
    row = evaluate(simulation, "sm_sta", values={"duration": 1.0, "delay_samples": 3})
    assert row["diverged"] and row["failure"] == "closed_loop"
    assert row["verdict"] == "diverged" and row["verdicts"] == "diverged"
    assert row["verdict_evidence"] == f"failed at t = {row['diverged_at']:.4g} s (closed_loop)"


def test_the_three_joint_arm_under_150_samples_and_10_nm_is_a_saturated_limit_cycle():
    """The experiment gains mapped to the 3-joint arm (examples/), 150 samples of delay, a
    10 N m limit: bounded (no divergence) but an elbow swinging tens of degrees at about
    2 Hz, the limit engaged on about half of the elbow's samples."""
    scenario = load_scenario("examples/three-joint-experiment-gains.yaml")
    values = {"duration": 6.0, "delay_samples": 150, "plant.tau_max": [10.0]}
    row = evaluate(scenario, "cnftsm_sta", values=values)
    assert not row["diverged"]
    assert row["verdict"] == "limit_cycle" and row["verdicts"] == "limit_cycle saturated"
    assert row["cycle_deg"] > 10.0 and 1.0 < row["cycle_hz"] < 4.0
    assert 0.3 < row["saturated_share"] < 0.7
    assert "joint 3" in row["verdict_evidence"]
