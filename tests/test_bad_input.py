"""Bad input, table-driven: every row is a YAML scenario file or a command line, the exit code
it must give, and a fragment of the one line it must print on stderr (no traceback, nothing
written). The rows run in this process (``conftest.run_in_process``: stdout, stderr and the
exit code as a fresh interpreter's, under a timeout); reproduce's refusal also through a real
subprocess (simulate's: tests/test_cli.py). Then the outputs' unit writing. The Python API's
argument checks are in ``test_bad_input_api.py``, the study files' (campaign, tune, plug-ins,
gains) in ``test_bad_input_study_files.py``, the study engines' faults in
``test_bad_input_studies.py``."""

import errno
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import files_under, one_error_line, run_in_process, substitute
from drake_cable_arm.cli import main
from drake_cable_arm.files import TMP_PREFIX, write_together
from drake_cable_arm.scenario import load_scenario

SIMULATE = ["simulate", "--controller", "sm_sta", "--duration", "0.05"]


def one_line(done):
    """The one line a refused command (conftest.run_in_process) printed on stderr."""
    assert "Traceback" not in done.stderr, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


# (id, scenario YAML text, exit code, fragment of the error line)
YAML_ROWS = [
    ("name-escapes-out", "name: ../../escaped\n", 2, "name = '../../escaped' is not allowed"),
    ("name-absolute", "name: /tmp/absolute\n", 2, "name = '/tmp/absolute' is not allowed"),
    ("name-dot", "name: '.'\n", 2, "name = '.' is not allowed"),
    ("name-dotdot", "name: '..'\n", 2, "name = '..' is not allowed"),
    ("name-empty", "name: ''\n", 2, "name = '' is not allowed"),
    ("name-too-long", f"name: {'a' * 65}\n", 2, "1-64 letters"),
    ("syntax-error", "name: x\n  duration: 3\n", 2, "line 2, column 11"),
    ("tab-indent", "name: x\nduration:\t3\n", 2, "line 2, column 10: a tab character"),
    (
        "duplicate-key",
        "duration: 3\nduration: 4\n",
        2,
        "line 2, column 1: duplicate key 'duration' (also on line 1)",
    ),
    ("plant-list", "plant: [1, 2]\n", 2, "plant = [1, 2] must be a mapping of"),
    ("simulator-list", "simulator: [1]\n", 2, "simulator = [1] must be a mapping of"),
    ("metrics-scalar", "metrics: 3\n", 2, "metrics = 3 must be a mapping of"),
    (
        "figures-mapping",
        "figures: {kind: tracking}\n",
        2,
        "figures = {'kind': 'tracking'} must be a list",
    ),
    (
        "reference-scalar",
        "reference: 5\n",
        2,
        "reference = 5 must be a mapping tagged with one of !QuinticReference",
    ),
    ("reference-unknown-tag", "reference: !Square {a: 1}\n", 2, "tag !Square is unknown"),
    ("top-level-list", "- 1\n- 2\n", 2, "not a mapping of scenario keys"),
    ("unknown-key", "durations: 3\n", 2, "durations is not a known key"),
    (
        "unknown-nested-key",
        "plant:\n  motor:\n    stiffness: [1.0, 2.0]\n",
        2,
        "plant.motor.stiffness is not a known key",
    ),
    ("string-for-number", "duration: fifteen\n", 2, "duration = 'fifteen' must be a number"),
    (
        "integration-scheme",
        "simulator: {integration_scheme: foo_bar}\n",
        2,
        "simulator.integration_scheme = 'foo_bar' is unknown: choose one of",
    ),
    (
        "fixed-step-rk5",
        "simulator: {integration_scheme: runge_kutta5}\n",
        2,
        "needs simulator.use_error_control: true",
    ),
    (
        "start-time",
        "simulator: {start_time: 1.0}\n",
        2,
        "simulator.start_time = 1.0 is not supported",
    ),
    (
        "negative-step",
        "simulator: {max_step_size: -1.0}\n",
        2,
        "simulator.max_step_size = -1 is outside",
    ),
    (
        "encoder-overflow",
        "sensor: {encoder_resolution_deg: 1.0e-12}\n",
        2,
        "sensor.encoder_resolution_deg = 1e-12 is outside the allowed range [1e-06, 360]",
    ),
    (
        "encoder-not-whole",
        "sensor: {encoder_resolution_deg: 0.07}\n",
        2,
        "sensor.encoder_resolution_deg = 0.07 is not allowed",
    ),
    (
        "cutoff-without-encoder",
        "sensor: {velocity_cutoff_hz: 20.0}\n",
        2,
        "sensor.velocity_cutoff_hz = 20 needs sensor.encoder_resolution_deg",
    ),
    (
        "cutoff-nan",
        "sensor: {encoder_resolution_deg: 0.045, velocity_cutoff_hz: .nan}\n",
        2,
        "sensor.velocity_cutoff_hz = nan is not finite",
    ),
    ("duration-huge", "duration: 1.0e308\n", 2, "duration = 1e+308 is outside the allowed range"),
    ("duration-1e300", "duration: 1.0e300\n", 2, "duration = 1e+300 is outside"),
    (
        "duration-below-period",
        "duration: 1.0e-9\n",
        2,
        "duration = 1e-09 s is shorter than one controller period",
    ),
    ("duration-nan", "duration: .nan\n", 2, "duration = nan is not finite"),
    ("period-zero", "period: 0\n", 2, "period = 0 is outside"),
    (
        "sinusoid-negative-frequency",
        "reference: !SinusoidReference {amplitudes_deg: [1.0], frequencies_hz: [-1.0]}\n",
        2,
        "reference.frequencies_hz[0] = -1 is outside the allowed range [0, inf)",
    ),
    (
        "sinusoid-nan-amplitude",
        "reference: !SinusoidReference {amplitudes_deg: [.nan], frequencies_hz: [1.0]}\n",
        2,
        "reference.amplitudes_deg[0] = nan is not finite",
    ),
    (
        "quintic-nan-time",
        "reference: !QuinticReference {times: [0.0, .nan]}\n",
        2,
        "reference.times[1] = nan is not finite",
    ),
    ("payload-negative", "plant: {payload_mass: -1.0}\n", 2, "plant.payload_mass = -1 is outside"),
    (
        "stiffness-negative",
        "plant: {motor: {Ks: [-1.0, 1.0]}}\n",
        2,
        "plant.motor.Ks[0] = -1 is outside",
    ),
    (
        "friction-nan",
        "plant: {friction: {Fc: [.nan, 0.2]}}\n",
        2,
        "plant.friction.Fc[0] = nan is not finite",
    ),
    ("link-model", "plant: {link_model: magic}\n", 2, "plant.link_model = 'magic' is unknown"),
    (
        "initial-phase-nan",
        "metrics: {initial_phase: [.nan, 1.0]}\n",
        2,
        "metrics.initial_phase = [nan, 1.0] must be [start, end]",
    ),
    ("window-reversed", "metrics: {windows: [[2.0, 1.0]]}\n", 2, "metrics.windows[0]"),
    (
        "disturbance-inf",
        "disturbance: {amplitude: .inf}\n",
        2,
        "disturbance.amplitude = inf is not finite",
    ),
    ("figure-kind", "figures: [{kind: pie}]\n", 2, "figures[0].kind = 'pie' is unknown"),
    ("base-unknown-name", "base: paper-foo\n", 2, "base = 'paper-foo' in"),
    ("base-missing-file", "base: nothere.yaml\n", 2, "base = 'nothere.yaml' in"),
    ("base-not-a-string", "base: [1]\n", 2, "base = [1] must be a built-in scenario name"),
    ("base-self", "base: scenario.yaml\n", 2, "base: forms a cycle"),
]


