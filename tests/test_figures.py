"""Figures: formats and resolution, one stable distinct colour per controller (plug-ins too),
legends outside the data, the detail column where curves overlap, s and H_hat figures, and
titles that claim a paper figure only for a paper scenario and say when a window was cut.

These tests guard against a plug-in drawn in a built-in's colour or in a colour that changes
from run to run, a legend over the curves, a figure that claims "cf. paper Fig. N" for a
scenario of our own, a shortened run's cut window titled as if it were the full one, a figure
written in the wrong format or resolution, and an H_hat figure drawn from nothing.
"""

import dataclasses
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from drake_cable_arm.controllers import CONTROLLERS
from drake_cable_arm.reporting.figure_style import PLUGIN_PALETTE, controller_styles
from drake_cable_arm.reporting.figures import draw_figure, figure_title, scenario_figures
from drake_cable_arm.reporting.tune_figures import DPI as TUNE_DPI
from drake_cable_arm.scenario import load_scenario


def _figure_paths(scenario, runs, out_dir, **options):
    """The paths of ``scenario_figures``' figures."""
    return [e["path"] for e in scenario_figures(scenario, runs, out_dir, **options)]


def _logs(duration=2.0, h=0.01, n=2, offset=0.0):
    t = np.arange(int(round(duration / h)) + 1) * h
    q_ref = np.column_stack([0.3 * np.sin((i + 1) * t) for i in range(n)])
    e = np.radians(0.2 + offset) * np.exp(-t)[:, None] * np.ones(n)
    tau = np.column_stack([np.cos(t + offset)] * n)
    return {
        "t": t,
        "q_ref": q_ref,
        "q": q_ref - e,
        "tau_m": tau,
        "s": e,
        "theta": q_ref,
        "H_hat": 0.9 * tau,
        "H_true": 0.9 * tau + 0.01 * np.sin(50 * t)[:, None],
    }


def _runs(names=tuple(CONTROLLERS), **kwargs):
    return {c: _logs(offset=0.05 * i, **kwargs) for i, c in enumerate(names)}


def test_builtin_colours_are_their_specs_and_plugins_get_other_stable_ones():
    names = list(CONTROLLERS) + ["tde_pd", "my_pkg.laws:BOUNDARY"]
    styles = controller_styles(names)
    builtin = {CONTROLLERS[c].color for c in CONTROLLERS}
    for c in CONTROLLERS:
        assert styles[c] == (CONTROLLERS[c].title, CONTROLLERS[c].color, styles[c][2])
    plugin_colours = [styles[c][1] for c in names[3:]]
    assert all(col in PLUGIN_PALETTE and col not in builtin for col in plugin_colours)
    assert len(set(plugin_colours)) == 2  # distinct within a figure
    assert len({styles[c][1] for c in names}) == len(names)
    # Stable: the same name gets the same colour whatever else is in the figure.
    assert controller_styles(["tde_pd"])["tde_pd"][1] == styles["tde_pd"][1]
    assert len({styles[c][2] for c in CONTROLLERS}) == 3  # distinct dashes too


def test_a_plugin_without_colour_never_takes_a_registered_colour():
    spec = dataclasses.replace(CONTROLLERS["sm_sta"], title="TDE + PD", color=None)
    registry = dict(CONTROLLERS, tde_pd=spec)
    label, color, _ = controller_styles(["tde_pd"], registry)["tde_pd"]
    assert label == "TDE + PD" and color not in {s.color for s in CONTROLLERS.values()}


def test_a_plugin_spec_given_to_the_figure_names_and_colours_its_curves():
    spec = dataclasses.replace(CONTROLLERS["sm_sta"], title="TDE + PD", color="#123456")
    runs = _runs(("cnftsm_sta", "tde_pd"))
    fig = draw_figure("errors", runs, title="t", specs={"tde_pd": spec})
    try:
        lines = {line.get_label(): line.get_color() for line in fig.axes[0].get_lines()}
        assert lines == {
            CONTROLLERS["cnftsm_sta"].title: CONTROLLERS["cnftsm_sta"].color,
            "TDE + PD": "#123456",
        }
    finally:
        plt.close(fig)


@pytest.mark.parametrize(
    "kind", ["tracking", "inputs", "tde_estimate", "tde_error", "sliding", "errors"]
)
def test_legend_lies_outside_every_panel(kind):
    fig = draw_figure(kind, _runs(), title="t")
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        (legend,) = fig.legends
        box = legend.get_window_extent(renderer)
        axes = fig.axes
        assert all(not box.overlaps(ax.get_window_extent(renderer)) for ax in axes)
        assert {t.get_text() for t in legend.get_texts()} >= {
            CONTROLLERS[c].title for c in CONTROLLERS
        }
        # A detail column (2 x joints panels) where curves overlap; none for the errors; a
        # row per joint and controller (3 x 2, each with its detail) for inputs and s.
        expected = {"errors": 2, "inputs": 12, "sliding": 12}.get(kind, 4)
        assert len(axes) == expected
    finally:
        plt.close(fig)


