"""Stability margins: the bisection against a known boundary (exact for integers, the same path
whatever the workers), the single-boundary check at the range's ends, the SPEC's strict
loading, and ``drake-cable-arm margin`` end to end on the simulation study's delay boundary
(stable with one sample, unstable with two), resumed from its folder."""

import csv
import itertools

import pyarrow.parquet as pq
import pytest

from conftest import run_in_process, run_subprocess
from drake_cable_arm.studies.margin import load_margin, margin_from_data
from drake_cable_arm.studies.margin.run import failure_cause, is_stable
from drake_cable_arm.studies.margin.search import Search, depth_for, midpoint, run_searches


def _oracle(boundary, stable_below=True, calls=None):
    """Stable at positions below ``boundary`` (or at and above it, reversed)."""

    def evaluate(asks):
        if calls is not None:
            calls.append(len(asks))
        return [(p < boundary) == stable_below for _, p in asks]

    return evaluate


@pytest.mark.parametrize("top", [1, 2, 6, 13, 64])
def test_bisection_finds_every_integer_boundary_exactly_whatever_the_workers(top):
    for boundary, workers in itertools.product(range(1, top + 1), (1, 2, 3, 8)):
        (s,) = run_searches([Search("x", top)], _oracle(boundary), workers)
        assert (s.outcome, s.stable, s.unstable) == ("boundary", boundary - 1, boundary)
        # The positions rested on (the bracket's walk) are those of plain bisection.
        (plain,) = run_searches([Search("x", top)], _oracle(boundary), 1)
        walked = {p for p in plain.results}
        assert walked <= set(s.results)
        assert all(s.results[p] == plain.results[p] for p in walked)


def test_a_reversed_boundary_and_no_boundary_are_said_so():
    (s,) = run_searches([Search("r", 10)], _oracle(4, stable_below=False), 2)
    assert (s.outcome, s.stable, s.unstable) == ("boundary", 4, 3)
    (s,) = run_searches([Search("s", 10)], _oracle(11), 2)
    assert (s.outcome, s.stable, s.unstable) == ("stable", 10, None)
    (s,) = run_searches([Search("u", 10)], _oracle(0), 2)
    assert (s.outcome, s.stable, s.unstable) == ("unstable", None, 0)
    assert set(s.results) == {0, 10}  # the ends only


def test_bisection_costs_log2_rounds_and_speculation_spends_idle_workers():
    calls = []
    run_searches([Search("x", 64)], _oracle(37, calls=calls), 1)
    assert calls == [2] + [1] * 6  # the two ends, then log2(64) midpoints
    calls.clear()
    run_searches([Search("x", 64)], _oracle(37, calls=calls), 3)
    assert calls[0] == 2 and len(calls) == 1 + 3 and calls[1] == 3  # two levels per round
    assert depth_for(8, 3) == 1 and depth_for(7, 1) == 3 and depth_for(1, 0) == 1
    assert midpoint(0, 6) == 3 and midpoint(6, 0) == 3 and midpoint(7, 4) == 6


def _spec(**over):
    raw = {
        "scenario": "paper-simulation",
        "controllers": ["sm_sta"],
        "parameter": "delay_samples",
        "range": [0, 6],
    }
    raw.update(over)
    return margin_from_data(raw, "/tmp/m.yaml")


def test_a_float_parameter_is_bisected_to_its_tolerance():
    m = _spec(parameter="plant.payload_mass", range=[0.0, 2.0], tolerance=0.01)
    assert not m.integer and 2.0 / 2**m.levels <= 0.01 < 2.0 / 2 ** (m.levels - 1)
    assert (m.value(0), m.value(m.top)) == (0.0, 2.0)
    (s,) = run_searches([Search("x", m.top)], lambda asks: [m.value(p) < 1.2345 for _, p in asks])
    assert m.value(s.stable) < 1.2345 <= m.value(s.unstable)
    assert m.value(s.unstable) - m.value(s.stable) <= 0.01


def test_failure_is_divergence_or_an_rmse_ceiling():
    m = _spec(rmse_ceiling_deg=2.0)
    ok = {"diverged": False, "failure": "", "rmse_deg_w0_j1": 1.0, "rmse_deg_w0_j2": 1.9}
    high = dict(ok, rmse_deg_w0_j2=2.5)
    failed = dict(ok, diverged=True, failure="closed_loop")
    assert is_stable(m, ok) and not is_stable(m, high) and not is_stable(m, failed)
    assert (failure_cause(m, high), failure_cause(m, failed)) == ("rmse_ceiling", "closed_loop")
    assert is_stable(_spec(), high)  # no ceiling: only a failure counts


