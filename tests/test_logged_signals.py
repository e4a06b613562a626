"""The signals a TDE study needs, in every run's logs: q_meas and v_hat (what the controller
received), v and qdd (the plant's), and H_true = tau_applied - Mbar qdd (eq. 5) beside H_hat,
each against numbers computed here independently of the loop."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drake_cable_arm.loop.signals import csv_header
from drake_cable_arm.loop.simulate import run_scenario
from drake_cable_arm.scenario import load_scenario, resolve_run

H = 1e-3


@pytest.fixture(scope="module")
def simulation_logs():
    return run_scenario(
        resolve_run(load_scenario("paper-simulation"), "cnftsm_sta", duration=2.0)
    ).logs


@pytest.fixture(scope="module")
def experiment_logs():
    return run_scenario(
        resolve_run(load_scenario("paper-experiment-1"), "sm_sta", duration=1.0)
    ).logs


def test_true_lumped_dynamics_on_the_simulation_study(simulation_logs):
    logs = simulation_logs
    # Eq. (5) with the paper-simulation Mbar = 0.12 on both joints.
    assert_allclose(logs["H_true"], logs["tau_applied"] - 0.12 * logs["qdd"], rtol=0, atol=1e-12)
    # qdd is the plant's acceleration: the central difference of the logged true velocity
    # (O(h^2), measured 0.005 / 0.015 rad/s^2 after the first 0.1 s, the cable's start-up
    # ringing) agrees with it.
    central = (logs["v"][2:] - logs["v"][:-2]) / (2 * H)
    assert_allclose(central[100:], logs["qdd"][101:-1], rtol=0, atol=0.03)
    assert np.max(np.abs(logs["qdd"][100:])) > 0.3  # the arm really accelerates
    # The TDE estimates it: after the warm-up the error is ~0.2 % of H (measured RMS 0.019 /
    # 0.0046 N m against H RMS 8.7 / 1.6 N m over 0.5-2 s).
    error = logs["H_true"][500:] - logs["H_hat"][500:]
    rms = np.sqrt(np.mean(error**2, axis=0))
    scale = np.sqrt(np.mean(logs["H_true"][500:] ** 2, axis=0))
    assert np.all(rms < 0.01 * scale), (rms, scale)
    # A perfect sensor: the controller received the plant's q and v.
    assert np.array_equal(logs["q_meas"], logs["q"])
    assert np.array_equal(logs["v_hat"], logs["v"])


def test_encoder_signals_are_what_the_controller_received(experiment_logs):
    logs = experiment_logs
    count = 2 * math.pi / 8000  # 0.045 deg encoders
    assert_allclose(logs["q_meas"], np.floor(logs["q"] / count) * count, rtol=0, atol=1e-12)
    assert not np.array_equal(logs["q_meas"], logs["q"])
    # The backward difference of the quantised angle, at rest at k = 0.
    assert_allclose(logs["v_hat"][0], 0.0, atol=0)
    assert_allclose(logs["v_hat"][1:], np.diff(logs["q_meas"], axis=0) / H, rtol=0, atol=1e-9)
    # The experiment's Mbar = (0.011, 0.012).
    expected = logs["tau_applied"] - np.array([0.011, 0.012]) * logs["qdd"]
    assert_allclose(logs["H_true"], expected, rtol=0, atol=1e-12)


def test_csv_header_names_units():
    assert csv_header(["q", "v_hat", "qdd", "tau_m", "s"], 2, "rad") == (
        "t_s,q_1_rad,q_2_rad,v_hat_1_rad_per_s,v_hat_2_rad_per_s,qdd_1_rad_per_s2,"
        "qdd_2_rad_per_s2,tau_m_1_Nm,tau_m_2_Nm,s_1_rad,s_2_rad"
    )