@pytest.mark.parametrize(
    "text, code, fragment", [pytest.param(t, c, f, id=i) for i, t, c, f in YAML_ROWS]
)
def test_bad_scenario_file(tmp_path, text, code, fragment):
    work = tmp_path / "work"
    (work / "in").mkdir(parents=True)
    path = work / "in" / "scenario.yaml"
    path.write_text(text)
    out = work / "out"
    done = run_in_process(*SIMULATE, "--scenario", path, "--out", out, cwd=tmp_path, timeout=60)
    assert done.returncode == code, done.stderr
    line = one_line(done)
    assert line.startswith("drake-cable-arm: error: ") and fragment in line, line
    assert files_under(tmp_path) == ["work/in/scenario.yaml"]  # nothing written anywhere


def test_non_utf8_and_binary_files_are_named(tmp_path, capsys):
    for name, data, fragment in [
        ("latin.yaml", b"name: caf\xe9\n", "is not UTF-8 text"),
        ("binary.yaml", b"\x7fELF\x02\x01\x00\x00", "NUL bytes"),
    ]:
        path = tmp_path / name
        path.write_bytes(data)
        assert main(SIMULATE + ["--scenario", str(path), "--out", str(tmp_path / "o")]) == 2
        line = one_error_line(capsys)
        assert str(path) in line and fragment in line, line
    assert not (tmp_path / "o").exists()


