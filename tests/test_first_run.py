"""The first run on a new arm or new simulator settings checks its integrator once, on its first
second, and prints the deviation; the result is cached by the content of the plant and
simulator blocks, so a second run does not repeat it (a cached warning is printed again); a
built-in scenario's settings are never checked."""

import json
from pathlib import Path

from drake_cable_arm.cli import main
from drake_cable_arm.loop.first_run import settings_key
from drake_cable_arm.scenario import load_scenario


def _simulate(path, out, capsys):
    code = main(["simulate", "--scenario", str(path), "--controller", "sm_sta", "--out", str(out)])
    return code, capsys.readouterr().out


def test_a_new_simulator_block_is_checked_once_and_cached(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "rk3.yaml"
    path.write_text(
        "name: rk3\nduration: 0.3\n"
        "simulator: {integration_scheme: runge_kutta3, max_step_size: 0.0005}\n"
    )
    code, out = _simulate(path, tmp_path / "a", capsys)
    assert code == 0
    (line,) = [x for x in out.splitlines() if x.startswith("first run")]
    assert line.startswith(
        "first run on this arm / simulator setting: integrator check over the first 0.3 s: "
        "largest |q - q_tight| = "
    )
    assert "simulator runge_kutta3, fixed step 0.0005 s against runge_kutta5" in line
    (cached,) = (tmp_path / "cache" / "integrator-checks").iterdir()
    record = json.loads(cached.read_text())
    assert record["report"].splitlines()[0] == line.split(": ", 1)[1]
    assert record["max_dev_deg"] > 0
    # The same blocks again, in another file and another scenario name: not checked again.
    other = tmp_path / "again.yaml"
    other.write_text(path.read_text().replace("name: rk3", "name: again"))
    code, out = _simulate(other, tmp_path / "b", capsys)
    assert code == 0
    if record["trusted"]:
        assert "integrator check" not in out
    else:  # the warning again, from the cache: "checked before (cached)"
        assert "first run on these settings, checked before (cached): " in out
    assert len(list((tmp_path / "cache" / "integrator-checks").iterdir())) == 1


def test_a_builtin_arm_and_simulator_are_not_checked(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "short.yaml"
    path.write_text("name: short\nduration: 0.05\n")  # paper-simulation's plant and simulator
    code, out = _simulate(path, tmp_path / "a", capsys)
    assert code == 0 and "first run" not in out
    assert not (tmp_path / "cache").exists()


def test_the_key_is_the_content_of_the_blocks(tmp_path):
    base = load_scenario("paper-simulation")
    renamed = load_scenario("paper-simulation")
    renamed.name, renamed.duration, renamed.delay_samples = "x", 3.0, 2
    assert settings_key(base) == settings_key(renamed)  # not the name, duration or delay
    stiffer = load_scenario("paper-simulation")
    stiffer.plant.motor.Ks = [4.0e4, 1.0e4]
    assert settings_key(stiffer) != settings_key(base)
    urdf = tmp_path / "arm.urdf"
    from drake_cable_arm.plant.arm_model import default_urdf_path

    urdf.write_bytes(Path(default_urdf_path()).read_bytes())
    copy = load_scenario("paper-simulation")
    copy.plant.urdf = str(urdf)  # the same URDF content at another path
    assert settings_key(copy) == settings_key(base)
    urdf.write_text(urdf.read_text().replace("<robot", "<robot ", 1))
    assert settings_key(copy) != settings_key(base)


def test_reproduce_and_tune_check_a_new_setting_first(tmp_path, monkeypatch, capsys):
    """Every command that runs a scenario checks a new setting first: reproduce and tune as
    simulate does (one check, cached, shared across the commands)."""
    monkeypatch.setenv("DRAKE_CABLE_ARM_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "rk3.yaml"
    path.write_text(
        "name: rk3\nduration: 0.1\n"
        "simulator: {integration_scheme: runge_kutta3, max_step_size: 0.0005}\n"
    )
    args = ["--scenario", str(path), "--controllers", "sm_sta", "--no-figures", "--jobs", "1"]
    assert main(["reproduce", *args, "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    (line,) = [x for x in out.splitlines() if x.startswith("first run")]
    assert "integrator check over the first 0.1 s" in line
    assert len(list((tmp_path / "cache" / "integrator-checks").iterdir())) == 1
    # The tune of another setting (a 0.3 ms step) checks it before its first generation.
    path.write_text(path.read_text().replace("0.0005", "0.0003"))
    spec = tmp_path / "t.yaml"
    spec.write_text(
        f"scenario: {path}\ncontroller: sm_sta\nstart: paper-simulation\n"
        "search: {k1: [0.5, 5.0]}\nbudget: 5\npopsize: 4\n"
    )
    assert (
        main(["tune", str(spec), "--out", str(tmp_path / "t"), "--workers", "1", "--no-figures"])
        == 0
    )
    out = capsys.readouterr().out
    lines = out.splitlines()
    first = [i for i, x in enumerate(lines) if x.startswith("first run")]
    start = [i for i, x in enumerate(lines) if x.startswith("tune sm_sta")]
    assert len(first) == 1 and start and first[0] < start[0]
    assert len(list((tmp_path / "cache" / "integrator-checks").iterdir())) == 2
