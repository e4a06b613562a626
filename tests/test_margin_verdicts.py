"""What a margin counts as unstable (``fail_on`` over the runs' verdicts), how firm each boundary
is (``replicates``, ``confirm_duration``), which criterion decided it (margins.csv and the
figure's legend), a folder written before verdicts refused by name, and end to end: the 3-joint
arm with the experiment gains under 150 samples of delay and a 10 N m limit, which a margin
judging divergence only calls stable and the default margin calls growing."""

import csv

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from conftest import run_in_process
from drake_cable_arm.reporting.margin_figure import CRITERION_LABEL, build_margin_figure
from drake_cable_arm.studies.margin import margin_from_data
from drake_cable_arm.studies.margin.report import margin_rows
from drake_cable_arm.studies.margin.run import criterion, is_stable, sample_of, unstable_by
from drake_cable_arm.studies.margin.search import Search

BASE = {
    "scenario": "paper-simulation",
    "controllers": ["sm_sta"],
    "parameter": "delay_samples",
    "range": [0, 6],
}


def _spec(**over):
    return margin_from_data(dict(BASE, **over), "m.yaml")


def _row(verdicts="bounded", diverged=False, rmse=0.1, **extra):
    row = {
        "diverged": diverged,
        "failure": "closed_loop" if diverged else "",
        "diverged_at": 0.5 if diverged else float("nan"),
        "verdict": verdicts.split()[0],
        "verdicts": verdicts,
        "verdict_evidence": f"evidence of {verdicts}",
        "rmse_deg_w0_j1": rmse,
        "rmse_deg_w0_j2": rmse,
    }
    row.update(extra)
    return row


def test_the_default_fails_on_divergence_and_growth_only():
    m = _spec()
    assert m.fail_on == ("diverged", "growing")
    assert unstable_by(m, _row(diverged=True, verdicts="diverged")) == ["diverged"]
    assert unstable_by(m, _row("growing limit_cycle saturated")) == ["growing"]
    assert is_stable(m, _row("limit_cycle saturated")) and is_stable(m, _row())
    chosen = _spec(fail_on=["diverged", "limit_cycle", "saturated"])
    assert unstable_by(chosen, _row("growing limit_cycle saturated")) == [
        "limit_cycle",
        "saturated",
    ]
    assert criterion(chosen, _row("saturated")) == "saturated"
    assert is_stable(chosen, _row("growing"))


def test_an_rmse_ceiling_joins_the_default_and_is_listed_when_fail_on_is_given():
    m = _spec(rmse_ceiling_deg=2.0)
    assert m.fail_on == ("diverged", "growing", "rmse_ceiling")
    assert unstable_by(m, _row(rmse=2.5)) == ["rmse_ceiling"]
    assert unstable_by(m, _row("growing", rmse=2.5)) == ["growing", "rmse_ceiling"]
    only = _spec(rmse_ceiling_deg=2.0, fail_on=["diverged", "rmse_ceiling"])
    assert is_stable(only, _row("growing")) and not is_stable(only, _row(rmse=3.0))


@pytest.mark.parametrize(
    "over, message",
    [
        ({"fail_on": "growing"}, "fail_on = 'growing' must be a non-empty list of diverged, "),
        ({"fail_on": ["diverged", "wobbly"]}, "fail_on[1] = 'wobbly' is unknown: choose from "),
        ({"fail_on": ["diverged", "diverged"]}, "lists a criterion twice"),
        ({"fail_on": ["growing"]}, "fail_on = ['growing'] must list diverged"),
        ({"fail_on": ["diverged", "rmse_ceiling"]}, "but rmse_ceiling_deg is not set"),
        (
            {"fail_on": ["diverged"], "rmse_ceiling_deg": 3.0},
            "does not list rmse_ceiling but rmse_ceiling_deg = 3 is set",
        ),
        ({"replicates": -1}, "replicates = -1 is outside the allowed range [0, 100]"),
        ({"replicates": 2.5}, "replicates = 2.5 is outside the allowed range [0, 100]"),
        ({"confirm_duration": 10.0}, "confirm_duration = 10.0 is outside the allowed range (15"),
        ({"confirm_duration": "long"}, "confirm_duration = 'long' is outside the allowed"),
        (
            {"parameter": "seed", "range": [0, 3], "replicates": 2},
            "they vary the seed, which is the parameter",
        ),
    ],
)
def test_a_bad_criterion_or_confirmation_is_one_line_naming_its_key(over, message):
    with pytest.raises(ValueError) as info:
        _spec(**over)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_confirmation_trials_set_seeds_and_the_duration_and_only_they_change_the_hash():
    plain = _spec()
    judged = _spec(fail_on=["diverged", "limit_cycle"], rmse_ceiling_deg=None)
    assert judged.hash() == plain.hash()  # re-judging a folder re-uses its runs
    m = _spec(replicates=2, confirm_duration=30.0)
    assert m.hash() != plain.hash() and m.trials == 4
    assert [m.task({}, "sm_sta", 3, k)[0] for k in range(4)] == [
        {"delay_samples": 3},
        {"delay_samples": 3, "seed": 1},
        {"delay_samples": 3, "seed": 2},
        {"delay_samples": 3, "duration": 30.0},
    ]
    assert sample_of(m, 0, 3, 0) == 3 and sample_of(m, 0, 3, 2) == 2 * 7 + 3