# (id, argv after the command's name, exit code, fragment); {out} is a fresh folder, {file}
# an existing file, {tmp} the test's folder.
ARGV_ROWS = [
    (
        "duration-1e308",
        SIMULATE[:3] + ["--scenario", "paper-simulation", "--duration", "1e308"],
        2,
        "--duration: 1e308 s is not allowed",
    ),
    (
        "duration-1e300",
        ["reproduce", "--duration", "1e300"],
        2,
        "--duration: 1e300 s is not allowed: at most 10000 s",
    ),
    (
        "duration-negative",
        SIMULATE[:3] + ["--scenario", "paper-simulation", "--duration", "-1"],
        2,
        "--duration: -1 is not allowed: must be > 0",
    ),
    (
        "duration-nan",
        SIMULATE[:3] + ["--scenario", "paper-simulation", "--duration", "nan"],
        2,
        "--duration: nan is not allowed",
    ),
    (
        "duration-word",
        SIMULATE[:3] + ["--scenario", "paper-simulation", "--duration", "ten"],
        2,
        "'ten' is not a number",
    ),
    ("jobs-zero", ["reproduce", "--jobs", "0"], 2, "--jobs: 0 is not allowed: must be >= 1"),
    ("jobs-word", ["reproduce", "--jobs", "two"], 2, "'two' is not a whole number"),
    (
        "out-is-a-file",
        SIMULATE + ["--scenario", "paper-simulation", "--out", "{file}"],
        2,
        "is a file, not a folder",
    ),
    (
        "out-under-a-file",
        SIMULATE + ["--scenario", "paper-simulation", "--out", "{file}/sub"],
        2,
        "cannot be written: Not a directory",
    ),
    (
        "reproduce-out-is-a-file",
        ["reproduce", "--out", "{file}", "--duration", "0.05"],
        2,
        "--out '{file}' is a file, not a folder",
    ),
    (
        "unknown-scenario",
        SIMULATE + ["--scenario", "paper-simulation-9"],
        2,
        "scenario = 'paper-simulation-9' is unknown",
    ),
    ("missing-file", SIMULATE + ["--scenario", "{tmp}/missing.yaml"], 2, "does not exist"),
    ("folder-as-file", SIMULATE + ["--scenario", "{tmp}/dir.yaml"], 2, "is a folder"),
    ("unknown-command", ["simulat"], 2, "invalid choice: 'simulat'"),
    (
        "missing-argument",
        ["simulate", "--scenario", "paper-simulation"],
        2,
        "the following arguments are required: --controller",
    ),
    (
        "check-gains-negative",
        ["check-gains", "--delta1", "-1", "--delta2", "1"],
        2,
        "--delta1: -1 is not allowed",
    ),
    ("figure-format", ["reproduce", "--figure-format", "gif"], 2, "invalid choice: 'gif'"),
]


@pytest.mark.parametrize(
    "argv, code, fragment", [pytest.param(a, c, f, id=i) for i, a, c, f in ARGV_ROWS]
)
def test_bad_command_line(tmp_path, argv, code, fragment):
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "dir.yaml").mkdir()
    subs = {"{file}": str(tmp_path / "afile"), "{tmp}": str(tmp_path)}
    argv = [substitute(a, subs) for a in argv]
    if "--out" not in argv and argv[0] in ("simulate", "reproduce"):
        argv += ["--out", str(tmp_path / "out")]
    done = run_in_process(*argv, cwd=tmp_path, timeout=60)
    assert done.returncode == code, done.stderr
    line = one_line(done)
    assert substitute(fragment, subs) in line, line
    assert not (tmp_path / "out").exists()


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("drake-cable-arm ")


