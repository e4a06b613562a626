"""The ``drake-cable-arm`` command end to end, and the table and figure writers of ``reproduce``.

These tests guard against a ``simulate`` that writes malformed logs (wrong array names or
shapes, samples not at 1 kHz, the last sample missing, non-finite values, a CSV whose header or
numbers disagree with the NPZ, temporary files left behind); a ``check-gains`` whose exit code
or printed sides of (21)-(22) are wrong; ``--help`` texts that do not list the controllers,
presets and scenarios; bad input that produces a traceback, several lines of noise, exit code 0
or partial output files instead of one clear line on stderr; and a diverging run that is not
reported with its time and joint, or that leaves log files behind. (``reproduce``'s tables and
figures: test_reproduce.py.)

Most commands run in this process through ``drake_cable_arm.cli.main(argv)``
(``conftest.run_in_process``: its return code is the exit code, its stderr holds the warnings
and log lines a fresh interpreter would print); a few run as real subprocesses of
``sys.executable -m drake_cable_arm`` or the console script, one per path that matters:
the console script's ``--help``, one ``simulate``, one bad input (exit 2) and ``reproduce``
end to end (tests/test_reproduce.py). Every expected number of ``check-gains`` is worked out
by hand below from the paper-simulation gains k1 = 4, k2 = 0.1, k3 = 1, k4 = 2.
"""

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from conftest import all_files, run_in_process, run_subprocess
from drake_cable_arm.controllers import CONTROLLERS as SPECS
from drake_cable_arm.scenario import BUILTIN

CONTROLLERS = ("cnftsm_sta", "sm_sta", "nftsm_fast")
PRESETS = ("paper-simulation", "paper-experiment")
SIGNALS = (
    "q_ref", "q", "q_meas", "v_hat", "theta",
    "tau_m", "tau_applied", "s", "H_hat", "H_true",
)  # fmt: skip