@pytest.mark.parametrize("kind, signal", [("inputs", "tau_m"), ("tde_estimate", "H_hat")])
def test_detail_column_shows_where_the_curves_differ_most(kind, signal):
    runs = _runs()
    for logs in runs.values():
        logs[signal] = logs[signal].copy()
    runs["sm_sta"][signal][120:124, :] += 1.0  # they differ at t = 1.2 s only
    fig = draw_figure(kind, runs, title="t")
    try:
        details = fig.axes[1::2]  # each row: its full run, then its detail
        assert len(details) == (6 if kind == "inputs" else 2)
        windows = {ax.get_xlim() for ax in details}
        assert len(windows) == 1  # one rule, one window for every joint and row
        ((lo, hi),) = windows
        assert lo < 1.2 < hi and hi - lo < 0.6
    finally:
        plt.close(fig)


def test_inputs_give_every_controller_its_own_row_on_one_scale_per_joint():
    fig = draw_figure("inputs", _runs(), title="t")
    try:
        main = fig.axes[0::2]
        colours = [[line.get_color() for line in ax.get_lines()] for ax in main]
        assert all(len(c) == 1 for c in colours)  # one controller per row: none covered
        expected = [CONTROLLERS[c].color for c in CONTROLLERS] * 2
        assert [c[0] for c in colours] == expected
        assert len({ax.get_ylim() for ax in main[:3]}) == 1  # joint 1's rows share a scale
        assert all("(N m)" in ax.get_ylabel() for ax in main)
    finally:
        plt.close(fig)


def test_every_axis_names_its_unit():
    for kind in ("tracking", "errors", "inputs", "sliding", "tde_estimate", "tde_error"):
        fig = draw_figure(kind, _runs(), title="t")
        try:
            labels = [ax.get_ylabel() for ax in fig.axes[0::2] if ax.get_ylabel()]
            assert labels and all(
                any(u in lab for u in ("(deg)", "(N m)", "(rad/s)", "(rad)")) for lab in labels
            ), (kind, labels)
            assert "time $t$ (s)" in [ax.get_xlabel() for ax in fig.axes]
        finally:
            plt.close(fig)


def test_figures_have_captions_and_are_redrawn_only_when_their_data_change(tmp_path):
    import json

    scenario = load_scenario("paper-simulation")
    # Four of its nine figures (drawing is what costs): two of tau_m's neighbours, tau_m's
    # own and the TDE error's.
    kinds = ("errors", "inputs", "errors_steady", "tde_error")
    scenario.figures = [f for f in scenario.figures if f.kind in kinds]
    runs = _runs()
    out = tmp_path / "figures"
    paths = _figure_paths(scenario, runs, str(out), dpi=60)
    record = json.loads((out / "sim_captions.json").read_text())["figures"]
    assert [e["file"] for e in record] == [os.path.basename(p) for p in paths]
    assert len(paths) == 4 and all(len(e["caption"]) > 60 for e in record)
    tde = next(e for e in record if e["kind"] == "tde_error")
    assert "H_true = tau_applied - Mbar qdd" in tde["caption"]
    stamps = {p: os.stat(p).st_mtime_ns for p in paths}
    _figure_paths(scenario, runs, str(out), dpi=60)
    assert {p: os.stat(p).st_mtime_ns for p in paths} == stamps  # nothing redrawn
    runs["sm_sta"]["tau_m"] = runs["sm_sta"]["tau_m"] + 0.5
    _figure_paths(scenario, runs, str(out), dpi=60)
    changed = sorted(os.path.basename(p) for p in paths if os.stat(p).st_mtime_ns != stamps[p])
    assert changed == ["sim_fig3_inputs.png"]  # only the figure that shows tau_m


def test_no_h_hat_logged_means_no_figure(tmp_path):
    runs = _runs()
    for logs in runs.values():
        del logs["H_hat"]
    scenario = load_scenario("three-joint-demo")
    scenario.figures = [f for f in scenario.figures if f.kind in ("tde_estimate", "errors")]
    paths = _figure_paths(scenario, runs, str(tmp_path))
    assert [os.path.basename(p) for p in paths] == ["three_errors.png"]


def test_titles_claim_a_paper_figure_only_for_a_paper_scenario():
    paper = load_scenario("paper-simulation")
    assert figure_title(paper, "errors", 2, 15.0) == (
        "paper-simulation: tracking errors (cf. paper Fig. 2)"
    )
    own = load_scenario("paper-simulation")
    own.paper_table = None
    assert figure_title(own, "errors", 2, 15.0) == "paper-simulation: tracking errors"
    assert "paper" not in figure_title(load_scenario("three-joint-demo"), "tracking", 0, 10.0)


