"""Sizes that allocate, bounded at load with their range in the message (issue 30): what
``validate`` passes can run, and what cannot run is refused by ``validate`` (exit 2, the field,
its value and its allowed range), never by a MemoryError after the run was built."""

import pytest

from conftest import one_error_line
from drake_cable_arm._validation import MAX_DELAY_SAMPLES
from drake_cable_arm.cli import main

# (id, scenario text, the controller validated (None: all), fragment of each line).
REFUSED = [
    (
        "delay-samples-huge",
        "name: d\ndelay_samples: 1000000000\n",
        None,
        f"delay_samples = 1000000000 is outside the allowed range [0, {MAX_DELAY_SAMPLES}]",
    ),
    (
        "delay-samples-one-beyond",
        f"name: d\ndelay_samples: {MAX_DELAY_SAMPLES + 1}\n",
        None,
        f"[0, {MAX_DELAY_SAMPLES}]",
    ),
    ("delay-samples-negative", "name: d\ndelay_samples: -1\n", None, "[0, 100000]"),
    (
        "tde-delay-in-samples",
        "name: d\nperiod: 1.0e-5\nduration: 1\ngains: {sm_sta: {preset: paper-simulation, "
        "L: 5.0}}\n",
        "sm_sta",
        "gains.sm_sta.L = 5 s is 5e+05 samples of period 1e-05 s: at most 100000 (L in (0, 1] s",
    ),
    (
        "tde-delay-in-seconds",
        "name: d\ngains: {sm_sta: {preset: paper-simulation, L: 1.0e9}}\n",
        "sm_sta",
        "L = 1e+09 is outside the allowed range (0, 10]",
    ),
    (
        "duration",
        "name: d\nduration: 1.0e300\n",
        None,
        "duration = 1e+300 is outside the allowed range (0, 10000]",
    ),
    (
        "metric-windows",
        "name: d\nmetrics: {windows: [" + ", ".join(["[0.0, 1.0]"] * 33) + "]}\n",
        None,
        "metrics.windows holds 33 windows: at most 32 (1 to 32 [start, end] pairs)",
    ),
    (
        "figures",
        "name: d\nfigures: [" + ", ".join(["{kind: tracking}"] * 65) + "]\n",
        None,
        "figures holds 65 figures: at most 64 (0 to 64)",
    ),
    (
        "samples-of-a-short-period",
        "name: d\nperiod: 1.0e-9\nduration: 100\n",
        None,
        "duration / period = 1e+11 samples is too many: at most 1e+07",
    ),
]


@pytest.mark.parametrize(
    "text, controller, fragment", [r[1:] for r in REFUSED], ids=[r[0] for r in REFUSED]
)
def test_validate_refuses_what_cannot_run(tmp_path, capsys, text, controller, fragment):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    argv = ["validate", str(path)] + (["--controller", controller] if controller else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert lines and all(fragment in line for line in lines), err
    assert "Traceback" not in err and "MemoryError" not in err


def test_the_bounds_themselves_are_allowed(tmp_path, capsys):
    """At the bound the run is valid (validate exits 0): the range is closed there."""
    path = tmp_path / "s.yaml"
    path.write_text(
        f"name: d\nduration: 0.2\ndelay_samples: {MAX_DELAY_SAMPLES}\n"
        "gains: {sm_sta: {preset: paper-simulation, L: 10.0}}\nperiod: 1.0e-4\n"
    )
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err


# (id, argv, fragment): sizes given on the command line.
OPTIONS = [
    (
        "duration-inf",
        ["simulate", "--scenario", "paper-simulation", "--controller", "sm_sta",
         "--duration", "inf"],
        "--duration: inf is not allowed: at most 10000 s (seconds in (0, 10000]",
    ),
    (
        "check-integrator-huge",
        ["simulate", "--scenario", "paper-simulation", "--controller", "sm_sta",
         "--check-integrator", "1e9"],
        "at most 10000 s",
    ),
]  # fmt: skip


@pytest.mark.parametrize("argv, fragment", [r[1:] for r in OPTIONS], ids=[r[0] for r in OPTIONS])
def test_an_option_size_says_its_range(capsys, argv, fragment):
    assert main(argv) == 2
    line = one_error_line(capsys)
    assert fragment in line, line


def test_a_margin_grid_is_bounded_as_a_campaigns(tmp_path, capsys):
    values = ", ".join(str(i) for i in range(1, 201))
    spec = tmp_path / "m.yaml"
    spec.write_text(
        "scenario: paper-simulation\ncontrollers: [sm_sta]\nrange: [0, 40]\n"
        f"grid: {{plant.payload_mass: [{values}], seed: [{values}]}}\n"
    )
    assert main(["margin", str(spec), "--out", str(tmp_path / "out")]) == 2
    line = one_error_line(capsys)
    assert "grid has more than 10000 points (combinations of its values)" in line, line
    assert not (tmp_path / "out").exists()


def test_the_parsed_texts_kept_are_bounded_in_number_and_size(monkeypatch):
    """parse_text keeps at most MAX_KEPT texts (the oldest dropped first) and none longer than
    MAX_KEPT_CHARS, so that a process reading many or large files does not grow for ever."""
    from drake_cable_arm import yaml_files

    monkeypatch.setattr(yaml_files, "_PARSED", {})
    texts = [f"a: {i}\n" for i in range(yaml_files.MAX_KEPT + 10)]
    for text in texts:
        assert yaml_files.parse_text(text, "x")[0] == {"a": int(text[3:])}
    assert list(yaml_files._PARSED) == texts[10:]
    big = "b: '" + "x" * yaml_files.MAX_KEPT_CHARS + "'\n"
    assert len(yaml_files.parse_text(big, "x")[0]["b"]) == yaml_files.MAX_KEPT_CHARS
    assert big not in yaml_files._PARSED