def assert_one_error_line(proc):
    """Exit status 2 (bad input or a failed run), no traceback, and exactly one line on
    stderr; returns that line."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("drake-cable-arm: error: ")
    return lines[0]


# --- simulate -------------------------------------------------------------------------------

DURATION = 0.3
N = 301  # t = 0, 1 ms, ..., 300 ms


@pytest.fixture(
    scope="module",
    params=[
        ("paper-simulation", "cnftsm_sta", "subprocess"),
        ("paper-experiment-1", "nftsm_fast", "main"),
    ],
    ids=["simulation-cnftsm_sta-subprocess", "experiment1-nftsm_fast-main"],
)
def simulated(request, tmp_path_factory):
    """One simulate as a real subprocess, one through main(argv) in this process."""
    scenario, controller, how = request.param
    work = tmp_path_factory.mktemp("simulate")
    args = (
        "simulate",
        "--scenario",
        scenario,
        "--controller",
        controller,
        "--duration",
        DURATION,
        "--out",
        work / "out",
    )
    run = run_subprocess if how == "subprocess" else run_in_process
    return scenario, controller, work, run(*args, cwd=work)


def test_simulate_exits_zero_and_reports(simulated):
    scenario, controller, work, proc = simulated
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"simulating {scenario} / {controller}" in proc.stdout
    assert f"{controller}.npz" in proc.stdout and f"{controller}.csv" in proc.stdout
    # The metrics table, one row per joint, windows clipped to the run.
    assert f"| {scenario} | {SPECS[controller].title} | 1 |" in proc.stdout
    assert f"| {scenario} | {SPECS[controller].title} | 2 |" in proc.stdout


def test_simulate_writes_only_its_log_and_metrics(simulated):
    scenario, controller, work, _ = simulated
    # Nothing in the working directory but the output folder; no temporary files anywhere.
    assert sorted(os.listdir(work)) == ["out"]
    assert all_files(work / "out") == [
        f"{scenario}/{controller}.csv",
        f"{scenario}/{controller}.metrics.csv",
        f"{scenario}/{controller}.metrics.md",
        f"{scenario}/{controller}.npz",
    ]


def test_simulate_npz_is_well_formed(simulated):
    scenario, controller, work, _ = simulated
    with np.load(work / "out" / scenario / f"{controller}.npz") as data:
        assert sorted(data.files) == sorted(("t", "run_key") + SIGNALS + ("gains", "gains_source"))
        t = data["t"]
        assert t.shape == (N,)
        assert_allclose(t, np.arange(N) * 1e-3, rtol=0, atol=1e-12)
        for name in SIGNALS:
            assert data[name].shape == (N, 2), name
            assert np.all(np.isfinite(data[name])), name
        q_ref, q = data["q_ref"], data["q"]
        # The arm moves and the controller acts: not an all-zero log.
        assert np.max(np.abs(q)) > 1e-4 and np.max(np.abs(data["tau_m"])) > 1e-3
        # Row k holds the reference at t_k (independent hand formulas of the card's signals).
        if scenario == "paper-simulation":
            tau = t / 3.0
            expected = math.radians(30.0) * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        else:
            expected = np.radians(20 * np.sin(0.2 * np.pi * t) + 10 * np.sin(0.5 * np.pi * t))
        assert_allclose(q_ref, np.column_stack([expected, expected]), rtol=0, atol=1e-12)
        # Starts at rest at zero (model card) and stays bounded. Measured max |e| over the
        # 0.3 s (deg, joint 1 / 2): simulation / cnftsm_sta 0.265 / 0.0116; experiment one /
        # nftsm_fast 14.8 / 5.72 (the experiment gains, Mbar = 0.011, leave a start-up
        # transient on this arm). The bounds are twice these.
        assert_allclose(q[0], [0.0, 0.0], rtol=0, atol=0)
        bound = [0.53, 0.023] if scenario == "paper-simulation" else [29.6, 11.4]
        assert np.all(np.abs(np.degrees(q_ref - q)).max(axis=0) < bound)


def test_simulate_csv_matches_npz(simulated):
    scenario, controller, work, _ = simulated
    folder = work / "out" / scenario
    with open(folder / f"{controller}.csv") as f:
        header = f.readline().strip()
    s_unit = "rad" if controller == "nftsm_fast" else "rad_per_s"
    assert header == (
        "t_s,q_ref_1_rad,q_ref_2_rad,q_1_rad,q_2_rad,q_meas_1_rad,q_meas_2_rad,"
        "v_hat_1_rad_per_s,v_hat_2_rad_per_s,theta_1_rad,theta_2_rad,tau_m_1_Nm,tau_m_2_Nm,"
        f"tau_applied_1_Nm,tau_applied_2_Nm,s_1_{s_unit},s_2_{s_unit},H_hat_1_Nm,H_hat_2_Nm,"
        "H_true_1_Nm,H_true_2_Nm"
    )
    table = np.loadtxt(folder / f"{controller}.csv", delimiter=",", skiprows=1)
    assert table.shape == (N, 21)
    with np.load(folder / f"{controller}.npz") as data:
        expected = np.column_stack([data["t"]] + [data[k] for k in SIGNALS])
    # Written with 10 significant digits.
    assert_allclose(table, expected, rtol=1e-9, atol=1e-300)


# --- check-gains ----------------------------------------------------------------------------
# Paper-simulation gains k1 = 4, k2 = 0.1, k3 = 1, k4 = 2. By hand:
#   k1 > 2 sqrt(d1);  k2 > sqrt(2 d2) / 2;  k3 > d1;
#   p1 = 4 (4 - d1) + 2 (2 + 8) = 36 - 4 d1,  2 p1 - k1^3 = 8 - 8 d1,
#   k4 > [64 (0.2 - d2) + (0.05 + 2 d2) p1] / (8 - 8 d1).
# d1 = d2 = 0.01: 0.2, 0.0707107, 0.01 and 14.6772 / 7.92 = 1.85318: all hold.
# d1 = 0.1, d2 = 0.01: k4 bound 14.652 / 7.2 = 2.035 > 2: only k4 fails.
# d1 = 0.01, d2 = 0.03: k2 bound sqrt(0.06) / 2 = 0.122474 > 0.1: only k2 fails
#   (k4 bound 14.8356 / 7.92 = 1.87318 holds).

K4_NAME = "k4 > [k1^3 (2 k2 - delta2) + (5 k2^2 + 2 delta2) p1] / (2 p1 - k1^3)"


def _gain_lines(stdout):
    """{(joint, inequality name): (lhs, rhs, verdict)} from the printed lines."""
    out = {}
    for line in stdout.splitlines():
        m = re.match(r"\s+joint (\d)\s+(.+?):\s+(\S+) > (\S+)\s+(holds|FAILS)", line)
        if m:
            out[(int(m[1]), m[2])] = (m[3], m[4], m[5])
    return out


@pytest.mark.parametrize(
    "delta1, delta2, code, expected",
    [
        pytest.param(
            0.01,
            0.01,
            0,
            {
                "k1 > 2 delta1^0.5": ("4", "0.2", "holds"),
                "k2 > (2 delta2)^0.5 / 2": ("0.1", "0.0707107", "holds"),
                "k3 > delta1": ("1", "0.01", "holds"),
                K4_NAME: ("2", "1.85318", "holds"),
            },
            id="all-hold",
        ),
        pytest.param(
            0.1,
            0.01,
            1,
            {
                "k1 > 2 delta1^0.5": ("4", "0.632456", "holds"),
                "k2 > (2 delta2)^0.5 / 2": ("0.1", "0.0707107", "holds"),
                "k3 > delta1": ("1", "0.1", "holds"),
                K4_NAME: ("2", "2.035", "FAILS"),
            },
            id="k4-fails",
        ),
        pytest.param(
            0.01,
            0.03,
            1,
            {
                "k1 > 2 delta1^0.5": ("4", "0.2", "holds"),
                "k2 > (2 delta2)^0.5 / 2": ("0.1", "0.122474", "FAILS"),
                "k3 > delta1": ("1", "0.01", "holds"),
                K4_NAME: ("2", "1.87318", "holds"),
            },
            id="k2-fails",
        ),
    ],
)
def test_check_gains(tmp_path, delta1, delta2, code, expected):
    proc = run_in_process(
        "check-gains",
        "--gains",
        "paper-simulation",
        "--delta1",
        delta1,
        "--delta2",
        delta2,
        cwd=tmp_path,
    )
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert proc.stderr == ""
    lines = _gain_lines(proc.stdout)
    assert lines == {(j, name): v for j in (1, 2) for name, v in expected.items()}
    last = proc.stdout.strip().splitlines()[-1]
    assert last == ("all inequalities hold" if code == 0 else "some inequality fails")
    assert os.listdir(tmp_path) == []


def test_check_gains_refuses_other_controllers(tmp_path):
    line = assert_one_error_line(
        run_in_process(
            "check-gains", "--controller", "sm_sta", "--delta1", 0.1, "--delta2", 0.1, cwd=tmp_path
        )
    )
    assert "cnftsm_sta" in line


# --- help -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "command",
    [[], ["simulate"], ["reproduce"], ["check-gains"]],
    ids=["top", "simulate", "reproduce", "check-gains"],
)
def test_help_lists_controllers_presets_scenarios(tmp_path, command):
    proc = run_in_process(*command, "--help", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    for name in CONTROLLERS + PRESETS + BUILTIN:
        assert name in proc.stdout, name
    if command == ["check-gains"]:
        assert "--delta1" in proc.stdout and "--delta2" in proc.stdout
    assert os.listdir(tmp_path) == []


def test_help_through_the_console_script(tmp_path):
    """The installed entry point as a user runs it, in a fresh interpreter: ``--help`` lists
    the commands and the catalogue. (``python -m drake_cable_arm`` in a fresh interpreter:
    the simulate run and the bad input of this file; each command's --help in this process:
    the test above.)"""
    script = Path(sys.executable).parent / "drake-cable-arm"
    if not script.exists():
        pytest.skip(f"no console script beside {sys.executable}")
    proc = subprocess.run(
        [str(script), "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and proc.stderr == ""
    for name in ("reproduce", "simulate", "check-gains") + CONTROLLERS + PRESETS + BUILTIN:
        assert name in proc.stdout, name
    assert os.listdir(tmp_path) == []


# --- bad input ------------------------------------------------------------------------------

UNKNOWN_KEY_YAML = "name: bad\nplant:\n  motor:\n    stiffness: [1.0, 2.0]\n"
WRONG_TYPE_YAML = "name: bad\nduration: [1.0, 2.0]\n"
WRONG_SCALAR_YAML = "name: bad\nduration: fifteen\n"
BAD_ENCODER_YAML = "name: bad\nsensor:\n  encoder_resolution_deg: 0.07\n"


@pytest.mark.parametrize(
    "args, yaml_text, must_contain",
    [
        pytest.param(
            ["--scenario", "paper-simulation-9", "--controller", "sm_sta"],
            None,
            ("paper-simulation-9",) + BUILTIN,
            id="unknown-scenario",
        ),
        pytest.param(
            ["--scenario", "paper-simulation", "--controller", "pid"],
            None,
            ("'pid'",) + CONTROLLERS,
            id="unknown-controller",
        ),
        pytest.param(
            ["--scenario", "paper-simulation", "--controller", "sm_sta", "--gains", "hardware"],
            None,
            ("'hardware'",) + PRESETS,
            id="unknown-preset",
        ),
        pytest.param(
            ["--scenario", "{yaml}", "--controller", "sm_sta"],
            UNKNOWN_KEY_YAML,
            ("stiffness",),
            id="yaml-unknown-key",
        ),
        pytest.param(
            ["--scenario", "{yaml}", "--controller", "sm_sta"],
            WRONG_TYPE_YAML,
            ("duration",),
            id="yaml-wrong-type",
        ),
        pytest.param(
            ["--scenario", "{yaml}", "--controller", "sm_sta"],
            WRONG_SCALAR_YAML,
            ("duration",),
            id="yaml-string-for-float",
        ),
        pytest.param(
            ["--scenario", "{yaml}", "--controller", "sm_sta"],
            BAD_ENCODER_YAML,
            ("encoder_resolution_deg",),
            id="yaml-bad-encoder",
        ),
        pytest.param(
            ["--scenario", "{dir}/missing.yaml", "--controller", "sm_sta"],
            None,
            ("missing.yaml", "does not exist"),
            id="missing-yaml",
        ),
    ],
)
def test_simulate_bad_input_one_clear_line(tmp_path, args, yaml_text, must_contain):
    scenario_dir = tmp_path / "in"
    scenario_dir.mkdir()
    yaml_path = scenario_dir / "scenario.yaml"
    if yaml_text is not None:
        yaml_path.write_text(yaml_text)
    args = [a.replace("{yaml}", str(yaml_path)).replace("{dir}", str(scenario_dir)) for a in args]
    out = tmp_path / "out"
    proc = run_in_process("simulate", *args, "--duration", 0.05, "--out", out, cwd=tmp_path)
    line = assert_one_error_line(proc)
    for text in must_contain:
        assert text in line, line
    # No log file anywhere; only what the test itself wrote.
    expected = ["in/scenario.yaml"] if yaml_text is not None else []
    assert all_files(tmp_path) == expected
    # Refused before anything runs: not even the output folder is created.
    assert not out.exists()
    assert "simulating" not in proc.stdout


def test_simulate_bad_input_in_a_subprocess(tmp_path):
    """A real process: exit status 2, one line on stderr, no output folder."""
    yaml_path = tmp_path / "scenario.yaml"
    yaml_path.write_text(UNKNOWN_KEY_YAML)
    args = ("simulate", "--scenario", yaml_path, "--controller", "sm_sta", "--out", "out")
    proc = run_subprocess(*args, cwd=tmp_path)
    assert "stiffness" in assert_one_error_line(proc)
    assert all_files(tmp_path) == ["scenario.yaml"]
    # In this process (conftest.run_in_process) the same: code, stdout and stderr.
    again = run_in_process(*args, cwd=tmp_path)
    assert (again.returncode, again.stdout, again.stderr) == (2, proc.stdout, proc.stderr)
    assert all_files(tmp_path) == ["scenario.yaml"]


def test_in_process_runs_print_what_a_fresh_interpreter_prints(tmp_path):
    """conftest.run_in_process against a fresh interpreter on one command, a plug-in file
    that logs a warning (on the "drake" logger, where Drake's own messages arrive) and imports
    an old path (a DeprecationWarning) when it loads: the same exit code, stdout and stderr,
    and again on a second run in this process (the file loaded anew, as by a new interpreter)."""
    public = Path(__file__).resolve().parent / "data" / "plugin_public.py"
    (tmp_path / "p.py").write_text(
        "import logging\n"
        'logging.getLogger("drake").warning("careful: %s", "a logged warning")\n'
        "from drake_cable_arm.controllers.tde import POSITIVE  # noqa: F401\n" + public.read_text()
    )
    args = ("validate", "paper-simulation", "--controller", "p.py:CONTINUOUS_SM")
    fresh = run_subprocess(*args, cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr
    assert "careful: a logged warning" in fresh.stderr
    assert "p.py:3: DeprecationWarning: drake_cable_arm.controllers.tde.POSITIVE" in fresh.stderr
    for _ in range(2):
        done = run_in_process(*args, cwd=tmp_path)
        assert (done.returncode, done.stdout, done.stderr) == (0, fresh.stdout, fresh.stderr)
    assert all_files(tmp_path) == ["p.py"]


@pytest.mark.parametrize("value", ["-1", "0", "-0.5", "nan", "inf", "abc"])
def test_simulate_bad_duration_refused_by_the_parser(tmp_path, value):
    proc = run_in_process(
        "simulate",
        "--scenario",
        "paper-simulation",
        "--controller",
        "sm_sta",
        "--duration",
        value,
        "--out",
        tmp_path / "out",
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0] == proc.stderr.strip().splitlines()[-1]
    assert "--duration" in errors[0] and value in errors[0]
    assert os.listdir(tmp_path) == []


def test_simulate_unwritable_output_directory(tmp_path):
    blocker = tmp_path / "results.txt"
    blocker.write_text("a regular file\n")
    proc = run_in_process(
        "simulate",
        "--scenario",
        "paper-simulation",
        "--controller",
        "sm_sta",
        "--duration",
        0.05,
        "--out",
        blocker / "sub",
        cwd=tmp_path,
    )
    line = assert_one_error_line(proc)
    assert "--out" in line and str(blocker / "sub") in line
    assert all_files(tmp_path) == ["results.txt"]
    assert blocker.read_text() == "a regular file\n"


# --- divergence -----------------------------------------------------------------------------
# With the simulation gains Mbar = 0.12, a motor inertia J = 0.05 kg m^2 breaks the TDE
# stability condition 0 < Mbar < 2 J: the loop oscillates up and |e| passes 2 pi rad after
# about a quarter of a second (the YAML changes only the plant).
DIVERGING_YAML = (
    "name: diverging\nduration: 1.0\ndisturbance:\n  amplitude: 0.0\n"
    "plant:\n  motor:\n    J: [0.05, 0.05]\n"
)

# (test_closed_loop runs a divergence in a subprocess: an earlier TdeController stopped the run
# with EventStatus.Failed(self, ...), which crashes pydrake 1.51.1 with a segmentation fault.)


def test_simulate_diverging_run_reports_time_and_joint(tmp_path):
    yaml_path = tmp_path / "diverging.yaml"
    yaml_path.write_text(DIVERGING_YAML)
    proc = run_in_process(
        "simulate",
        "--scenario",
        yaml_path,
        "--controller",
        "cnftsm_sta",
        "--out",
        tmp_path / "out",
        cwd=tmp_path,
    )
    line = assert_one_error_line(proc)
    m = re.search(r"t = (\d+\.\d+) s.*joint ([12])", line)
    assert m, line
    assert 0.0 < float(m[1]) < 1.0
    assert not [f for f in all_files(tmp_path) if f.endswith((".npz", ".csv"))]