def test_a_window_cut_by_a_shortened_run_is_titled_as_cut():
    scenario = load_scenario("paper-simulation")  # steady phase 12-15 s
    title = figure_title(scenario, "errors_steady", 6, 13.5, [12.0, 15.0])
    assert title.endswith("window 12-15 s cut to 12-13.5 s: run shortened to 13.5 of 15 s")
    title = figure_title(scenario, "errors_steady", 6, 0.2, [12.0, 15.0])
    assert "window 12-15 s cut to 0-0.2 s" in title
    assert figure_title(scenario, "errors", 2, 0.2).endswith("run shortened to 0.2 of 15 s")
    assert "shortened" not in figure_title(scenario, "errors_steady", 6, 15.0, [12.0, 15.0])


@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_formats_and_dpi(tmp_path, fmt, magic):
    scenario = load_scenario("three-joint-demo")
    scenario.figures = scenario.figures[:1]
    runs = _runs(n=3, duration=10.0)
    (path,) = _figure_paths(scenario, runs, str(tmp_path), fmt=fmt, dpi=100)
    assert path.endswith(f"three_tracking.{fmt}") and sorted(os.listdir(tmp_path)) == sorted(
        [os.path.basename(path), "three_captions.json"]
    )
    with open(path, "rb") as f:
        assert f.read(5).startswith(magic)
    if fmt == "png":
        with Image.open(path) as image:
            assert image.info["dpi"] == pytest.approx((100, 100), abs=0.1)
            assert 650 < image.width < 730  # about 7 inches at 100 dpi
        again = tmp_path / "again"
        _figure_paths(scenario, runs, str(again), fmt=fmt, dpi=200)
        with Image.open(again / "three_tracking.png") as image:
            assert 1300 < image.width < 1460
    if fmt in ("svg", "pdf"):  # no date inside: the same runs give the same bytes
        again = tmp_path / "again"
        _figure_paths(scenario, runs, str(again), fmt=fmt, dpi=100)
        assert (again / os.path.basename(path)).read_bytes() == Path(path).read_bytes()


@pytest.mark.parametrize(
    "fmt, dpi, message",
    [
        ("jpg", 300, "figure format = 'jpg' is unknown: choose one of png, svg, pdf"),
        ("png", 10, r"dpi = 10 is outside the allowed range \[50, 1200\]"),
    ],
)
def test_bad_format_or_dpi_is_refused(tmp_path, fmt, dpi, message):
    with pytest.raises(ValueError, match=message):
        _figure_paths(
            load_scenario("three-joint-demo"), _runs(n=3), str(tmp_path), fmt=fmt, dpi=dpi
        )
    assert not os.listdir(tmp_path) if tmp_path.exists() else True


# Every command that draws figures, with what it needs besides (its default dpi).
DRAWING = {
    "reproduce": ([], 300.0),
    "campaign": (["c.yaml", "--out", "o"], 300.0),
    "margin": (["m.yaml", "--out", "o"], 300.0),
    "tune": (["t.yaml", "--out", "o"], float(TUNE_DPI)),  # the tune figures' own, at --help
    "identify": (["--log", "l.csv", "--scenario", "s", "--fit", "f", "--out", "o"], 300.0),
}


@pytest.mark.parametrize("command", sorted(DRAWING))
def test_every_drawing_command_takes_figure_format_and_dpi(capsys, command):
    from drake_cable_arm.cli import main, parser

    rest, default = DRAWING[command]
    args = parser().parse_args([command, *rest, "--figure-format", "svg", "--dpi", "150"])
    assert (args.figure_format, args.dpi) == ("svg", 150.0)
    args = parser().parse_args([command, *rest])
    assert (args.figure_format, args.dpi) == ("png", default)
    for bad in (["--figure-format", "gif"], ["--dpi", "20"]):
        assert main([command, *rest, *bad]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'gif'" in err and "20 is not allowed: must be in [50, 1200]" in err


def test_campaign_figures_take_the_format_and_the_package_colours(tmp_path):
    from types import SimpleNamespace

    from drake_cable_arm.reporting.campaign_figures import _color, plot_campaign

    campaign = SimpleNamespace(
        controllers=["cnftsm_sta", "tde_pd"],
        name="c",
        num_samples=3,
        vary={"plant.payload_mass": None},
        grid=None,
        scenario=load_scenario("paper-simulation"),
    )
    rows = [
        {
            "sample": i,
            "controller": c,
            "diverged": False,
            "plant.payload_mass": 0.1 * i,
            "rmse_deg_w0_j1": 0.1 + 0.01 * i,
            "rmse_deg_w0_j2": 0.2,
        }
        for i in range(3)
        for c in campaign.controllers
    ]
    paths = plot_campaign(campaign, rows, str(tmp_path), fmt="pdf", dpi=100)
    assert sorted(os.path.basename(p) for p in paths) == [
        "metrics_vs_plant_payload_mass.pdf",
        "rmse_distribution.pdf",
    ]
    assert all(Path(p).read_bytes()[:4] == b"%PDF" for p in paths)
    assert _color("cnftsm_sta") == CONTROLLERS["cnftsm_sta"].color
    assert _color("tde_pd") == controller_styles(["tde_pd"])["tde_pd"][1] in PLUGIN_PALETTE