@pytest.mark.parametrize(
    "over, words",
    [
        ({"colour": 1}, "colour is not a margin key"),
        ({"range": [0, "6"]}, "range = [0, '6'] must be [low, high], two numbers"),
        ({"range": [3, 3]}, "must have low < high"),
        ({"range": [0, 2.5]}, "range[1] = 2.5 must be a whole number"),
        ({"range": [-1, 3]}, "range[0] = -1: delay_samples = -1 is outside"),
        ({"tolerance": 0.1}, "delay_samples is a whole number, searched exactly"),
        ({"parameter": "plant.payload_mass", "range": [0.0, 1.0], "tolerance": 2.0}, "below"),
        ({"parameter": "plant.motor.Ks"}, "a margin needs a number field"),
        ({"parameter": "plant.mass"}, "parameter.plant.mass: plant.mass is not a scenario field"),
        ({"parameter": "gains.cnftsm_sta.Mbar[0]"}, "list only that controller"),
        ({"grid": {"gains_scale.k9": [1.0]}}, "k9 is not a per-joint gain of sm_sta"),
        ({"grid": {"gains_scale.Mbar": [0.0]}}, "grid.gains_scale.Mbar[0] = 0.0 must be"),
        ({"grid": {"gains": ["nope"]}}, "nope"),
        ({"controllers": ["sm_sta", "sm_sta"]}, "lists a controller twice"),
        ({"rmse_ceiling_deg": -1}, "rmse_ceiling_deg = -1 must be a number > 0"),
    ],
)
def test_a_bad_spec_is_one_value_error_naming_its_key(over, words):
    with pytest.raises(ValueError) as info:
        _spec(**over)
    assert words in str(info.value)
    assert "\n" not in str(info.value)


def test_the_builtin_study_loads():
    m = load_margin("delay-margin")
    assert m.parameter == "delay_samples" and m.integer and (m.low, m.high) == (0, 40)
    assert len(m.grid_points) == 6 and m.controllers == ["cnftsm_sta", "sm_sta", "nftsm_fast"]
    values, gains = m.task({"gains": "paper-experiment", "gains_scale.Mbar": 2.0}, "sm_sta", 3)
    assert values == {"gains": "paper-experiment", "delay_samples": 3}
    assert gains["Mbar"] == pytest.approx([0.022, 0.024])  # 2 x the experiment gains' Mbar


def test_the_cli_refuses_a_bad_spec_on_one_line(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("parameter: delay_samples\nrange: [0, six]\n")
    done = run_in_process("margin", path, "--out", tmp_path / "out", cwd=tmp_path)
    assert done.returncode == 2
    prefix = f"drake-cable-arm: error: margin file '{path}': line 2, column 1: range = [0, 'six']"
    assert done.stderr.startswith(prefix)  # the file, the field's line and column, the field
    assert done.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.slow
def test_margin_finds_the_simulation_studys_delay_boundary_and_resumes(tmp_path):
    """sm_sta with the paper's simulation gains: stable with one sample of loop delay,
    unstable with two (the closed loop's, verified); 3 runs (0, 2, 1: the ends, then a midpoint;
    each diverged run is diagnosed by a tight re-simulation, the costly part); a re-run into
    the same folder re-uses all of them."""
    path = tmp_path / "m.yaml"
    path.write_text(
        "scenario: paper-simulation\nset: {duration: 1.5}\ncontrollers: [sm_sta]\n"
        "parameter: delay_samples\nrange: [0, 2]\n"
    )
    out = tmp_path / "out"
    low = ["--dpi", 50]  # the figure is read for its name and caption
    done = run_subprocess("margin", path, "--out", out, "--workers", "2", *low, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(out / "margins.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert row["controller"] == "sm_sta" and row["parameter"] == "delay_samples"
    assert row["title"] == "Controller 2 (TDE + SM + STA)"  # the CSV keeps the key, titled
    assert (row["stable_up_to"], row["unstable_from"], row["cause"]) == ("1", "2", "closed_loop")
    assert float(row["fails_at_s"]) == pytest.approx(0.69, abs=0.01)
    runs = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["value"] for r in runs) == [0, 1, 2]
    assert {r["value"]: r["failure"] for r in runs} == {0: "", 1: "", 2: "closed_loop"}
    summary = (out / "summary.md").read_text()
    assert summary.count("| Controller 2 (TDE + SM + STA) | delay_samples | 1 | 2 |") == 1
    assert (out / "figures" / "margins.png").stat().st_size > 1000
    page = (out / "index.html").read_text()  # the study page: summary, figure, files
    assert '<img src="figures/margins.png"' in page and 'href="margins.csv"' in page
    assert "<figcaption>" in page and "| Controller 2" not in page
    assert "<td>Controller 2 (TDE + SM + STA)</td>" in page
    again = run_in_process("margin", path, "--out", out, "--workers", "1", *low, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "3 runs (3 reused)" in again.stdout
    with open(out / "margins.csv") as f:
        assert list(csv.DictReader(f)) == [row]
