"""The shared pieces of every study's report (``reporting.summary``): the Markdown document, its
failed-runs block, the paired table for a reader, the power note, the files written as a
unit, and a figure saved with its legend whole (``figure_style.save(tight=True)``)."""

import math
import os

import pytest

from drake_cable_arm.reporting.summary import (
    Summary,
    by_arm,
    described,
    median_cell,
    paired_rows,
    pipe_table,
    power_note,
    summary_table,
    write_compared,
    write_outputs,
)
from drake_cable_arm.reporting.tables import paper_number, rows_to_markdown


def test_a_document_in_order_with_its_tables_escaped():
    doc = Summary("Margin m", "What it is.")
    doc.para("a", "", "b").section("Part", "Text of it.")
    doc.table([{"controller": "x", "title": "TDE | PD", "joint": 1}])
    doc.grid(["arm", "value"], [["TDE | PD", 1.5]]).bullets([]).bullets(["one"], "Items:")
    assert doc.text() == (
        "# Margin m\n\nWhat it is.\n\nab\n\n## Part\n\nText of it.\n\n"
        "| controller | joint |\n|---|---|\n| TDE \\| PD | 1 |\n\n"
        "| arm | value |\n|---|---|\n| TDE \\| PD | 1.5 |\n\n"
        "Items:\n- one\n"
    )
    assert Summary().para("").lines == []  # a block of another document: no title
    assert pipe_table(["a"], []) == ["| a |", "|---|"]


def test_failed_runs_by_cause_count_each_and_quote_the_first():
    rows = [
        {"sample": 0, "failure": ""},
        {"sample": 1, "failure": "integrator", "failure_error": "step too small"},
        {"sample": 2, "failure": "closed_loop", "failure_error": "|e| > 90 deg"},
        {"sample": 3, "failure": "closed_loop", "failure_error": "later"},
    ]
    text = Summary("T").failures(rows, lambda r: f"sample {r['sample']}").text()
    assert "## Failed runs by verified cause\n\n" in text
    assert "- closed_loop: 2 runs; e.g. sample 2: |e| > 90 deg\n" in text
    assert "- integrator: 1 run; e.g. sample 1: step too small\n" in text
    assert "later" not in text
    assert "Failed" not in Summary("T").failures(rows[:1], str).text()


def test_paired_rows_name_both_sides_and_the_lower_one():
    base = dict(n=8, median_diff=-0.1, ci_low=-0.2, ci_high=-0.05, p_value=0.004, p_holm=0.008)
    paired = [
        dict(base, metric="m", a="x", b="y", verdict="x"),
        dict(base, metric="m", a="y", b="x", verdict="none"),
    ]
    names = {"x": "Ex", "y": "Why"}
    first, second = paired_rows(paired, names, lower="**{}** lower")
    assert first["a - b"] == "Ex - Why" and first["verdict"] == "**Ex** lower"
    assert first["n"] == 8 and first["p"] == "0.004" and first["p Holm"] == "0.008"
    assert first["median a - b"] == "-0.1 [-0.2, -0.05]"
    assert second["a - b"] == "Why - Ex" and second["verdict"] == "no significant difference"


@pytest.mark.parametrize("n, rows, shown", [(4, 3, True), (10, 3, False), (5, 1, True)])
def test_the_power_note_only_where_no_verdict_is_possible(n, rows, shown):
    # The smallest two-sided exact signed-rank p of n pairs is 2 / 2^n; Holm over `rows`
    # rows multiplies it by `rows`: 4 pairs give 0.125, 5 give 0.0625, 10 give 0.00195.
    note = power_note([{"n": n}] * rows)
    assert bool(note) is shown
    if shown:
        assert f"with n = {n} pairs" in note[0] and f"{2 / 2**n:.2g}" in note[0]


def test_described_counts_the_diverged_and_summarises_the_rest():
    runs = [{"diverged": False, "m": v} for v in (3.0, 1.0, 2.0)] + [
        {"diverged": True, "m": float("nan")}
    ]
    (stat,) = described(runs, ["m"], 7, "a").values()
    assert (stat["n"], stat["diverged"], stat["median"], stat["worst"]) == (3, 1, 2.0, 3.0)
    assert stat["median_ci_low"] <= 2.0 <= stat["median_ci_high"]


