"""A controller's ``title`` is its name in every table and summary a reader sees, and its key
stays what a script reads: reproduce's metrics.md and tables.md (the paper's Tables 2-3, the
ordering verdict, the gains lines) and a campaign's summary.md name the shipped example
plug-in (key ``tde_pd``, title "TDE + PD (example plug-in)") and the built-ins by their titles,
while metrics.csv keeps the key in ``controller`` beside a ``title`` column and summary.csv
keeps the campaign's reference.

These tests guard against a table that falls back to the key for a plug-in (whose spec only
the process that resolved its reference knows), a CSV whose ``controller`` column changes
under scripts that read it, and a paired comparison, winner or study arm named by its key."""

import csv
import io
from pathlib import Path
from types import SimpleNamespace

from conftest import run_in_process
from drake_cable_arm.controllers import BUILTIN
from drake_cable_arm.studies.campaign.summary import paired_markdown
from drake_cable_arm.studies.reproduce import reproduce
from drake_cable_arm.studies.tune.study import arm_label, arm_titles

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tde_pd.py"
PLUGIN = f"{EXAMPLE}:TDE_PD"
PLUGIN_TITLE = "TDE + PD (example plug-in)"
PROPOSED, SECOND = BUILTIN["cnftsm_sta"].title, BUILTIN["sm_sta"].title


def _csv(path):
    return list(csv.DictReader(io.StringIO(Path(path).read_text())))


def test_reproduce_tables_name_controllers_by_title_and_csv_by_key(tmp_path):
    """Experiments one and two (Table 2 and Table 3) x two built-ins and the plug-in, 0.3 s."""
    out = tmp_path / "study"
    text = reproduce(
        str(out),
        jobs=1,
        duration=0.3,
        figures=False,
        log=lambda *a, **k: None,
        scenarios=["paper-experiment-1", "paper-experiment-2"],
        controllers=["cnftsm_sta", "sm_sta", PLUGIN],
    )
    assert (out / "tables.md").read_text() == text
    for scenario in ("paper-experiment-1", "paper-experiment-2"):
        md = (out / scenario / "metrics.md").read_text()
        for title in (PROPOSED, SECOND, PLUGIN_TITLE):
            assert f"| {scenario} | {title} | 1 |" in md and f"| {scenario} | {title} | 2 |" in md
        assert "| tde_pd |" not in md and "| cnftsm_sta |" not in md
        # The gains lines: the title, then the key a gains file is filed under.
        assert f"- {PLUGIN_TITLE}, `tde_pd`, gains paper-experiment: Kp = [9, 9]" in md
        assert f"- {PROPOSED}, `cnftsm_sta`, gains paper-experiment:" in md
        verdict = [line for line in md.splitlines() if line.startswith("- joint 1: most precise")]
        assert len(verdict) == 1 and "cnftsm_sta" not in verdict[0] and "tde_pd" not in verdict[0]
        assert sum(t in verdict[0] for t in (PROPOSED, SECOND, PLUGIN_TITLE)) >= 2, verdict
        rows = _csv(out / scenario / "metrics.csv")
        assert [(r["controller"], r["title"], r["joint"]) for r in rows] == [
            (key, title, joint)
            for key, title in (
                ("cnftsm_sta", PROPOSED),
                ("sm_sta", SECOND),
                ("tde_pd", PLUGIN_TITLE),
            )
            for joint in ("1", "2")
        ]
        # Each run's own table beside its log names it by its title as well.
        own = (out / scenario / "tde_pd.metrics.md").read_text()
        assert f"| {scenario} | {PLUGIN_TITLE} | 1 |" in own
        assert _csv(out / scenario / "tde_pd.metrics.csv")[0]["controller"] == "tde_pd"
    # Table 2 and the payload change: the built-ins by title (the paper has no plug-in row in
    # Table 2; the change table has every controller).
    table2 = text.split("## Experiment one beside the paper's Table 2")[1].split("## ")[0]
    assert f"| {PROPOSED} | 1 | " in table2 and f"| {SECOND} | 2 | " in table2
    assert PLUGIN_TITLE not in table2 and "| cnftsm_sta |" not in table2
    change = text.split("## Experiment two vs one")[1]
    for title in (PROPOSED, SECOND, PLUGIN_TITLE):
        assert f"| {title} | 1 | " in change
    # The study page lists each log under its controller's title.
    page = (out / "index.html").read_text()
    assert f"paper-experiment-1 / {PLUGIN_TITLE}: log (npz)" in page.replace("&amp;", "&")


def test_campaign_summary_names_controllers_by_title(tmp_path):
    """A 2-point grid of payloads, one sample each, the proposed controller and the plug-in,
    0.3 s runs: summary.md's tables and winners name them by title, summary.csv keeps the
    references the campaign lists."""
    spec = tmp_path / "c.yaml"
    spec.write_text(
        "scenario: paper-simulation\n"
        "set: {duration: 0.3, metrics.windows: [[0.0, 0.3]]}\n"
        f"controllers: [cnftsm_sta, '{PLUGIN}']\n"
        "samples: 1\n"
        "grid: {plant.payload_mass: [0.0, 0.5]}\n"
    )
    out = tmp_path / "out"
    done = run_in_process(
        "campaign", spec, "--out", out, "--workers", "1", "--no-figures", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    md = (out / "summary.md").read_text()
    for title in (PROPOSED, PLUGIN_TITLE):
        assert md.count(f"| {title} | 1 | 0 | none |") == 2, md  # one row per grid point
    winners = md.split("## Where each controller wins")[1]
    assert f"| plant.payload_mass | {PROPOSED} | {PLUGIN_TITLE} | winner |" in winners
    assert "tde_pd" not in md and "cnftsm_sta" not in md
    keys = {r["controller"] for r in _csv(out / "summary.csv")}
    assert keys == {"cnftsm_sta", PLUGIN}


def test_paired_comparisons_and_study_arms_read_by_title():
    """The paired table's a - b and verdict, and a tune study's arms, by title."""
    campaign = SimpleNamespace(grid={}, controllers=["cnftsm_sta", PLUGIN])
    row = dict(n=8, median_diff=-0.1, ci_low=-0.2, ci_high=-0.05, p_value=0.004, p_holm=0.008)
    paired = [dict(row, metric="rmse_deg_w0_sum", a="cnftsm_sta", b=PLUGIN, verdict="cnftsm_sta")]
    text = "\n".join(paired_markdown(campaign, paired))
    assert f"| {PROPOSED} - {PLUGIN_TITLE} |" in text and f"| {PROPOSED} lower |" in text

    def tune(controller, start):
        spec = SimpleNamespace(controller=controller, start=start)
        return SimpleNamespace(problem=SimpleNamespace(spec=spec))

    results = [tune("cnftsm_sta", "paper-experiment"), tune(PLUGIN, "paper-simulation")]
    assert arm_label(results[1], "start") == f"{PLUGIN} start"  # the CSV's label: the key
    assert arm_titles(results) == {
        "cnftsm_sta paper": f"{PROPOSED} paper",
        "cnftsm_sta tuned": f"{PROPOSED} tuned",
        f"{PLUGIN} start": f"{PLUGIN_TITLE} start",
        f"{PLUGIN} tuned": f"{PLUGIN_TITLE} tuned",
    }
