"""Tracking metrics and the tables beside the paper, on synthetic signals with known answers.

These tests guard against an RMSE or maximum error that is not the textbook one (a sine of
amplitude A over whole periods has RMSE A / sqrt(2)), metric windows that drop their end
samples or use the wrong axis or unit (radians vs degrees), a convergence time that is late or
early by more than one sample, that ignores a later excursion above the threshold or the hold
time, or that reports a finite time for a run that never converges; a total variation that is
not sum |x_k+1 - x_k|; payload changes that are not 100 (with / without - 1); tables that lose
the paper's numbers; and an ordering verdict that names the wrong controller or hides a tie.
Tables and verdicts name a controller by its title in Markdown, by its key in CSV.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drake_cable_arm.controllers import CONTROLLERS
from drake_cable_arm.reporting.metrics import (
    RunMetrics,
    compute_metrics,
    convergence_time,
    rmse,
    total_variation,
    window_mask,
)
from drake_cable_arm.reporting.paper import PAPER_TABLE2, PAPER_TABLE3_CHANGE
from drake_cable_arm.reporting.tables import (
    metrics_rows,
    ordering_verdict,
    paper_table2_rows,
    payload_change_rows,
    rows_to_csv,
    rows_to_markdown,
)
from drake_cable_arm.scenario.schema import MetricsConfig

H = 1e-3


def _t(duration):
    return np.arange(int(round(duration / H)) + 1) * H


@pytest.mark.parametrize(
    "amplitude, freq_hz, periods, samples_per_period",
    [(1.0, 1.0, 1, 1000), (0.37, 0.25, 3, 4000), (2.5, 5.0, 7, 200)],
)
def test_rmse_of_sine_over_whole_periods(amplitude, freq_hz, periods, samples_per_period):
    n = periods * samples_per_period  # whole periods, last endpoint excluded
    t = np.arange(n) / (samples_per_period * freq_hz)
    x = amplitude * np.sin(2 * np.pi * freq_hz * t + 0.3)
    assert_allclose(rmse(x), amplitude / math.sqrt(2), rtol=1e-12)


def test_rmse_is_per_column():
    x = np.column_stack([np.full(10, 3.0), np.r_[np.full(5, 1.0), np.full(5, -7.0)]])
    assert_allclose(rmse(x), [3.0, 5.0], rtol=1e-15)  # sqrt((5 + 245) / 10) = 5


def test_window_mask_inclusive_ends():
    t = _t(1.0)
    mask = window_mask(t, 0.3, 0.7)
    idx = np.nonzero(mask)[0]
    # 0.3 and 0.7 are not exact in binary (300 * 0.001 != 0.3): still included.
    assert idx[0] == 300 and idx[-1] == 700 and idx.size == 401
    assert window_mask(t, 0.0, 1.0).all()
    assert not window_mask(t, 1.5, 2.0).any()
    assert np.count_nonzero(window_mask(t, 0.3001, 0.3009)) == 0
    assert np.count_nonzero(window_mask(t, 0.3, 0.3)) == 1


def _logs(t, e_rad, tau=None):
    """Aligned logs with q_ref - q = e_rad (N x n) and q_ref not trivial."""
    n = e_rad.shape[1]
    q_ref = np.column_stack([np.sin(t + i) for i in range(n)])
    tau = np.zeros_like(e_rad) if tau is None else tau
    return {"t": t, "q_ref": q_ref, "q": q_ref - e_rad, "tau_m": tau}


def test_compute_metrics_sine_error_in_degrees_over_windows():
    t = _t(4.0)
    # Joint 1: 2 deg sine at 1 Hz; joint 2: 0.5 deg sine at 2 Hz (whole periods in each window).
    e = np.radians(np.column_stack([2.0 * np.sin(2 * np.pi * t), 0.5 * np.sin(4 * np.pi * t)]))
    # A spike on joint 1 inside [0, 1] only (t = 0.5 s): it must not leak into [1, 3].
    e[500, 0] = np.radians(9.0)
    tau = np.column_stack([np.r_[np.zeros(2000), np.ones(2001)], np.full(4001, -2.0)])
    config = MetricsConfig(windows=[[0.0, 1.0], [1.0, 3.0]], convergence_threshold_deg=0.05)
    m = compute_metrics("sm_sta", _logs(t, e, tau), config)
    assert m.controller == "sm_sta" and m.windows == [[0.0, 1.0], [1.0, 3.0]]
    assert m.rmse_deg.shape == (2, 2) and m.max_deg.shape == (2, 2)
    # [1, 3]: 2001 samples, both end samples included (sin = 0 there): sum sin^2 = 1000,
    # so RMSE = A sqrt(1000 / 2001).
    assert_allclose(
        m.rmse_deg[1], [2.0 * math.sqrt(1000 / 2001), 0.5 * math.sqrt(1000 / 2001)], rtol=1e-9
    )
    assert_allclose(m.max_deg[1], [2.0, 0.5], rtol=1e-9)
    # [0, 1]: joint 1 has the 9 deg spike in place of sin(pi) = 0.
    assert_allclose(m.max_deg[0], [9.0, 0.5], rtol=1e-9)
    assert_allclose(m.rmse_deg[0, 0], math.sqrt((4 * 500 + 81) / 1001), rtol=1e-9)
    # tau: RMS and total variation over the run.
    assert_allclose(m.tau_rms, [math.sqrt(2001 / 4001), 2.0], rtol=1e-12)
    assert_allclose(m.tau_tv, [1.0, 0.0], rtol=0, atol=1e-15)


def test_compute_metrics_window_outside_run_refused():
    t = _t(1.0)
    config = MetricsConfig(windows=[[2.0, 3.0]])
    with pytest.raises(ValueError, match=r"\[2.0, 3.0\]"):
        compute_metrics("x", _logs(t, np.zeros((t.size, 2))), config)


# --- convergence time -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "e0, tau, threshold", [(1.0, 0.2, 0.05), (3.0, 0.5, 0.01), (-2.0, 0.1, 0.3)]
)
def test_convergence_of_exponential_decay_within_one_sample(e0, tau, threshold):
    t = _t(5.0)
    e = (e0 * np.exp(-t / tau))[:, None]
    tc = convergence_time(t, e, threshold)
    exact = tau * math.log(abs(e0) / threshold)
    assert exact <= tc[0] <= exact + H
    # The sample just before t_c is still at or above the threshold.
    assert abs(e[int(round(tc[0] / H)) - 1, 0]) >= threshold


def test_convergence_per_joint():
    t = _t(3.0)
    e = np.column_stack([np.exp(-t / 0.1), 0.5 * np.exp(-t / 0.4)])
    tc = convergence_time(t, e, 0.01)
    assert 0.1 * math.log(100) <= tc[0] <= 0.1 * math.log(100) + H
    assert 0.4 * math.log(50) <= tc[1] <= 0.4 * math.log(50) + H


def _decay_with_excursion():
    """exp(-t / 0.2) crosses 0.05 at 0.599 s; an excursion to 0.2 on [2.0, 2.1] s."""
    t = _t(5.0)
    e = np.exp(-t / 0.2)
    e[(t >= 2.0 - 1e-9) & (t <= 2.1 + 1e-9)] = 0.2
    return t, e[:, None]


def test_later_excursion_restarts_the_clock_without_hold():
    t, e = _decay_with_excursion()
    # Below to the end only from the first sample after the excursion: t = 2.101 s.
    assert_allclose(convergence_time(t, e, 0.05), [2.101], rtol=0, atol=1e-9)


def test_hold_accepts_a_long_enough_stretch_before_the_excursion():
    t, e = _decay_with_excursion()
    exact = 0.2 * math.log(20)  # 0.5991 s; below until 1.999 s: 1.4 s of hold
    tc = convergence_time(t, e, 0.05, hold=1.0)
    assert exact <= tc[0] <= exact + H


def test_hold_longer_than_the_stretch_waits_for_the_excursion_to_end():
    t, e = _decay_with_excursion()
    assert_allclose(convergence_time(t, e, 0.05, hold=2.0), [2.101], rtol=0, atol=1e-9)


def test_hold_longer_than_what_is_left_of_the_run_is_inf():
    t, e = _decay_with_excursion()
    # After the excursion only 2.899 s remain: no stretch of 3 s below the threshold.
    assert convergence_time(t, e, 0.05, hold=3.0)[0] == math.inf


@pytest.mark.parametrize("hold", [None, 0.5])
def test_never_converging_is_inf(hold):
    t = _t(2.0)
    e = np.column_stack(
        [
            0.1 * np.sin(2 * np.pi * t) + 0.2,  # always above 0.05
            np.exp(-t / 0.1),
        ]
    )  # converges
    tc = convergence_time(t, e, 0.05, hold)
    assert tc[0] == math.inf
    assert math.isfinite(tc[1])


def test_threshold_is_strict():
    t = _t(1.0)
    e = np.full((t.size, 1), 0.05)
    assert convergence_time(t, e, 0.05)[0] == math.inf
    assert convergence_time(t, np.full((t.size, 1), 0.0499), 0.05)[0] == 0.0


# --- chattering index -----------------------------------------------------------------------


def test_total_variation_of_a_known_sequence():
    x = np.array([[0.0, 5.0], [1.0, 5.0], [-1.0, 4.0], [2.0, 4.5], [2.0, -0.5]])
    # Joint 1: 1 + 2 + 3 + 0 = 6; joint 2: 0 + 1 + 0.5 + 5 = 6.5.
    assert_allclose(total_variation(x), [6.0, 6.5], rtol=0, atol=1e-15)
    assert_allclose(total_variation(np.array([3.0, 3.0, 3.0])), 0.0, rtol=0, atol=0)


# --- tables ---------------------------------------------------------------------------------


def _run(controller, rmse_deg, max_deg, convergence=(1.0, 1.0)):
    return RunMetrics(
        controller,
        [[20.0, 40.0]],
        np.atleast_2d(rmse_deg),
        np.atleast_2d(max_deg),
        np.array(convergence, dtype=float),
        np.array([1.0, 2.0]),
        np.array([10.0, 20.0]),
    )


def test_payload_change_rows_percentages_and_paper_numbers():
    without = [
        _run("cnftsm_sta", [0.25, 0.18], [0.94, 0.80]),
        _run("sm_sta", [0.40, 0.20], [1.00, 2.00]),
    ]
    with_payload = [
        _run("cnftsm_sta", [0.23, 0.20], [1.0, 0.84]),
        _run("sm_sta", [0.50, 0.15], [1.10, 1.00]),
        _run("nftsm_fast", [1.0, 1.0], [1.0, 1.0]),
    ]  # no base run: skipped
    rows = payload_change_rows(without, with_payload)
    assert [(r["controller"], r["joint"]) for r in rows] == [
        ("cnftsm_sta", 1),
        ("cnftsm_sta", 2),
        ("sm_sta", 1),
        ("sm_sta", 2),
    ]
    # By hand: 0.23 / 0.25 - 1 = -8 %, 0.20 / 0.18 - 1 = +11.11 %, 1.0 / 0.94 - 1 = +6.383 %,
    # 0.84 / 0.80 - 1 = +5 %; 0.5 / 0.4 - 1 = +25 %, 0.15 / 0.2 - 1 = -25 %, +10 %, -50 %.
    assert_allclose(
        [r["rmse_change_pct_ours"] for r in rows], [-8.0, 100.0 / 9.0, 25.0, -25.0], rtol=1e-12
    )
    assert_allclose(
        [r["max_change_pct_ours"] for r in rows], [600.0 / 94.0, 5.0, 10.0, -50.0], rtol=1e-12
    )
    assert rows[0]["rmse_deg_without"] == 0.25 and rows[0]["rmse_deg_with"] == 0.23
    assert (rows[0]["rmse_change_pct_paper"], rows[1]["rmse_change_pct_paper"]) == (-8.0, 11.1)
    assert (rows[0]["max_change_pct_paper"], rows[1]["max_change_pct_paper"]) == (6.4, 6.3)
    assert all(
        math.isnan(r["rmse_change_pct_paper"]) and math.isnan(r["max_change_pct_paper"])
        for r in rows[2:]
    )


def test_paper_table2_rows_carry_the_papers_numbers():
    runs = [
        _run("cnftsm_sta", [0.3, 0.2], [1.1, 0.9]),
        _run("sm_sta", [0.4, 0.5], [1.5, 1.6]),
        _run("nftsm_fast", [0.6, 0.7], [2.0, 2.1]),
        _run("other", [9.0, 9.0], [9.0, 9.0]),
    ]
    rows = paper_table2_rows(runs)
    assert len(rows) == 6
    paper = {
        ("cnftsm_sta", 1): (0.25, 0.94),
        ("cnftsm_sta", 2): (0.18, 0.80),
        ("sm_sta", 1): (0.33, 1.27),
        ("sm_sta", 2): (0.33, 1.05),
        ("nftsm_fast", 1): (0.38, 1.59),
        ("nftsm_fast", 2): (0.31, 1.39),
    }
    for r in rows:
        assert (r["rmse_deg_paper"], r["max_deg_paper"]) == paper[(r["controller"], r["joint"])]
    ours = {(r["controller"], r["joint"]): (r["rmse_deg_ours"], r["max_deg_ours"]) for r in rows}
    assert ours[("sm_sta", 2)] == (0.5, 1.6) and ours[("nftsm_fast", 1)] == (0.6, 2.0)
    # The module's constants are the paper's (docs/model.md).
    assert PAPER_TABLE2["rmse"]["cnftsm_sta"] == (0.25, 0.18)
    assert PAPER_TABLE2["max"]["nftsm_fast"] == (1.59, 1.39)
    assert PAPER_TABLE3_CHANGE == {
        "controllers": ("cnftsm_sta",),
        "rmse": (-8.0, 11.1),
        "max": (6.4, 6.3),
    }


def test_ordering_verdict_names_best_worst_fastest_slowest():
    runs = [
        _run("cnftsm_sta", [0.1, 0.5], [1, 1], convergence=(0.5, 2.0)),
        _run("sm_sta", [0.2, 0.4], [1, 1], convergence=(1.5, 1.0)),
        _run("nftsm_fast", [0.3, 0.6], [1, 1], convergence=(1.0, math.inf)),
    ]
    t = {c: spec.title for c, spec in CONTROLLERS.items()}  # the built-ins' own titles
    assert ordering_verdict(runs) == [
        f"joint 1: most precise {t['cnftsm_sta']}, least precise {t['nftsm_fast']}; "
        f"fastest convergence {t['cnftsm_sta']}, slowest {t['sm_sta']}",
        f"joint 2: most precise {t['sm_sta']}, least precise {t['nftsm_fast']}; "
        f"fastest convergence {t['sm_sta']}, slowest {t['nftsm_fast']}",
    ]


def test_ordering_verdict_reports_ties():
    runs = [
        _run("cnftsm_sta", [0.1, 0.3], [1, 1], convergence=(1.25, math.inf)),
        _run("sm_sta", [0.2, 0.2], [1, 1], convergence=(1.25, math.inf)),
    ]
    titles = {"cnftsm_sta": "A", "sm_sta": "B"}  # given titles stand in for the specs'
    assert ordering_verdict(runs, titles=titles) == [
        "joint 1: most precise A, least precise B; convergence: a tie (all at 1.25 s)",
        "joint 2: most precise B, least precise A; convergence: a tie (none converges)",
    ]
    assert ordering_verdict([]) == []


def test_ordering_verdict_uses_the_requested_window():
    a = RunMetrics(
        "a",
        [[0, 1], [1, 2]],
        np.array([[0.1], [0.9]]),
        np.ones((2, 1)),
        np.array([1.0]),
        np.ones(1),
        np.ones(1),
    )
    b = RunMetrics(
        "b",
        [[0, 1], [1, 2]],
        np.array([[0.5], [0.2]]),
        np.ones((2, 1)),
        np.array([2.0]),
        np.ones(1),
        np.ones(1),
    )
    assert ordering_verdict([a, b])[0].startswith("joint 1: most precise b, least precise a")
    assert ordering_verdict([a, b], 0)[0].startswith("joint 1: most precise a, least precise b")


def test_metrics_rows_markdown_and_csv():
    config = MetricsConfig(windows=[[20.0, 40.0]], convergence_threshold_deg=2.0)
    rows = metrics_rows(
        "exp", [_run("cnftsm_sta", [0.25, 0.18], [0.94, 0.8], convergence=(1.5, math.inf))], config
    )
    assert list(rows[0]) == [
        "scenario",
        "controller",
        "title",
        "joint",
        "rmse_deg_20-40s",
        "max_deg_20-40s",
        "convergence_s_2deg",
        "tau_rms_Nm",
        "tau_total_variation_Nm",
    ]
    md = rows_to_markdown(rows).splitlines()
    assert md[0] == (
        "| scenario | controller | joint | rmse_deg_20-40s | max_deg_20-40s | "
        "convergence_s_2deg | tau_rms_Nm | tau_total_variation_Nm |"
    )
    title = CONTROLLERS["cnftsm_sta"].title
    assert md[2] == f"| exp | {title} | 1 | 0.25 | 0.94 | 1.5 | 1 | 10 |"
    assert md[3] == f"| exp | {title} | 2 | 0.18 | 0.8 | never | 2 | 20 |"
    csv = rows_to_csv(rows).splitlines()
    assert csv[0].split(",")[:4] == ["scenario", "controller", "title", "joint"]
    assert csv[1].split(",")[:4] == ["exp", "cnftsm_sta", title, "1"]
    assert csv[2].split(",")[4:7] == ["0.18", "0.8", "inf"]


def test_markdown_names_each_controller_once_and_escapes_a_pipe():
    """Two controllers that share a title read apart; a '|' in a title stays in its cell."""
    from drake_cable_arm.reporting.tables import distinct_titles

    titles = distinct_titles(["a", "b", "c"], {"a": "Same", "b": "Same", "c": "P | D"})
    assert titles == {"a": "Same (a)", "b": "Same (b)", "c": "P | D"}
    rows = [{"controller": "c", "title": titles["c"], "joint": 1}]
    assert rows_to_markdown(rows).splitlines() == [
        "| controller | joint |",
        "|---|---|",
        "| P \\| D | 1 |",
    ]
