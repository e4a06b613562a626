"""``identify``: recovering a changed arm from its log, saying what a log cannot determine, and
refusing bad logs in one line (docs/identify.md).

The recovery test runs on a short log (1.5 s, ``--holdout 0.35``: 0.98 s fitted in 3 segments
of 0.25 s, 0.52 s held out) simulated from a plant that differs from its scenario: cable
stiffness x0.7 on both joints, motor damping x1.5, a 0.3 kg payload, with paper-experiment-1's
0.045 deg encoders. It is run once for the module. Measured on it: every estimate within 7.5 %
of the truth (the elbow's Dm 7.3 %, Ks 6.0 %; the shoulder's Ks 3.5 %) and inside its
interval; held-out RMSE 0.013 deg identified against 0.68 / 0.56 deg for the start model,
whose values are 30 to 50 % off (on a 2.5 s log, 7 segments: within 5 %, at twice the cost;
on a 1.2 s log, 2 segments, the shoulder's Ks is 12 % off: too short for the 10 % bound).
"""

import csv
import math

import numpy as np
import pytest

from conftest import DM, KS, one_error_line, planar_2r
from drake_cable_arm.cli import main
from drake_cable_arm.scenario import load_scenario

TRUTH = {
    ("plant.motor.Ks", "1"): 0.7 * KS[0],
    ("plant.motor.Ks", "2"): 0.7 * KS[1],
    ("plant.motor.Dm", "1"): 1.5 * DM[0],
    ("plant.motor.Dm", "2"): 1.5 * DM[1],
    ("plant.payload_mass", ""): 0.3,
}
TRUTH_YAML = f"""base: paper-experiment-1
name: changed-arm
plant:
  payload_mass: 0.3
  motor:
    Ks: [{0.7 * KS[0]}, {0.7 * KS[1]}]
    Dm: [{1.5 * DM[0]}, {1.5 * DM[1]}]
"""
FIT = "plant.motor.Ks,plant.motor.Dm,plant.payload_mass"


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """The changed arm's log, written as ``simulate`` writes it (``run_scenario``; without the
    first-run integrator check the command adds: tests/test_first_run.py), then identified."""
    from drake_cable_arm.loop.simulate import run_scenario
    from drake_cable_arm.scenario import resolve_run

    root = tmp_path_factory.mktemp("identify")
    (root / "changed-arm.yaml").write_text(TRUTH_YAML)
    run = resolve_run(load_scenario(str(root / "changed-arm.yaml")), "cnftsm_sta", duration=1.5)
    run_scenario(run, out_dir=str(root / "runs"), csv=False)
    log = root / "runs" / "changed-arm" / "cnftsm_sta.npz"
    out = root / "identified"
    argv = ["identify", "--log", str(log), "--scenario", "paper-experiment-1", "--fit", FIT]
    # The figure in svg (no-figures and the files written: the static-log test below; a png's
    # size at a dpi: tests/test_figures.py).
    svg = ["--figure-format", "svg"]
    assert main([*argv, "--holdout", "0.35", "--out", str(out), "--workers", "2", *svg]) == 0
    return root, out


def test_recovers_every_parameter_within_its_interval_and_ten_percent(identified):
    _, out = identified
    rows = read_csv(out / "parameters.csv")
    assert [(r["parameter"], r["joint"]) for r in rows] == list(TRUTH)
    for r in rows:
        truth = TRUTH[(r["parameter"], r["joint"])]
        estimate, low, high = float(r["estimate"]), float(r["ci_low"]), float(r["ci_high"])
        assert low <= truth <= high, r
        assert abs(estimate - truth) <= 0.1 * truth, r


def test_identified_model_predicts_the_held_out_log_five_times_better(identified):
    _, out = identified
    rmse = {
        (r["model"], r["joint"]): float(r["rmse_deg"]) for r in read_csv(out / "validation.csv")
    }
    for joint in ("1", "2"):
        assert rmse[("identified", joint)] <= rmse[("start", joint)] / 5.0
        # the identified model's misfit is at the encoder's noise: step / sqrt(12) = 0.013 deg
        assert rmse[("identified", joint)] < 3 * 0.045 / math.sqrt(12)


def test_identified_yaml_is_a_scenario_every_command_runs(identified, tmp_path):
    root, out = identified
    scenario = load_scenario(out / "identified.yaml")
    rows = {
        (r["parameter"], r["joint"]): float(r["estimate"]) for r in read_csv(out / "parameters.csv")
    }
    assert scenario.plant.motor.Ks == pytest.approx(
        [rows[("plant.motor.Ks", "1")], rows[("plant.motor.Ks", "2")]], rel=1e-5
    )
    assert scenario.plant.payload_mass == pytest.approx(rows[("plant.payload_mass", "")], rel=1e-5)
    assert scenario.sensor.encoder_resolution_deg == 0.045  # the rest is the base's
    assert main(["validate", str(out / "identified.yaml")]) == 0
    assert (
        main(
            [
                "simulate",
                "--scenario",
                str(out / "identified.yaml"),
                "--controller",
                "sm_sta",
                "--duration",
                "0.2",
                "--out",
                str(tmp_path),
            ]
        )  # fmt: skip
        == 0
    )
    assert (tmp_path / "paper-experiment-1-identified" / "sm_sta.npz").is_file()


