"""The shared pieces of every study's report (``reporting.summary``): the Markdown document, its
failed-runs block, the paired table for a reader, the power note, the files written as a
unit, and a figure saved with its legend whole (``figure_style.save(tight=True)``)."""

import os

import pytest

from drake_cable_arm.reporting.summary import (
    Summary,
    described,
    paired_rows,
    pipe_table,
    power_note,
    write_outputs,
)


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
