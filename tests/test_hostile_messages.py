"""Silent, misleading or unbounded answers, table-driven (issue 30): each message names the field,
its value and its allowed range; a Dask scheduler that is not one, or that never answers, is
refused at once or in bounded time, before a study claims its folder; the integrator cache is
data; a replay of a stored sample says when its inputs changed; ``simulate`` never writes
through a link in ``--out``."""

import json
import os
import socket

import pytest

from conftest import (
    CAMPAIGN,
    CAMPAIGN_RUN,
    MARGIN,
    MARGIN_RUN,
    TUNE,
    TUNE_RUN,
    one_error_line,
    run_in_process,
    substitute,
)
from drake_cable_arm.cli import main

HW = ["hardware-sim", "--scenario", "paper-simulation", "--watchdog-ms"]

# (id, {file: text}, argv ({d}: the work folder), fragment of the one line).
ROWS = [
    (
        "uniform-missing-max",
        {"c.yaml": CAMPAIGN + "vary:\n  plant.payload_mass: !Uniform {min: 0.0}\n"},
        CAMPAIGN_RUN,
        "vary.plant.payload_mass: !Uniform needs 'max' (it has min; a !Uniform takes min, max)",
    ),
    (
        "uniform-string",
        {"c.yaml": CAMPAIGN + "vary:\n  plant.payload_mass: !Uniform {min: a, max: 1.0}\n"},
        CAMPAIGN_RUN,
        "vary.plant.payload_mass.min = 'a' is not allowed: a !Uniform takes a number here",
    ),
    (
        "vector-string",
        {"c.yaml": CAMPAIGN + "vary:\n  plant.motor.Ks: !UniformVector {min: [1, a], max: [2]}\n"},
        CAMPAIGN_RUN,
        "vary.plant.motor.Ks.min = [1, 'a'] is not allowed: a !UniformVector takes a list",
    ),
    (
        "gaussian-nan",
        {"c.yaml": CAMPAIGN + "vary:\n  plant.payload_mass: !Gaussian {mean: .nan, stddev: 1}\n"},
        CAMPAIGN_RUN,
        "vary.plant.payload_mass.mean = nan is not allowed: nan is not finite",
    ),
    ("watchdog-inf", {}, HW + ["inf"], "--watchdog-ms: inf is not allowed: give a number in"),
    ("watchdog-big", {}, HW + ["5000"], "give a number in (0, 1000] ms"),
    ("watchdog-nan", {}, HW + ["nan"], "give a number in (0, 1000] ms"),
    (
        "margin-range-too-wide",
        {"m.yaml": MARGIN + "parameter: plant.payload_mass\nrange: [-1.0e308, 1.0e308]\n"},
        MARGIN_RUN,
        "range = [-1e+308, 1e+308] is too wide: its width high - low must be a finite number",
    ),
    (
        "margin-tolerance-too-coarse",
        {"m.yaml": MARGIN + "parameter: plant.payload_mass\nrange: [0.0, 1.0]\ntolerance: 2.0\n"},
        MARGIN_RUN,
        "tolerance = 2 is not allowed: it must be in (0, 1) (below the width of range [0, 1])",
    ),
    (
        "margin-set-of-the-parameter",
        {"m.yaml": MARGIN + "parameter: delay_samples\nrange: [0, 4]\nset: {delay_samples: 3}\n"},
        MARGIN_RUN,
        "set.delay_samples = 3 sets the parameter searched (delay_samples)",
    ),
    (
        "margin-set-of-its-list",
        {"m.yaml": MARGIN + "parameter: plant.motor.Ks[0]\nrange: [1.0, 4.0]\n"
         "set: {plant.motor.Ks: [2.0, 3.0]}\n"},
        MARGIN_RUN,
        "set.plant.motor.Ks = [2.0, 3.0] sets the parameter searched (plant.motor.Ks[0])",
    ),
]  # fmt: skip