def test_summary_states_method_identifiability_and_the_tde_condition(identified):
    _, out = identified
    text = (out / "summary.md").read_text()
    assert "Every fitted parameter is determined by this log." in text
    assert "Jacobian at the optimum" in text
    rows = [line for line in text.splitlines() if line.startswith("| cnftsm_sta |")]
    assert len(rows) == 2 and all("| yes |" in row for row in rows)
    assert (out / "validation.svg").read_bytes().startswith(b"<?xml")
    assert not (out / "validation.png").exists()


def static_log(path, q_true, seconds=1.2, h=1e-3, payload=0.0):
    """A CSV log of the arm held still at ``q_true`` by the gravity torque (the model card's
    closed form, conftest), read by a truncating 0.045 deg encoder: at rest no damping acts,
    so no damping can be identified from it."""
    t = np.arange(0.0, seconds + h / 2, h)
    _, _, G, _, _ = planar_2r(q_true, np.zeros(2), payload)
    bias = math.radians(0.045) / 2
    q = np.tile(np.asarray(q_true) - bias, (t.size, 1))
    tau = np.tile(G, (t.size, 1))
    table = np.column_stack([t, q, tau])
    np.savetxt(path, table, delimiter=",", header="t,q_1,q_2,tau_m_1,tau_m_2", comments="")
    return path


def test_a_parameter_the_log_does_not_excite_is_reported_not_identifiable(tmp_path, capsys):
    # 0.8 s: 2 fitted segments of 0.25 s and 0.2 s held out (at rest, a longer log excites
    # no more than this one).
    log = static_log(tmp_path / "static.csv", [0.3, -0.2], seconds=0.8)
    out = tmp_path / "out"
    code = main(
        ["identify", "--log", str(log), "--scenario", "paper-experiment-1", "--fit",
         "plant.motor.Dm,plant.friction.Fv", "--out", str(out), "--validation-segment", "0.1",
         "--no-figures"]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    # Every file but the figure (--no-figures).
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "identified.yaml", "parameters.csv", "summary.md", "validation.csv"
    ]  # fmt: skip
    rows = read_csv(out / "parameters.csv")
    assert len(rows) == 4
    for r in rows:
        assert r["estimate"] == "not identifiable from this log"
        assert r["ci_low"] == r["ci_high"] == ""
    text = (out / "summary.md").read_text()
    assert "not identifiable from this log" in text and "flat Jacobian column" in text
    # identified.yaml keeps the start values, and says so
    scenario = load_scenario(out / "identified.yaml")
    assert scenario.plant.motor.Dm == pytest.approx(DM)
    assert "kept at the start value" in (out / "identified.yaml").read_text()


