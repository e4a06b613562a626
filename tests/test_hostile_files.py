"""Special files where the product expects a file it reads, table-driven (issue 30): a FIFO, a
link to /dev/zero, a folder, a socket. Each is opened only through ``files.open_regular``
(never blocking, checked on the open descriptor), so each is refused in one line naming the
file and what it is, exit 2, before anything runs (the integrator cache's entry too; a damaged
regular entry is simply absent).
"""

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import CAMPAIGN, CAMPAIGN_RUN, files_under, one_error_line, run_in_process
from drake_cable_arm.cli import main
from drake_cable_arm.errors import ConfigError
from drake_cable_arm.files import check_regular, open_regular, read_regular

SCENARIO = "name: tiny\nduration: 0.05\nmetrics: {windows: [[0.0, 0.05]]}\n"
SIM = ["simulate", "--controller", "sm_sta", "--duration", "0.05", "--out", "{d}/out"]


def _fifo(path):
    os.mkfifo(path)


def _zero(path):
    os.symlink("/dev/zero", path)


def _folder(path):
    os.mkdir(path)


def _socket(path):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    return s  # kept open by the caller until the test ends


MAKERS = {"fifo": (_fifo, "a FIFO"), "zero": (_zero, "a character device")}

# (id, {file: text}, the special file, argv ({d}: the work folder), fragment of the line).
ROWS = [
    ("scenario", {}, "s.yaml", ["validate", "{d}/s.yaml"], "scenario file '{d}/s.yaml' is"),
    ("simulate-scenario", {}, "s.yaml", SIM + ["--scenario", "{d}/s.yaml"], "'{d}/s.yaml' is"),
    (
        "base",
        {"s.yaml": "base: b.yaml\nname: x\n"},
        "b.yaml",
        ["validate", "{d}/s.yaml"],
        "file '{d}/b.yaml' is",
    ),
    (
        "gains",
        {"s.yaml": SCENARIO},
        "g.yaml",
        SIM + ["--scenario", "{d}/s.yaml", "--gains", "{d}/g.yaml"],
        "'{d}/g.yaml' is",
    ),
    ("campaign-spec", {}, "c.yaml", CAMPAIGN_RUN, "campaign file '{d}/c.yaml' is"),
    (
        "margin-spec",
        {},
        "m.yaml",
        ["margin", "{d}/m.yaml", "--out", "{d}/out", "--workers", "1"],
        "'{d}/m.yaml' is",
    ),
    (
        "tune-spec",
        {},
        "t.yaml",
        ["tune", "{d}/t.yaml", "--out", "{d}/out", "--workers", "1"],
        "'{d}/t.yaml' is",
    ),
    (
        "plugin",
        {"s.yaml": SCENARIO},
        "p.py",
        ["simulate", "--controller", "{d}/p.py:X", "--scenario", "{d}/s.yaml", "--out", "{d}/out"],
        "'{d}/p.py' is",
    ),
    (
        "urdf",
        {"s.yaml": SCENARIO + "plant: {urdf: arm.urdf}\n"},
        "arm.urdf",
        SIM + ["--scenario", "{d}/s.yaml"],
        "arm.urdf' is",
    ),
    ("lock", {"c.yaml": CAMPAIGN}, "out/.lock", CAMPAIGN_RUN, ".lock is"),
    ("manifest", {"c.yaml": CAMPAIGN}, "out/campaign.json", CAMPAIGN_RUN, "campaign.json"),
]


def _run(tmp_path, files, special, maker, argv):
    """The command in this process (conftest.run_in_process), under a timeout: a read that
    blocked on the special file fails the test instead of hanging it."""
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / special).parent.mkdir(parents=True, exist_ok=True)
    maker(tmp_path / special)
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    done = run_in_process(*argv, cwd=tmp_path, timeout=60)
    assert "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    return done.returncode, line


@pytest.mark.parametrize("kind", sorted(MAKERS))
@pytest.mark.parametrize(
    "files, special, argv, fragment", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS]
)
def test_a_special_file_is_refused_in_one_line(tmp_path, kind, files, special, argv, fragment):
    maker, words = MAKERS[kind]
    code, line = _run(tmp_path, files, special, maker, argv)
    assert code == 2, line
    assert fragment.replace("{d}", str(tmp_path)) in line, line
    # (inside a study's folder a link is refused as a link, whatever it points to)
    assert words in line or (kind == "zero" and "a symbolic link" in line), line
    assert "does not exist" not in line, line
    out = tmp_path / "out"
    left = [f for f in files_under(out) if f not in (".lock", "campaign.json")]
    assert not out.exists() or left == [], left


