"""Campaign figures that compare: one colour scale across controllers, the significant winner
marked from the paired test's verdicts, metric-against-parameter lines with intervals, axes in
words and units, and a caption for every figure."""

import json
import os
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from drake_cable_arm.reporting import campaign_figures
from drake_cable_arm.reporting.campaign_figures import cell_winners, plot_campaign
from drake_cable_arm.reporting.parameter_labels import metric_label, parameter_label
from drake_cable_arm.scenario import load_scenario

CONTROLLERS = ["cnftsm_sta", "sm_sta"]
MASSES, NOISES = [0.0, 0.5], [0.01, 0.05, 0.1]


@pytest.fixture
def grid_campaign():
    campaign = SimpleNamespace(
        controllers=CONTROLLERS,
        name="grid",
        num_samples=4,
        vary={"plant.motor.Ks[0]": None},
        grid={"plant.payload_mass": MASSES, "sensor.noise_std_deg": NOISES},
        scenario=load_scenario("paper-experiment-1"),
    )
    rng = np.random.default_rng(3)
    rows = []
    for m in MASSES:
        for s in NOISES:
            for k in range(4):
                for c in CONTROLLERS:
                    base = (1.0 if c == "cnftsm_sta" else 3.0) * (1 + m) * (1 + 10 * s)
                    rows.append(
                        {
                            "sample": (m, s, k),
                            "controller": c,
                            "diverged": False,
                            "plant.payload_mass": m,
                            "sensor.noise_std_deg": s,
                            "plant.motor.Ks[0]": 1.5e4 + 1e3 * k + rng.uniform(),
                            "rmse_deg_w0_j1": base + 0.01 * k,
                            "rmse_deg_w0_j2": 0.5 * base,
                            "max_deg_w0_j1": 3 * base,
                            "max_deg_w0_j2": 2 * base,
                        }
                    )
    return campaign, rows