def test_margins_say_which_criterion_decided_and_whether_the_boundary_held():
    """A boundary between 2 (limit_cycle: stable by default) and 3 (growing); the seeds
    replicate it, but 30 s at 2 grows: the stable side did not hold."""
    m = _spec(replicates=2, confirm_duration=30.0)
    search = Search((0, "sm_sta"), m.top, stable=2, unstable=3, outcome="boundary")
    verdicts = {2: ["limit_cycle", "limit_cycle", "bounded", "growing"], 3: ["growing"] * 4}
    rows = {
        (sample_of(m, 0, p, k), "sm_sta"): _row(v)
        for p, trials in verdicts.items()
        for k, v in enumerate(trials)
    }
    (row,) = margin_rows(m, [search], rows)
    assert (row["stable_up_to"], row["unstable_from"]) == (2, 3)
    assert (row["cause"], row["criterion"]) == ("growing", "growing")
    assert (row["verdict_stable"], row["verdict_unstable"]) == ("limit_cycle", "growing")
    assert row["evidence"] == "evidence of growing"
    assert (row["seeds_held"], row["confirm_held"]) == ("4/4", "no")
    assert row["note"] == "did not hold: at 2 a run over 30 s is growing, not stable"


def test_the_figure_draws_each_criterion_differently_and_names_it_in_the_legend():
    margins = [
        dict(controller="sm_sta", title="SM", stable_up_to=3, unstable_from=4, criterion="growing"),
        dict(
            controller="cnftsm_sta",
            title="CNFTSM",
            stable_up_to=1,
            unstable_from=2,
            criterion="rmse_ceiling",
        ),
        dict(
            controller="nftsm_fast", title="NFTSM", stable_up_to=6, unstable_from="", criterion=""
        ),
    ]
    fig = build_margin_figure(margins, "delay_samples", (0, 6), [])
    try:
        (ax,) = fig.axes
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert texts == [
            "stable (the controller's colour)",
            CRITERION_LABEL["growing"],
            CRITERION_LABEL["rmse_ceiling"],
        ]
        assert texts[1:] == ["unstable: growing error", "unstable: RMSE above the ceiling"]
        bars = {(round(p.get_x()), round(p.get_width())): p for p in ax.patches}
        growing, ceiling = bars[(4, 2)], bars[(2, 4)]  # the unstable sides [4, 6], [2, 6]
        assert growing.get_hatch() != ceiling.get_hatch()
        assert growing.get_facecolor() != ceiling.get_facecolor()
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


SPEC_150 = """\
scenario: {scenario}
controllers: [cnftsm_sta]
parameter: delay_samples
range: [149, 150]
grid: {{plant.tau_max: [[10.0]]}}  # a grid point: the base arm's integrator check is known
"""


# One worker, the figure at the lowest dpi (what is read is the CSV and the summary).
FAST = ["--workers", "1", "--dpi", 50]