def test_a_folder_and_a_socket_are_named_for_what_they_are(tmp_path):
    (tmp_path / "d.yaml").mkdir()
    with pytest.raises(ConfigError, match="is a folder, not a regular file"):
        read_regular(tmp_path / "d.yaml", "scenario file")
    sock = _socket(tmp_path / "s.yaml")
    try:
        with pytest.raises(ConfigError, match="is a socket, not a regular file"):
            check_regular(tmp_path / "s.yaml", "scenario file")
    finally:
        sock.close()
    assert check_regular(tmp_path, "folder", folder=True) == str(tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        open_regular(tmp_path / "missing.yaml", "scenario file")
    os.symlink(tmp_path / "missing.yaml", tmp_path / "broken.yaml")
    with pytest.raises(ConfigError, match="is a broken symbolic link"):
        open_regular(tmp_path / "broken.yaml", "scenario file")


def test_the_size_bound_is_checked_on_the_open_file(tmp_path):
    path = tmp_path / "big.json"
    path.write_bytes(b"x" * 5000)
    with pytest.raises(ConfigError, match=r"is 5 kB: at most 4 kB is read \(a bound\)"):
        open_regular(path, "cache entry", 4000, why="a bound")
    assert read_regular(path, "cache entry", 5000) == b"x" * 5000


def test_a_stored_part_that_is_a_fifo_is_refused_by_name(tmp_path):
    """A part of a resumed study's records that is a FIFO (or a link to /dev/zero: a link,
    refused as such) is 'damaged', named, never read."""
    from drake_cable_arm.studies.store import StudyStore

    store = StudyStore(str(tmp_path), "campaign", "h" * 64, name="c", inputs={"c.yaml": "0" * 64})
    store.open()
    os.mkfifo(os.path.join(store.parts, "part-x.parquet"))
    with pytest.raises(ConfigError, match=r"part-x.parquet is damaged \(it is a FIFO"):
        store.verify()


def test_validate_says_what_a_special_file_is_in_a_fresh_interpreter(tmp_path):
    """As the user runs it: the FIFO is named, nothing blocks (a writer never comes)."""
    os.mkfifo(tmp_path / "s.yaml")
    done = subprocess.run(
        [sys.executable, "-m", "drake_cable_arm", "validate", str(tmp_path / "s.yaml")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "is a FIFO (named pipe), not a regular file" in line, line


@pytest.mark.parametrize("kind", sorted(MAKERS))
def test_a_cache_entry_that_is_special_is_refused_in_one_line(tmp_path, monkeypatch, capsys, kind):
    """A FIFO or a /dev/zero link as the integrator cache's entry (the package writes regular
    files there: it was planted) is named, never opened: one line, exit 2, nothing run."""
    from drake_cable_arm.loop import first_run
    from drake_cable_arm.scenario import load_scenario

    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    (tmp_path / "s.yaml").write_text(SCENARIO + "plant: {motor: {Ks: [3.0e4, 1.0e4]}}\n")
    path = first_run._cache_path(first_run.settings_key(load_scenario(str(tmp_path / "s.yaml"))))
    os.makedirs(os.path.dirname(path))
    MAKERS[kind][0](path)
    argv = [a.replace("{d}", str(tmp_path)) for a in SIM + ["--scenario", "{d}/s.yaml"]]
    assert main(argv) == 2
    line = one_error_line(capsys)
    assert f"the integrator cache entry {path!r} is {MAKERS[kind][1]}" in line, line
    assert "set DRAKE_CABLE_ARM_CACHE to another folder" in line, line
    assert not (tmp_path / "out" / "tiny").exists()


def test_a_missing_or_damaged_cache_entry_is_absent(tmp_path, monkeypatch):
    """A missing entry, or a regular one that is not JSON, is simply absent: the check runs
    (over the run's span) and its result replaces the entry."""
    from drake_cable_arm.loop import first_run
    from drake_cable_arm.scenario import load_scenario, resolve_run

    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    scenario = load_scenario("paper-simulation")
    scenario.duration, scenario.plant.motor.Ks = 0.02, [3.0e4, 1.0e4]
    run = resolve_run(scenario, "sm_sta")
    path = first_run._cache_path(first_run.settings_key(scenario))
    os.makedirs(os.path.dirname(path))
    Path(path).write_bytes(b"\x00\xff not json")
    lines = []
    check = first_run.first_run_check(run, log=lambda *a, **k: lines.append(a[0]))
    assert not isinstance(check, str) and check.duration == pytest.approx(0.02)
    assert lines and lines[0].startswith("first run on this arm / simulator setting")
    assert json.loads(Path(path).read_text())["duration"] == pytest.approx(0.02)