@pytest.mark.parametrize("where", ["scenario-folder-is-a-file", "npz-is-a-folder"])
def test_output_locations_checked_before_simulating(tmp_path, capsys, where):
    out = tmp_path / "out"
    if where == "scenario-folder-is-a-file":
        out.mkdir()
        (out / "paper-simulation").write_text("x")
        fragment = "is a file, not a folder"
    else:
        (out / "paper-simulation" / "sm_sta.npz").mkdir(parents=True)
        fragment = "sm_sta.npz' is a folder"
    assert main(SIMULATE + ["--scenario", "paper-simulation", "--out", str(out)]) == 2
    assert fragment in one_error_line(capsys)
    assert "simulated in" not in capsys.readouterr().out
    for command in (["reproduce", "--duration", "0.05", "--jobs", "1", "--out", str(out)],):
        assert main(command) == 2
        assert fragment in one_error_line(capsys)


def test_user_file_without_name_takes_its_stem(tmp_path, capsys):
    """Never a built-in's name: a file without ``name:`` writes under its own stem (a .YAML
    suffix is accepted too), and a file built on a built-in does not inherit its name."""
    (tmp_path / "My-Run.YAML").write_text("duration: 0.05\n")
    (tmp_path / "variant.yaml").write_text("base: paper-simulation\n")
    out = tmp_path / "out"
    assert main(SIMULATE + ["--scenario", str(tmp_path / "My-Run.YAML"), "--out", str(out)]) == 0
    assert main(SIMULATE + ["--scenario", str(tmp_path / "variant.yaml"), "--out", str(out)]) == 0
    assert sorted(os.listdir(out)) == ["My-Run", "variant"]
    assert load_scenario(tmp_path / "variant.yaml").figure_prefix == "variant"


def test_disk_full_is_one_line_and_keeps_the_old_pair(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    argv = SIMULATE + ["--scenario", "paper-simulation", "--out", str(out)]
    assert main(argv) == 0
    folder = out / "paper-simulation"
    before = {n: (folder / n).read_bytes() for n in os.listdir(folder)}
    capsys.readouterr()

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np, "savetxt", full)
    assert main(argv[:4] + ["0.06"] + argv[5:]) == 2
    line = one_error_line(capsys)
    assert "sm_sta.csv: No space left on device; nothing was replaced" in line, line
    assert {n: (folder / n).read_bytes() for n in os.listdir(folder)} == before


def test_write_together_is_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    write_together([(a, lambda f: f.write("old a"), False), (b, lambda f: f.write("old b"), False)])

    def fails(f):
        f.write("half")
        raise KeyboardInterrupt  # as SIGINT would, half-way through the second file

    with pytest.raises(KeyboardInterrupt):
        write_together([(a, lambda f: f.write("new a"), False), (b, fails, False)])
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt"]


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    stale = tmp_path / f"{TMP_PREFIX}{dead}-abc-run.npz"
    stale.write_text("partial")
    mine = tmp_path / f"{TMP_PREFIX}{os.getpid()}-abc-run.npz"
    mine.write_text("in progress")
    write_together([(tmp_path / "x.txt", lambda f: f.write("x"), False)])
    assert sorted(os.listdir(tmp_path)) == [mine.name, "x.txt"]


# --- relative paths from the working folder, as a user types them --------------------------
# In this process (conftest.run_in_process: exit code, stderr and files as a fresh
# interpreter's); the same refusals in a fresh interpreter: simulate's in
# tests/test_cli.py::test_simulate_bad_input_in_a_subprocess, reproduce's just below.

RELATIVE_ROWS = [
    ("tab", "name: x\nduration:\t3\n", "a tab character"),
    ("escape", "name: ../escaped\n", "name = '../escaped' is not allowed"),
    ("huge", "duration: 1.0e308\n", "duration = 1e+308 is outside"),
]


@pytest.mark.parametrize("text, fragment", [pytest.param(t, f, id=i) for i, t, f in RELATIVE_ROWS])
def test_bad_input_given_by_relative_paths(tmp_path, text, fragment):
    (tmp_path / "s.yaml").write_text(text)
    proc = run_in_process(*SIMULATE, "--scenario", "s.yaml", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert sorted(os.listdir(tmp_path)) == ["s.yaml"]
    assert not os.path.exists(tmp_path.parent / "escaped")


def test_bad_argument_through_a_process(tmp_path):
    """reproduce's bad input as the shell sees it: a fresh interpreter, exit 2, one line."""
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_cable_arm",
            "reproduce",
            "--duration",
            "1e308",
            "--out",
            "out",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--duration: 1e308 s is not allowed" in lines[0], proc.stderr
    assert os.listdir(tmp_path) == []