@pytest.mark.slow
def test_the_default_margin_no_longer_calls_150_samples_under_10_nm_stable(tmp_path):
    """10 s runs (the scenario's): the elbow's error envelope grows x3.5 over the last two
    thirds (54 to 142 deg), bounded below 2 pi rad. Judged on divergence alone (the old
    margin), both ends are stable; by default, growing. The re-judged folder re-uses both
    runs; a folder whose part has no verdict is refused by name."""
    from pathlib import Path

    scenario = Path(__file__).resolve().parents[1] / "examples/three-joint-experiment-gains.yaml"
    path = tmp_path / "m.yaml"
    path.write_text(SPEC_150.format(scenario=scenario))
    out = tmp_path / "out"
    done = run_in_process("margin", path, "--out", out, *FAST, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(out / "margins.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["stable_up_to"], row["unstable_from"], row["criterion"]) == ("", "149", "growing")
    assert row["verdict_unstable"] == "growing" and row["fails_at_s"] == ""
    assert row["note"] == "no boundary in [149, 150]: unstable at both ends"
    assert "joint 3 error envelope x" in row["evidence"]
    summary = (out / "summary.md").read_text()
    assert "(`fail_on`: diverged, growing)" in summary
    path.write_text(SPEC_150.format(scenario=scenario) + "fail_on: [diverged]\n")
    again = run_in_process("margin", path, "--out", out, *FAST, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "2 runs (2 reused)" in again.stdout
    with open(out / "margins.csv") as f:
        (old,) = list(csv.DictReader(f))
    assert (old["stable_up_to"], old["unstable_from"]) == ("150", "")
    assert old["note"] == "no boundary in [149, 150]: stable at both ends"
    assert old["verdict_stable"] == "growing"  # what divergence alone does not see
    (part,) = (out / "runs.parquet").glob("part-*.parquet")
    table = pq.read_table(part)
    keep = [n for n in table.schema.names if n not in ("verdict", "verdicts")]
    pq.write_table(
        pa.Table.from_pylist(table.select(keep).to_pylist()).replace_schema_metadata(
            table.schema.metadata
        ),
        part,
    )
    refused = run_in_process("margin", path, "--out", out, *FAST, cwd=tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        f"drake-cable-arm: error: --out {str(out)!r}: runs.parquet/{part.name} lacks the "
        "columns verdict, verdicts (written before runs had verdicts): remove it and run "
        "again to redo its records"
    ]


@pytest.mark.slow
def test_each_decisive_point_is_replicated_over_seeds_and_confirmed_longer(tmp_path):
    """sm_sta with the simulation gains and sensor noise (the seed draws it), 0.5 s runs:
    stable with one sample of delay, diverged with two; each side again with seeds 1 and 2
    and over 1 s, every one holding. The trial runs are stored with their own seed and
    duration, and a re-run re-uses all of them."""
    from drake_cable_arm.studies.margin import run_margin

    m = margin_from_data(
        dict(
            BASE,
            set={"duration": 0.5, "sensor.noise_std_deg": [0.01]},
            range=[0, 2],  # runs 0, 2, 1: one diverged run to diagnose before the trials
            replicates=2,
            confirm_duration=1.0,
        ),
        str(tmp_path / "m.yaml"),
    )
    lines = []
    # No figure (the margin figure is tests/test_margin.py's end-to-end run's).
    (row,), runs = run_margin(
        m, str(tmp_path / "out"), figures=False, workers=1, log=lambda *a, **k: None
    )
    assert (row["stable_up_to"], row["unstable_from"], row["criterion"]) == (1, 2, "diverged")
    assert (row["verdict_stable"], row["verdict_unstable"]) == ("bounded", "diverged")
    assert (row["seeds_held"], row["confirm_held"], row["note"]) == ("4/4", "yes", "")
    trials = {(r["value"], r["trial"]): r for r in runs if r["trial"] > 0}
    assert sorted(trials) == [(v, k) for v in (1, 2) for k in (1, 2, 3)]
    stable = [trials[(1, k)] for k in (1, 2, 3)]
    assert all(r["verdict"] == "bounded" for r in stable)
    assert len({r["rmse_deg_w0_j1"] for r in stable}) == 3  # other noise, other runs
    assert all(trials[(2, k)]["failure"] == "closed_loop" for k in (1, 2, 3))
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "was run again with seed 1; with seed 2; over 1 s" in summary
    _, again = run_margin(
        m, str(tmp_path / "out"), figures=False, workers=1, log=lambda *a, **k: lines.append(a)
    )
    assert len(again) == len(runs) == 3 + 6
    assert any("9 runs (9 reused)" in str(a) for a in lines)


@pytest.mark.parametrize(
    "over, repeat",
    [
        ({"replicates": 2}, True),  # the simulation study draws no noise: the same run again
        ({"replicates": 0}, False),
        ({"replicates": 2, "set": {"sensor.noise_std_deg": [0.01]}}, False),
        ({"replicates": 2, "grid": {"sensor.noise_std_deg": [[0.0], [0.01]]}}, False),
    ],
)
def test_replicates_that_cannot_differ_are_named(over, repeat):
    from drake_cable_arm.studies.margin.run import replicates_repeat

    assert replicates_repeat(_spec(**over)) is repeat


def test_replicates_of_a_search_over_the_noise_itself_can_differ(tmp_path):
    from drake_cable_arm.studies.margin.run import replicates_repeat

    scenario = tmp_path / "quiet.yaml"
    scenario.write_text("base: paper-simulation\nsensor:\n  noise_std_deg: [0.0]\n")
    quiet = dict(BASE, scenario=str(scenario), replicates=2)
    over_noise = dict(quiet, parameter="sensor.noise_std_deg[0]", range=[0.0, 0.1])
    assert replicates_repeat(margin_from_data(over_noise, "m.yaml")) is False
    assert replicates_repeat(margin_from_data(quiet, "m.yaml")) is True  # sigma 0: no noise
