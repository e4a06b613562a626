"""Bad input, table-driven: every row is a YAML scenario file or a command line, the exit code
it must give, and a fragment of the one line it must print on stderr (no traceback, nothing
written). Most rows run in this process through ``cli.main(argv)``; a few through a real
subprocess. Then the Python API's argument checks, and the outputs' unit writing."""

import errno
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from drake_cable_arm.cli import main
from drake_cable_arm.files import TMP_PREFIX, write_together
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.run_spec import resolve_run

SIMULATE = ["simulate", "--controller", "sm_sta", "--duration", "0.05"]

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


def one_error_line(capsys):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    return lines[0]


def files_under(folder):
    return sorted(
        os.path.relpath(os.path.join(d, f), folder)
        for d, _, names in os.walk(folder)
        for f in names
    )


@pytest.mark.parametrize(
    "text, code, fragment", [pytest.param(t, c, f, id=i) for i, t, c, f in YAML_ROWS]
)
def test_bad_scenario_file(tmp_path, capsys, text, code, fragment):
    work = tmp_path / "work"
    (work / "in").mkdir(parents=True)
    path = work / "in" / "scenario.yaml"
    path.write_text(text)
    out = work / "out"
    assert main(SIMULATE + ["--scenario", str(path), "--out", str(out)]) == code
    line = one_error_line(capsys)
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
def test_bad_command_line(tmp_path, capsys, monkeypatch, argv, code, fragment):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "dir.yaml").mkdir()
    subs = {"{file}": str(tmp_path / "afile"), "{tmp}": str(tmp_path)}
    argv = [_sub(a, subs) for a in argv]
    if "--out" not in argv and argv[0] in ("simulate", "reproduce"):
        argv += ["--out", str(tmp_path / "out")]
    assert main(argv) == code
    line = one_error_line(capsys)
    assert _sub(fragment, subs) in line, line
    assert not (tmp_path / "out").exists()


def _sub(text, subs):
    for key, value in subs.items():
        text = text.replace(key, value)
    return text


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


# --- a few through a real process: the exit code and the one line, from the shell's view ----

SUBPROCESS_ROWS = [
    ("tab", "name: x\nduration:\t3\n", "a tab character"),
    ("escape", "name: ../escaped\n", "name = '../escaped' is not allowed"),
    ("huge", "duration: 1.0e308\n", "duration = 1e+308 is outside"),
]