SCHEDULERS = [
    ("not-an-address", "not an address", "is not a Dask scheduler address: give tcp://HOST:PORT"),
    ("http-url", "http://127.0.0.1:8786", "http:// is not a Dask protocol"),
    ("port-range", "tcp://127.0.0.1:99999", "a port is a whole number in [1, 65535]"),
    ("closed-port", "tcp://127.0.0.1:{closed}", "cannot connect to a Dask scheduler"),
    ("silent", "tcp://127.0.0.1:{silent}", "no Dask scheduler answered within 1 s"),
]
for _id, _address, _fragment in SCHEDULERS:
    for _run, _files in ((CAMPAIGN_RUN, {"c.yaml": CAMPAIGN}), (MARGIN_RUN, {"m.yaml": MARGIN}),
                         (TUNE_RUN, {"t.yaml": TUNE})):  # fmt: skip
        ROWS.append(
            (
                f"scheduler-{_id}-{_run[0]}",
                _files,
                _run + ["--scheduler", _address, "--scheduler-timeout", "1"],
                _fragment,
            )
        )


@pytest.fixture(scope="module")
def ports():
    """A port where nothing listens, and one where a server accepts and never answers."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        closed = probe.getsockname()[1]
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    yield {"{closed}": str(closed), "{silent}": str(server.getsockname()[1])}
    server.close()


@pytest.mark.parametrize("files, argv, fragment", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_a_message_names_the_field_its_value_and_range(tmp_path, ports, files, argv, fragment):
    """In this process (conftest.run_in_process), each under a bound: a command that waits for
    ever on a scheduler that never answers fails the test at its timeout."""
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    subs = {"{d}": str(tmp_path), **ports}
    done = run_in_process(*[substitute(a, subs) for a in argv], cwd=tmp_path, timeout=60)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert substitute(fragment, subs) in line, line
    assert not (tmp_path / "out").exists(), os.listdir(tmp_path / "out")  # nothing claimed


# --- the integrator cache is data --------------------------------------------------------


@pytest.fixture
def cache_entry(tmp_path, monkeypatch):
    """(the RunSpec of a new arm, its cache entry's path) in a cache of this test."""
    from drake_cable_arm.loop import first_run
    from drake_cable_arm.scenario import load_scenario, resolve_run

    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    scenario = load_scenario("paper-simulation")
    scenario.plant.motor.Ks = [3.1e4, 1.0e4]
    run = resolve_run(scenario, "sm_sta", duration=1.5)
    path = first_run._cache_path(first_run.settings_key(scenario))
    os.makedirs(os.path.dirname(path))
    return run, path


GOOD = {"trusted": False, "report": "r", "max_dev_deg": 0.5, "duration": 1.0}
# (id, what the entry holds): each is treated as absent (cached_check gives None).
ENTRIES = [
    ("a-list", [GOOD]),
    ("a-number", 3),
    ("trusted-no", {**GOOD, "trusted": "no"}),
    ("trusted-disagrees", {**GOOD, "trusted": True}),
    ("missing-report", {k: v for k, v in GOOD.items() if k != "report"}),
    ("report-not-text", {**GOOD, "report": ["x"]}),
    ("deviation-text", {**GOOD, "max_dev_deg": "0.5"}),
    ("deviation-nan", {**GOOD, "max_dev_deg": float("nan")}),
    ("no-span", {k: v for k, v in GOOD.items() if k != "duration"}),
    ("shorter-span", {**GOOD, "duration": 0.05}),
]


@pytest.mark.parametrize("held", [r[1] for r in ENTRIES], ids=[r[0] for r in ENTRIES])
def test_a_cache_entry_that_is_not_what_was_written_is_absent(cache_entry, held):
    from drake_cable_arm.loop.first_run import FIRST_RUN_S, cached_check

    _, path = cache_entry
    with open(path, "w") as f:
        json.dump(held, f)
    assert cached_check(path, FIRST_RUN_S) is None
    with open(path, "w") as f:
        json.dump(GOOD, f)
    assert cached_check(path, FIRST_RUN_S) == GOOD  # the same entry, well formed, stands
    with open(path, "w") as f:
        f.write("{not json")
    assert cached_check(path, FIRST_RUN_S) is None


def test_a_cached_report_reaches_the_terminal_escaped(cache_entry):
    """Untrusted text: the cached report's control characters are printed as escapes."""
    from drake_cable_arm.loop.first_run import first_run_check

    run, path = cache_entry
    with open(path, "w") as f:
        json.dump({**GOOD, "report": "deviation \x1b[2J\x1b]0;owned\x07 ok\nwarning: x"}, f)
    lines = []
    report = first_run_check(run, log=lambda *a, **k: lines.append(a[0]))
    assert report == "deviation \\x1b[2J\\x1b]0;owned\\x07 ok\nwarning: x"
    assert lines == [f"first run on these settings, checked before (cached): {report}"]
    assert not any(c in "".join(lines) for c in "\x1b\x07")


# --- a replayed sample, and links in simulate's --out ------------------------------------


def test_a_replayed_sample_says_its_gains_file_changed(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "g.yaml").write_text("preset: paper-simulation\nk1: [1.2]\n")
    (tmp_path / "c.yaml").write_text(
        "scenario: paper-simulation\ncontrollers: [sm_sta]\n"
        "set: {duration: 0.05, metrics.windows: [[0.0, 0.05]], gains.sm_sta: g.yaml}\n"
    )
    assert main(["campaign", "c.yaml", "--out", "out", "--workers", "1", "--no-figures"]) == 0
    replay = ["simulate", "--scenario", "out/samples/0.yaml", "--controller", "sm_sta"]
    capsys.readouterr()
    assert main(replay + ["--out", "r1"]) == 0
    assert "note: out/samples/0.yaml" not in capsys.readouterr().out  # unchanged: no note
    (tmp_path / "g.yaml").write_text("preset: paper-simulation\nk1: [2.2]\n")
    assert main(replay + ["--out", "r2"]) == 0
    notes = [x for x in capsys.readouterr().out.splitlines() if x.startswith("note: out/")]
    assert notes == [
        f"note: out/samples/0.yaml was written by a study whose input "
        f"'{tmp_path / 'g.yaml'}' changed since: this run is not a replay of its stored row "
        "(restore the file to replay it)"
    ]


@pytest.mark.parametrize("where", ["folder", "inside"])
def test_simulate_never_writes_through_a_link_in_out(tmp_path, capsys, where):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    if where == "folder":
        os.symlink(elsewhere, out / "paper-simulation")
    else:
        (out / "paper-simulation").mkdir()
        os.symlink(elsewhere / "x.npz", out / "paper-simulation" / "sm_sta.npz")
    argv = ["simulate", "--scenario", "paper-simulation", "--controller", "sm_sta"]
    assert main(argv + ["--duration", "0.05", "--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert "symbolic link" in line and line.startswith("drake-cable-arm: error: --out"), line
    assert os.listdir(elsewhere) == []


def test_an_unreachable_scheduler_is_refused_before_a_claim_from_python(tmp_path, ports):
    """The same through the API: ``run_campaign`` probes a ``Scheduler`` before its lock."""
    from drake_cable_arm.errors import ConfigError
    from drake_cable_arm.studies.campaign import load_campaign, run_campaign
    from drake_cable_arm.studies.execution_dask import Scheduler

    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    spec = load_campaign(str(tmp_path / "c.yaml"))
    for port, says in (("{closed}", "cannot connect"), ("{silent}", "no Dask scheduler answered")):
        scheduler = Scheduler(f"tcp://127.0.0.1:{ports[port]}", 1.0)
        with pytest.raises(ConfigError, match=says):
            run_campaign(spec, str(tmp_path / "out"), scheduler=scheduler, figures=False)
        assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError, match="http:// is not a Dask protocol"):
        Scheduler("http://127.0.0.1:8786")