def test_a_summary_table_per_point_and_arm_in_order_with_its_columns():
    rows = [
        {"controller": c, "g": g, "diverged": False, "m": v}
        for g, c, v in [(2, "b", 4.0), (1, "a", 1.0), (1, "a", 3.0), (1, "b", 5.0), (2, "a", 7.0)]
    ]
    table = summary_table(
        rows, ["m"], 7, ["a", "b"], ["g"], columns=lambda runs: ({"runs": len(runs)}, {"x": 0})
    )
    assert [(e["g"], e["controller"], e["runs"], e["median"]) for e in table] == [
        (1, "a", 2, 2.0),
        (1, "b", 1, 5.0),
        (2, "a", 1, 7.0),
        (2, "b", 1, 4.0),
    ]
    assert list(table[0])[:4] == ["g", "controller", "metric", "runs"] and list(table[0])[-1] == "x"
    # seeded as ``described`` of the same runs, the point and the arm
    assert table[0]["median_ci_low"] == described(rows[1:3], ["m"], 7, 1, "a")["m"]["median_ci_low"]

    def ran(runs):  # an arm without runs: left out where ``columns`` says None
        return ({}, {}) if runs else (None, None)

    assert len(summary_table(rows, ["m"], 7, ["a", "c"], ["g"], columns=ran)) == 2
    # ... else described as one without runs
    (empty,) = summary_table([], ["m"], 7, ["c"], column="arm")
    assert (empty["arm"], empty["n"], empty["diverged"]) == ("c", 0, 0)
    assert by_arm(table, ["g"])[(2,)]["b"]["m"]["median"] == 4.0
    assert median_cell({"median": 1.21, "median_ci_low": 1.18, "median_ci_high": 1.25}) == (
        "1.21 [1.18, 1.25]"
    )


def test_the_paper_numbers_of_tables_2_and_3():
    # Table 2 of the paper: RMSE and max error (deg) per joint; Table 3: the proposed
    # controller's change with the payload (%).
    assert paper_number("table2", "rmse", "sm_sta", 1) == 0.33
    assert paper_number("table2", "max", "cnftsm_sta", 2) == 0.80
    assert paper_number("table3", "rmse", "cnftsm_sta", 1) == -8.0
    assert paper_number("table3", "max", "cnftsm_sta", 2) == 6.3
    for missing in [("table3", "rmse", "sm_sta", 1), ("table2", "rmse", "sm_sta", 3),
                    ("simulation", "rmse", "sm_sta", 1), ("table2", "rmse", "pd", 1)]:  # fmt: skip
        assert math.isnan(paper_number(*missing))


def test_a_markdown_table_formats_floats_and_shows_titles():
    rows = [{"controller": "x", "title": "T | x", "v": 1.23456, "c": math.inf, "w": math.nan}]
    assert rows_to_markdown(rows) == (
        "| controller | v | c | w |\n|---|---|---|---|\n| T \\| x | 1.235 | never | n/a |"
    )


def test_a_comparison_is_written_as_one_unit(tmp_path):
    paths = write_compared(tmp_path, [{"a": 1.5}], [{"b": "x"}], "comparison.md", "# C\n")
    assert [os.path.basename(p) for p in paths] == ["summary.csv", "paired.csv", "comparison.md"]
    assert (tmp_path / "summary.csv").read_bytes() == b"a\r\n1.5\r\n"
    assert (tmp_path / "paired.csv").read_bytes() == b"b\r\nx\r\n"


def test_the_files_are_written_together_or_not_at_all(tmp_path):
    paths = write_outputs(tmp_path, [("a.csv", "x,y\n"), ("summary.md", "# S\n")])
    assert paths == [str(tmp_path / "a.csv"), str(tmp_path / "summary.md")]
    assert (tmp_path / "a.csv").read_text() == "x,y\n"
    with pytest.raises(TypeError):  # the second file cannot be written: nothing is replaced
        write_outputs(tmp_path, [("a.csv", "new\n"), ("summary.md", 5)])
    assert (tmp_path / "a.csv").read_text() == "x,y\n"
    assert (tmp_path / "summary.md").read_text() == "# S\n"
    assert sorted(os.listdir(tmp_path)) == ["a.csv", "summary.md"]  # no temporary left


def test_a_tight_figure_keeps_a_legend_outside_its_axes(tmp_path):
    from PIL import Image

    from drake_cable_arm.reporting.figure_style import plt, save

    widths = {}
    for tight in (False, True):
        fig, ax = plt.subplots(figsize=(4, 2))
        ax.plot([0, 1], [0, 1], label="a rather long legend entry outside the axes")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
        path = save(fig, str(tmp_path / f"f{tight}.png"), "png", 50, tight=tight)
        with Image.open(path) as image:
            widths[tight] = image.size[0]
    assert widths[False] == 4 * 50  # the figure's own box
    assert widths[True] > 4 * 50  # widened to hold the legend