def write_csv(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return path


def good_rows(samples=3000, h=1e-3):
    return [[k * h, 0.1, 0.2, 1.0, 2.0] for k in range(samples)]


BAD_LOGS = {
    "missing column": (
        "t,q_1,q_2,tau_m_1",
        lambda: [r[:4] for r in good_rows()],
        "has no column tau_m_2",
    ),
    "wrong joint count": (
        "t,q_1,q_2,q_3,tau_m_1,tau_m_2,tau_m_3",
        lambda: [[r[0], 0.1, 0.2, 0.3, 1.0, 2.0, 3.0] for r in good_rows()],
        "has 3 joint columns",
    ),
    "non-monotonic time": (
        "t,q_1,q_2,tau_m_1,tau_m_2",
        lambda: [[0.5 if k == 10 else r[0], *r[1:]] for k, r in enumerate(good_rows())],
        "t is not strictly increasing",
    ),
    "non-finite time": (
        "t,q_1,q_2,tau_m_1,tau_m_2",
        lambda: [["inf" if k == 7 else r[0], *r[1:]] for k, r in enumerate(good_rows())],
        "t is not finite at row 7",
    ),
    "NaN sample": (
        "t,q_1,q_2,tau_m_1,tau_m_2",
        lambda: [[r[0], "nan" if k == 42 else r[1], *r[2:]] for k, r in enumerate(good_rows())],
        "q is not finite (NaN or inf) at 1 samples",
    ),
    "shorter than one segment": (
        "t,q_1,q_2,tau_m_1,tau_m_2",
        lambda: good_rows(samples=200),
        "shorter than one segment",
    ),
}


@pytest.mark.parametrize("case", list(BAD_LOGS))
def test_bad_logs_are_refused_in_one_line_before_anything_runs(case, tmp_path, capsys):
    header, rows, expected = BAD_LOGS[case]
    log = write_csv(tmp_path / "log.csv", header, rows())
    out = tmp_path / "out"
    code = main(
        ["identify", "--log", str(log), "--scenario", "paper-experiment-1", "--fit",
         "plant.motor.Ks", "--out", str(out)]
    )  # fmt: skip
    assert code == 2
    line = one_error_line(capsys)
    assert expected in line and "log.csv" in line, line
    assert not out.exists()


def test_an_npz_log_without_torques_and_an_unknown_field_are_refused(tmp_path, capsys):
    log = tmp_path / "run.npz"
    np.savez(log, t=np.arange(3000) * 1e-3, q=np.zeros((3000, 2)))
    argv = ["identify", "--log", str(log), "--scenario", "paper-experiment-1"]
    assert main([*argv, "--fit", "plant.motor.Ks", "--out", str(tmp_path / "o")]) == 2
    assert "has no column tau_applied or tau_m (torque)" in one_error_line(capsys)
    assert main([*argv, "--fit", "plant.motor.Kx", "--out", str(tmp_path / "o")]) == 2
    assert "--fit 'plant.motor.Kx' is not a field identify can fit" in one_error_line(capsys)


def test_every_log_kind_is_read_in_one_convention(tmp_path):
    from drake_cable_arm.identify.logs import read_log

    rng = np.random.default_rng(1)
    t = np.arange(500) * 1e-3
    q, q_meas, tau, tau_applied, theta = (rng.normal(size=(500, 2)) for _ in range(5))
    # simulate's log: the encoders' angle and the torque that reached the plant
    np.savez(tmp_path / "sim.npz", t=t, q=q, q_meas=q_meas, tau_m=tau, tau_applied=tau_applied,
             theta=theta)  # fmt: skip
    log = read_log(tmp_path / "sim.npz", 2)
    assert np.array_equal(log.q, q_meas) and np.array_equal(log.tau, tau_applied)
    assert np.array_equal(log.theta, theta)
    # controller's log: the angle it received and the torque it sent, no motor angle
    np.savez(tmp_path / "controller.npz", t=t, q=q, v=q, tau_m=tau)
    log = read_log(tmp_path / "controller.npz", 2)
    assert np.array_equal(log.q, q) and np.array_equal(log.tau, tau) and log.theta is None
    # the same numbers as a CSV, columns in any order
    table = np.column_stack([tau, t, theta, q])
    header = "tau_m_1,tau_m_2,t,theta_1,theta_2,q_1,q_2"
    np.savetxt(tmp_path / "log.csv", table, delimiter=",", header=header, comments="", fmt="%.17g")
    log = read_log(tmp_path / "log.csv", 2)
    assert np.array_equal(log.t, t) and np.array_equal(log.q, q)
    assert np.array_equal(log.tau, tau) and np.array_equal(log.theta, theta)
    assert log.period == pytest.approx(1e-3)


def test_profiled_information_is_the_parameter_block_of_the_full_inverse():
    """The intervals' covariance, built per segment with the initial states projected out,
    equals the parameters' block of (J^T J)^-1 over all unknowns (computed directly)."""
    from types import SimpleNamespace

    from scipy import sparse

    from drake_cable_arm.identify.fit import Shooting

    rng = np.random.default_rng(7)
    S, rows_per, F, p = 5, 14, 3, 2  # segments, residuals per segment, states, parameters
    dense = rng.normal(size=(S * rows_per, p))
    blocks = [rng.normal(size=(rows_per, F)) for _ in range(S)]
    J = sparse.hstack([sparse.csr_matrix(dense), sparse.block_diag(blocks)], format="csr")
    shape = SimpleNamespace(length=rows_per // 2 - 1, n=2, p=p, S=S, F=F)
    reduced = Shooting._profiled(shape, J)
    full = np.linalg.inv((J.T @ J).toarray())[:p, :p]
    assert np.linalg.inv(reduced.T @ reduced) == pytest.approx(full, rel=1e-9)


def test_an_interval_past_the_allowed_range_is_not_identifiable():
    from drake_cable_arm.identify.fit import FitResult
    from drake_cable_arm.identify.parameters import parse_fit
    from drake_cable_arm.identify.report import parameter_rows
    from drake_cable_arm.plant.params import PlantConfig

    params = parse_fit("plant.motor.Dm", PlantConfig(), 2)  # Dm >= 0 (the schema's range)
    assert [(p.low, p.high) for p in params] == [(0.0, math.inf)] * 2
    fit = FitResult(
        parameters=params, estimate=np.array([0.1, 0.01]), std=np.array([0.01, 0.01]),
        t_quantile=2.0, flat=np.array([False, False]), column_norm=np.ones(2),
        residual_variance=1.0, samples=100, unknowns=2, segments=1, nfev=1, status=1, passes=1,
    )  # fmt: skip
    assert fit.interval(0) == pytest.approx((0.08, 0.12))
    assert fit.identifiable(0) and not fit.identifiable(1)  # [-0.01, 0.03] reaches past 0
    assert fit.reason(1) == "the 95 % interval reaches past its allowed range"
    rows = parameter_rows(fit)
    assert rows[0][3:6] == ["0.1", "0.08", "0.12"]
    assert rows[1][3:6] == ["not identifiable from this log", "", ""]