def test_heat_maps_share_one_scale_and_mark_the_significant_winner(
    grid_campaign, tmp_path, monkeypatch
):
    campaign, rows = grid_campaign
    paired = [
        {
            "plant.payload_mass": m,
            "sensor.noise_std_deg": s,
            "metric": f"rmse_deg_w0_j{j}",
            "a": "cnftsm_sta",
            "b": "sm_sta",
            "verdict": "cnftsm_sta" if s < 0.1 else "none",
        }
        for m in MASSES
        for s in NOISES
        for j in (1, 2)
    ]
    verdicts = cell_winners(paired, list(campaign.grid), CONTROLLERS)
    assert verdicts[("rmse_deg_w0_j1", (0.5, 0.01))] == "cnftsm_sta"
    assert verdicts[("rmse_deg_w0_j1", (0.5, 0.1))] is None
    figures = {}
    real_save = campaign_figures._save

    def keep(fig, path, fmt="png", dpi=300):
        figures[os.path.basename(path)] = fig
        images = [ax.images[0] for ax in fig.axes if ax.images]
        figures[os.path.basename(path) + ":clims"] = {im.get_clim() for im in images[:2]}
        figures[os.path.basename(path) + ":labels"] = [
            (ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if ax.get_xlabel()
        ]
        figures[os.path.basename(path) + ":texts"] = [
            t.get_text() for ax in fig.axes for t in ax.texts
        ]
        return real_save(fig, path, fmt, dpi)

    monkeypatch.setattr(campaign_figures, "_save", keep)
    paths = plot_campaign(campaign, rows, str(tmp_path), dpi=60, verdicts=verdicts)
    names = sorted(os.path.basename(p) for p in paths)
    assert names == [
        "metrics_vs_plant_motor_Ks_0.png",
        "metrics_vs_plant_payload_mass.png",
        "metrics_vs_sensor_noise_std_deg.png",
        "rmse_distribution.png",
        "rmse_grid.png",
        "winners_grid.png",
    ]
    # Joint 1's two controllers on one colour scale (sm_sta's errors are three times higher).
    assert len(figures["rmse_grid.png:clims"]) == 1
    # The winner starred in 4 cells of each joint on its own panel, never on the loser's.
    texts = figures["rmse_grid.png:texts"]
    assert sum(t.endswith(" *") for t in texts) == 2 * 4
    # Axes in words and units, never a YAML path.
    labels = [lab for pair in figures["rmse_grid.png:labels"] for lab in pair]
    assert "payload mass (kg)" in labels and "angle noise sigma (deg)" in labels
    line_labels = figures["metrics_vs_plant_payload_mass.png:labels"]
    assert line_labels[0] == ("payload mass (kg)", "RMSE, joint 1, 20-40 s (deg)")
    assert not any("plant." in lab for pair in line_labels for lab in pair)
    winners = figures["winners_grid.png:texts"]
    # The winner by its title (wrapped to fit a cell), never by its key.
    proposed = "Proposed (TDE +\nCNFTSM + modified\nSTA)"
    assert winners.count(proposed) == 4 and winners.count("no significant\nwinner") == 2
    # Every figure has its caption.
    captions = json.loads((tmp_path / "captions.json").read_text())
    assert sorted(e["file"] for e in captions) == names
    assert all(len(e["caption"]) > 80 for e in captions)
    plt.close("all")


def test_without_a_test_no_cell_claims_a_winner(grid_campaign, tmp_path):
    campaign, rows = grid_campaign
    plot_campaign(campaign, rows, str(tmp_path), dpi=60)
    captions = {
        e["file"]: e["caption"] for e in json.loads((tmp_path / "captions.json").read_text())
    }
    assert "no cell is marked" in captions["rmse_grid.png"]


def test_labels_name_words_and_units():
    assert parameter_label("plant.payload_mass") == "payload mass (kg)"
    assert parameter_label("plant.motor.Ks[1]") == "cable stiffness K_s, joint 2 (N m/rad)"
    assert parameter_label("gains.cnftsm_sta.k1") == "gain k1 of cnftsm_sta"
    assert parameter_label("sensor.velocity_cutoff_hz") == "velocity filter cut-off (Hz)"
    assert metric_label("max_deg_w0_j2", [[20.0, 40.0]]) == "max |e|, joint 2, 20-40 s (deg)"


def test_the_summary_paired_table_gives_the_figures_their_winners():
    """The campaign summary's paired table (Wilcoxon + Holm, issue 'Answers that stand') and the
    figures' cell_winners read the same rows: with 14 arms per cell where cnftsm_sta is lower
    on every arm, it is the significant winner of every cell; where their differences
    alternate in sign (ranks 1..14, W = 49 of 105), no cell has a winner."""
    from drake_cable_arm.studies.campaign.summary import paired_table

    for separated in (True, False):
        campaign = SimpleNamespace(
            controllers=CONTROLLERS,
            grid={"plant.payload_mass": MASSES},
            seed=1,
            paired_metrics=["rmse_deg_w0_j1"],
        )
        rows = []
        for m in MASSES:
            for k in range(14):
                arm = 1.0 + 0.1 * k
                for c in CONTROLLERS:
                    if c == "cnftsm_sta":
                        gap = 0.0
                    else:
                        gap = 0.5 if separated else (-1) ** k * (k + 1) * 1e-3
                    rows.append(
                        {
                            "sample": k,
                            "controller": c,
                            "diverged": False,
                            "plant.payload_mass": m,
                            "rmse_deg_w0_j1": arm + gap,
                        }
                    )
        verdicts = cell_winners(paired_table(campaign, rows), ["plant.payload_mass"], CONTROLLERS)
        expected = "cnftsm_sta" if separated else None
        assert verdicts == {("rmse_deg_w0_j1", (m,)): expected for m in MASSES}


def test_the_winners_figure_names_the_summed_rmse_winner_as_the_summary_does():
    """A campaign that tests only the summed RMSE (``paired_metrics: [rmse_deg_w0_sum]``, as
    the built-in sensing campaign) has its winners drawn from that verdict, as summary.md names
    them; per-joint verdicts decide only where the sum was not tested."""
    from drake_cable_arm.reporting.campaign_figures import cell_winner

    summed = {("rmse_deg_w0_sum", (None, 0.045)): "nftsm_fast"}
    assert cell_winner(summed, (None, 0.045), [1, 2]) == "nftsm_fast"
    assert cell_winner(summed, (20.0, 0.045), [1, 2]) is None
    per_joint = {
        ("rmse_deg_w0_j1", (1,)): "sm_sta",
        ("rmse_deg_w0_j2", (1,)): "sm_sta",
        ("rmse_deg_w0_j1", (2,)): "sm_sta",
        ("rmse_deg_w0_j2", (2,)): None,
    }
    assert cell_winner(per_joint, (1,), [1, 2]) == "sm_sta"
    assert cell_winner(per_joint, (2,), [1, 2]) is None  # joint 2 undecided: no winner
    # The sum decides when both were tested (the summary's metric), even against the joints.
    both = {**per_joint, ("rmse_deg_w0_sum", (2,)): "cnftsm_sta"}
    assert cell_winner(both, (2,), [1, 2]) == "cnftsm_sta"
    assert cell_winner(None, (1,), [1, 2]) is None
