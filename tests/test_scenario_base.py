"""Scenario files that build on another (``base:``): overrides merge over the base key by key,
chains follow files relative to the file naming them, cycles and unknown bases are refused,
and the outputs' names (``name``, ``figure_prefix``) are never inherited."""

import os
from pathlib import Path

import pytest

from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.schema import SinusoidReference


def write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_chained_overrides_merge_over_the_base(tmp_path):
    write(
        tmp_path / "bases" / "heavy.yaml",
        "base: paper-experiment-1\nname: heavy\nplant: {payload_mass: 0.7}\n",
    )
    top = write(
        tmp_path / "top.yaml",
        "base: bases/heavy.yaml\nsensor:\n  velocity_cutoff_hz: 15.0\n"
        "plant:\n  motor: {Ks: [1.5e4, 1.0e4]}\n",
    )
    s = load_scenario(top)
    assert s.name == "top" and s.figure_prefix == "top"  # not heavy's, not exp1's
    assert s.plant.payload_mass == 0.7  # from heavy.yaml
    assert s.plant.motor.Ks == [1.5e4, 1.0e4]  # from top.yaml ...
    assert s.plant.motor.J == [0.5, 0.2]  # ... the rest of motor kept
    assert (s.sensor.encoder_resolution_deg, s.sensor.velocity_cutoff_hz) == (0.045, 15.0)
    assert isinstance(s.reference, SinusoidReference) and s.duration == 40.0
    assert s.metrics.windows == [[20.0, 40.0]]
    # A heavier arm with other cables and sensor is no longer the paper's experiment one: it
    # inherits no paper table (no "Paper" lines, no paper figure numbers), and says so.
    assert s.paper_table is None
    assert "based on bases/heavy.yaml, with its plant, sensor changed" in s.description
    kept = write(tmp_path / "kept.yaml", "base: paper-experiment-1\nduration: 30.0\n")
    assert load_scenario(kept).paper_table == "table2"  # a shorter run is still the study
    own = write(tmp_path / "own.yaml", "base: bases/heavy.yaml\npaper_table: table2\n")
    assert load_scenario(own).paper_table == "table2"  # set in the file itself: kept


def test_paper_experiment_2_is_experiment_1_with_a_payload():
    one, two = load_scenario("paper-experiment-1"), load_scenario("paper-experiment-2")
    assert two.plant.payload_mass == 0.5 and one.plant.payload_mass == 0.0
    assert (two.name, two.figure_prefix, two.paper_table) == (
        "paper-experiment-2",
        "exp2",
        "table3",
    )
    assert [(f.kind, f.number) for f in two.figures][:3] == [
        ("errors", 12),
        ("inputs", 13),
        ("errors_peak", 14),
    ]
    for key in ("duration", "reference", "disturbance", "sensor", "gains", "period", "metrics"):
        assert getattr(two, key) == getattr(one, key), key


def test_the_lowpass_example_builds_on_experiment_1():
    here = os.path.dirname(__file__)
    s = load_scenario(os.path.join(here, "..", "examples", "experiment-1-lowpass.yaml"))
    one = load_scenario("paper-experiment-1")
    assert s.sensor.velocity_cutoff_hz == 20.0 and s.paper_table is None
    assert (s.name, s.figure_prefix) == ("experiment-1-lowpass", "exp1-lowpass")
    assert s.metrics == one.metrics and s.reference == one.reference


def test_a_relative_urdf_resolves_from_the_file_that_sets_it(tmp_path):
    write(tmp_path / "arms" / "arm.yaml", "plant: {urdf: models/arm.urdf}\n")
    top = write(tmp_path / "top.yaml", "base: arms/arm.yaml\nduration: 1.0\n")
    assert load_scenario(top).plant.urdf == str(tmp_path / "arms" / "models" / "arm.urdf")


def test_a_cycle_is_refused(tmp_path):
    write(tmp_path / "a.yaml", "base: b.yaml\n")
    write(tmp_path / "b.yaml", "base: a.yaml\n")
    with pytest.raises(ValueError, match=r"base: forms a cycle \(a.yaml -> b.yaml -> a.yaml\)"):
        load_scenario(tmp_path / "a.yaml")


def test_an_unknown_base_is_refused_by_its_path(tmp_path):
    top = write(tmp_path / "sub" / "top.yaml", "base: ../missing.yaml\n")
    with pytest.raises(ValueError) as info:
        load_scenario(top)
    message = str(info.value)
    assert "base = '../missing.yaml'" in message and str(top) in message
    assert os.path.join(str(tmp_path / "sub"), "../missing.yaml") in message


def test_an_error_in_a_base_names_the_base_file(tmp_path):
    write(tmp_path / "bad.yaml", "duration: fifteen\n")
    top = write(tmp_path / "top.yaml", "base: bad.yaml\n")
    with pytest.raises(ValueError, match=r"bad.yaml': duration = 'fifteen' must be a number"):
        load_scenario(top)


def test_base_must_stand_on_its_own_line(tmp_path):
    top = write(tmp_path / "top.yaml", "{base: paper-simulation, duration: 2.0}\n")
    with pytest.raises(ValueError, match="put base: on a line of its own"):
        load_scenario(top)


def test_a_loaded_scenario_is_the_callers_own_and_an_edited_file_loads_anew(tmp_path, monkeypatch):
    """Loads are kept (a text is parsed once, a built-in loaded once by its files' texts):
    what a caller changes in its scenario is not what the next load gives, and an edited
    file, a user's or a built-in's, is read as it now is."""
    from drake_cable_arm.scenario import loading

    first = load_scenario("paper-experiment-2")
    ks = list(first.plant.motor.Ks)
    first.plant.payload_mass = 9.0
    first.plant.motor.Ks[0] = -1.0
    again = load_scenario("paper-experiment-2")
    assert again.plant.payload_mass == 0.5 and list(again.plant.motor.Ks) == ks
    assert load_scenario("paper-experiment-2").plant.motor is not again.plant.motor

    mine = write(tmp_path / "mine.yaml", "base: paper-experiment-1\nplant: {payload_mass: 0.2}\n")
    assert load_scenario(mine).plant.payload_mass == 0.2
    write(mine, "base: paper-experiment-1\nplant: {payload_mass: 0.3}\n")
    assert load_scenario(mine).plant.payload_mass == 0.3

    # The built-ins read from a copy whose experiment 1 (experiment 2's base) is edited.
    copies = tmp_path / "builtin"
    copies.mkdir()
    for name in loading.BUILTIN:
        (copies / f"{name}.yaml").write_bytes(Path(loading.builtin_path(name)).read_bytes())
    monkeypatch.setattr(loading, "builtin_path", lambda name: str(copies / f"{name}.yaml"))
    assert load_scenario("paper-experiment-2").duration == 40.0
    base = (copies / "paper-experiment-1.yaml").read_text()
    assert base.count("duration: 40.0\n") == 1
    (copies / "paper-experiment-1.yaml").write_text(
        base.replace("duration: 40.0", "duration: 12.5")
    )
    assert load_scenario("paper-experiment-2").duration == 12.5
    assert load_scenario("paper-experiment-1").duration == 12.5