@pytest.mark.parametrize(
    "text, fragment", [pytest.param(t, f, id=i) for i, t, f in SUBPROCESS_ROWS]
)
def test_bad_input_through_a_process(tmp_path, text, fragment):
    (tmp_path / "s.yaml").write_text(text)
    proc = subprocess.run(
        [sys.executable, "-m", "drake_cable_arm"]
        + SIMULATE
        + ["--scenario", "s.yaml", "--out", "out"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["s.yaml"]
    assert not os.path.exists(tmp_path.parent / "escaped")


def test_bad_argument_through_a_process(tmp_path):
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


# --- the Python API -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def loop():
    from drake_cable_arm.loop.closed_loop import MakeClosedLoop

    return MakeClosedLoop(resolve_run(load_scenario("paper-simulation"), "sm_sta"))


@pytest.mark.parametrize("duration", [-1.0, 0, 0.0, math.nan, math.inf, 1e308, "1", None])
def test_run_loop_refuses_a_bad_duration(loop, duration):
    from drake_cable_arm.loop.simulate import run_loop

    with pytest.raises(ValueError, match=r"^duration = "):
        run_loop(loop, duration, load_scenario("paper-simulation").simulator)


def test_run_loop_refuses_what_is_not_a_loop():
    from drake_cable_arm.loop.simulate import run_loop

    with pytest.raises(TypeError, match=r"^loop = .* must be a ClosedLoop"):
        run_loop("paper-simulation", 1.0, None)


def _reference():
    from drake_cable_arm.scenario.sources import reference_factory

    return reference_factory(load_scenario("paper-simulation").reference)


@pytest.mark.parametrize(
    "kwargs, error, fragment",
    [
        (dict(controller=None), TypeError, "controller = None must be a controller name"),
        (dict(controller=3), TypeError, "controller = 3 must be"),
        (
            dict(plant_config={"payload_mass": 1.0}),
            TypeError,
            "plant_config = dict must be a PlantConfig",
        ),
        (dict(sensor="encoders"), TypeError, "sensor = 'encoders' must be a SensorConfig"),
        (dict(reference=None), TypeError, "reference = None must be a function"),
        (dict(disturbance=1.0), TypeError, "disturbance = 1.0 must be a function"),
        (dict(period=-1e-3), ValueError, "period = -0.001 is outside"),
        (dict(period=math.nan), ValueError, "period = nan is not finite"),
    ],
)
def test_build_closed_loop_names_the_bad_argument(kwargs, error, fragment):
    from drake_cable_arm.loop.closed_loop import BuildClosedLoop

    args = dict(controller="sm_sta", reference=_reference())
    args.update(kwargs)
    with pytest.raises(error) as info:
        BuildClosedLoop(args.pop("controller"), "paper-simulation", **args)
    assert fragment in str(info.value)


def test_build_closed_loop_refuses_a_reference_returning_a_port():
    from drake_cable_arm.loop.closed_loop import BuildClosedLoop

    add = _reference()

    def returns_port(builder, n):
        return add(builder, n).get_output_port(0)

    with pytest.raises(TypeError, match=r"returned \w*OutputPort: it must add and return a System"):
        BuildClosedLoop("sm_sta", "paper-simulation", reference=returns_port)


# --- The study engines, plug-ins and gains files (issue 22), in this process -------------
# (id, {file name: text} written into the work folder, argv ({d}: that folder), exit code,
# fragment of the one line). Every row is refused before anything runs: --out stays empty.

CAMPAIGN = (
    "scenario: paper-experiment-1\n"
    "set: {duration: 0.05, metrics.windows: [[0.0, 0.05]]}\n"
    "controllers: [sm_sta]\n"
)
TUNE = (
    "scenario: paper-experiment-1\n"
    "set: {duration: 0.05, metrics.windows: [[0.0, 0.05]]}\n"
    "controller: cnftsm_sta\n"
    "search: {k1: [0.1, 10.0]}\n"
    "popsize: 2\n"
    "budget: 5\n"
)
BOMB = "".join(
    [f"x0: &x0 [{', '.join(['1.0'] * 9)}]\n"]
    + [f"x{i + 1}: &x{i + 1} [{', '.join([f'*x{i}'] * 9)}]\n" for i in range(8)]
)
DUCK = (
    "class Spec:\n    law = None\n    gains_type = dict\n    presets = {}\n    title = 't'\n"
    "X = Spec()\n"
)
CAMPAIGN_RUN = ["campaign", "{d}/c.yaml", "--out", "{d}/out", "--workers", "1", "--no-figures"]
TUNE_RUN = ["tune", "{d}/t.yaml", "--out", "{d}/out", "--workers", "1"]
SIM = ["simulate", "--scenario", "paper-simulation", "--duration", "0.05", "--out", "{d}/out"]

STUDY_ROWS = [
    # Specs checked like scenarios: the same loader, duplicate keys, tabs, numbers, aliases.
    (
        "campaign-duplicate-key",
        {"c.yaml": CAMPAIGN + "samples: 2\nsamples: 3\n"},
        CAMPAIGN_RUN,
        2,
        "line 5, column 1: duplicate key 'samples' (also on line 4)",
    ),
    ("campaign-tab", {"c.yaml": CAMPAIGN + "seed:\t3\n"}, CAMPAIGN_RUN, 2, "a tab character"),
    (
        "campaign-syntax",
        {"c.yaml": CAMPAIGN + "grid: {a: [1\n"},
        CAMPAIGN_RUN,
        2,
        "campaign file '{d}/c.yaml': line 5, column 1",
    ),
    (
        "tune-duplicate-key",
        {"t.yaml": TUNE + "budget: 7\n"},
        TUNE_RUN,
        2,
        "duplicate key 'budget' (also on line 6)",
    ),
    ("tune-tab", {"t.yaml": TUNE + "seed:\t3\n"}, TUNE_RUN, 2, "a tab character"),
    (
        "margin-duplicate-key",
        {"m.yaml": "scenario: paper-simulation\nscenario: paper-simulation\n"},
        ["margin", "{d}/m.yaml", "--out", "{d}/out"],
        2,
        "margin file '{d}/m.yaml': line 2, column 1: duplicate key 'scenario' (also on line 1)",
    ),
    (
        "gains-duplicate-key",
        {"g.yaml": "k1: 1.0\nk1: 2.0\n"},
        SIM + ["--controller", "cnftsm_sta", "--gains", "{d}/g.yaml"],
        2,
        "gains file '{d}/g.yaml': line 2, column 1: duplicate key 'k1'",
    ),
    (
        "number-spellings",  # 1e9 is a number (then out of bounds), not "must be a number"
        {"c.yaml": CAMPAIGN + "samples: 1e9\n"},
        CAMPAIGN_RUN,
        2,
        "samples = 1000000000 is not allowed: must be a whole number in [1, 100000]",
    ),
    (
        "alias-bomb-campaign-samples",
        {"c.yaml": CAMPAIGN + BOMB + "samples: *x8\n"},
        CAMPAIGN_RUN,
        2,
        "aliases expand to more than 100000 values",
    ),
    (
        "alias-bomb-gains-k1",
        {"g.yaml": BOMB + "k1: *x8\n"},
        SIM + ["--controller", "cnftsm_sta", "--gains", "{d}/g.yaml"],
        2,
        "gains file '{d}/g.yaml': line 6: its aliases expand to more than 100000 values",
    ),
    (
        "alias-bomb-scenario-duration",
        {"s.yaml": BOMB.replace("x", "d") + "duration: *d8\n"},
        ["simulate", "--scenario", "{d}/s.yaml", "--controller", "sm_sta", "--out", "{d}/out"],
        2,
        "scenario file '{d}/s.yaml': line 6: its aliases expand",
    ),
    (
        "gains-file-too-large",
        {"g.yaml": "k1: 1.0\n" + "# padding\n" * 120_000},
        SIM + ["--controller", "cnftsm_sta", "--gains", "{d}/g.yaml"],
        2,
        "gains file '{d}/g.yaml' is 1.2 MB: at most 1 MB is read",
    ),
    # Every size field bounded by a stated limit.
    (
        "samples-1e9",
        {"c.yaml": CAMPAIGN + "samples: 1000000000\n"},
        CAMPAIGN_RUN,
        2,
        "samples = 1000000000 is not allowed: must be a whole number in [1, 100000]",
    ),
    (
        "grid-too-large",
        {"c.yaml": CAMPAIGN + "grid: {seed: [" + ", ".join(map(str, range(20_000))) + "]}\n"},
        CAMPAIGN_RUN,
        2,
        "grid has more than 10000 points",
    ),
    (
        "runs-too-many",
        {"c.yaml": CAMPAIGN + "samples: 100000\ngrid: {seed: [1, 2]}\n"},
        CAMPAIGN_RUN,
        2,
        "= 200000 runs is too many: at most 100000",
    ),
    (
        "robust-samples-1e8",
        {"t.yaml": TUNE + "robust: {samples: 100000000}\n"},
        TUNE_RUN,
        2,
        "robust.samples = 100000000 must be a whole number in [0, 10000]",
    ),
    (
        "held-out-samples-1e8",
        {
            "t.yaml": TUNE
            + "robust: {samples: 1, vary: {plant.payload_mass: !Uniform {min: 0, max: 1}}}\n"
            + "held_out: {samples: 100000000, seed: 9}\n"
        },
        TUNE_RUN,
        2,
        "held_out.samples = 100000000 must be a whole number in [1, 10000]",
    ),
    (
        "max-tries-1e9",
        {"t.yaml": TUNE + "max_tries: 1e9\n"},
        TUNE_RUN,
        2,
        "max_tries = 1000000000 must be a whole number in [1, 10000]",
    ),
    (
        "budget-1e9",
        {"t.yaml": TUNE.replace("budget: 5", "budget: 1e9")},
        TUNE_RUN,
        2,
        "[1, 100000]",
    ),
    (
        "budget-option",
        {"t.yaml": TUNE},
        TUNE_RUN + ["--budget", "1000000000"],
        2,
        "--budget 1000000000 is not allowed: at most 100000 simulations",
    ),
    # Overlapping paths: one would silently replace the other.
    (
        "grid-over-vary",
        {
            "c.yaml": CAMPAIGN
            + "vary: {plant.motor.Ks: !UniformVector {min: [1.0e4, 1.0e4], max: [2.0e4, 2.0e4]}}\n"
            + "grid:\n  plant.motor.Ks[0]: [1.5e4, 2.5e4]\n"
        },
        CAMPAIGN_RUN,
        2,
        "vary.plant.motor.Ks overlaps grid.plant.motor.Ks[0]",
    ),
    (
        "set-under-grid",
        {"c.yaml": CAMPAIGN + "grid: {duration: [0.05, 0.1]}\n"},
        CAMPAIGN_RUN,
        2,
        "grid.duration overlaps set.duration",
    ),
    # Plug-ins contained: every exception at import is one line naming the file.
    *[
        (
            f"plugin-{kind}",
            {"p.py": code},
            SIM + ["--controller", "{d}/p.py:X"],
            2,
            f"the plug-in file '{{d}}/p.py' fails to load: {fragment}",
        )
        for kind, code, fragment in [
            ("raises", "raise RuntimeError('no robot here')\n", "RuntimeError: no robot here"),
            ("syntax-error", "def f(:\n", "SyntaxError: invalid syntax"),
            ("sys-exit", "import sys\nsys.exit(0)\n", "it calls sys.exit(0) at import"),
            ("keyboard-interrupt", "raise KeyboardInterrupt\n", "KeyboardInterrupt (line 1"),
            ("divides-by-zero", "x = 1 / 0\n", "ZeroDivisionError: division by zero"),
        ]
    ],
    (
        "plugin-in-campaign",
        {"p.py": "raise RuntimeError('boom')\n", "c.yaml": CAMPAIGN.replace("sm_sta", "p.py:X")},
        CAMPAIGN_RUN,
        2,
        "controllers[0]: controller = 'p.py:X': the plug-in file",
    ),
    (
        "plugin-duck-typed",
        {"p.py": DUCK},
        SIM + ["--controller", "{d}/p.py:X"],
        2,
        "presets = {} must be a non-empty mapping",
    ),
    # Nothing outside --out.
    (
        "figure-prefix-escapes",
        {"s.yaml": "base: paper-simulation\nfigure_prefix: ../../fig_escape\n"},
        ["reproduce", "--scenario", "{d}/s.yaml", "--controller", "sm_sta", "--out", "{d}/out"],
        2,
        "figure_prefix = '../../fig_escape' is not allowed: it names the figure files",
    ),
    # Honest outcomes and option errors by the option's name and units.
    (
        "search-outside-limits",
        {"t.yaml": TUNE.replace("k1: [0.1, 10.0]", "k1: [-10.0, -1.0]")},
        TUNE_RUN,
        2,
        "search.k1 = [-10, -1]: no value of the range is allowed",
    ),
    (
        "watchdog-ms",
        {},
        ["hardware-sim", "--scenario", "paper-simulation", "--watchdog-ms", "0.5"],
        2,
        "--watchdog-ms 0.5 is not allowed: at least one controller period, 1 ms",
    ),
    (
        "scheduler-timeout",
        {"c.yaml": CAMPAIGN},
        CAMPAIGN_RUN + ["--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "0"],
        2,
        "--scheduler-timeout 0.0 is not allowed",
    ),
]


@pytest.mark.parametrize(
    "files, argv, code, fragment",
    [pytest.param(f, a, c, m, id=i) for i, f, a, c, m in STUDY_ROWS],
)
def test_bad_study_input(tmp_path, capsys, monkeypatch, files, argv, code, fragment):
    monkeypatch.chdir(tmp_path)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    subs = {"{d}": str(tmp_path)}
    assert main([_sub(a, subs) for a in argv]) == code
    line = one_error_line(capsys)
    assert _sub(fragment, subs) in line, line
    out = tmp_path / "out"
    assert not out.exists() or files_under(out) == [], files_under(out)
