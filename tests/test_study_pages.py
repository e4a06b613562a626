"""Study pages: reproduce's and a campaign's index.html show the tables, every figure with its
caption and link the logs and the scenario; opened in headless Chromium, the page does not
overflow a 1280 px window (wide tables scroll in their own box) and names each figure by the
title drawn over it. A title holding ``|`` keeps the tables' columns. A second reproduce into
a complete folder redraws no figure."""

import html
import os
import re
import shutil
import textwrap
from pathlib import Path

import pytest

from conftest import STUDY_DPI, chromium_measure, chromium_screenshot
from drake_cable_arm.reporting.index_page import markdown_to_html, write_index_page
from drake_cable_arm.reporting.tables import rows_to_markdown
from drake_cable_arm.studies.campaign.summary import paired_markdown

# The page's width and, of the boxes holding its tables, how far the widest one scrolls.
WIDTHS = (
    "document.documentElement.scrollWidth + ',' + Math.max(0, ...Array.from("
    "document.querySelectorAll('.table-box'), b => b.scrollWidth - b.clientWidth))"
)


def _targets(page):
    return re.findall(r'(?:src|href)="([^"#]+)"', page)


def check_page(folder, figures):
    """The page of ``folder``: every image and link resolves, ``figures`` figures with a
    caption each; rendered in Chromium, it is not blank."""
    page = (folder / "index.html").read_text()
    missing = [t for t in _targets(page) if not (folder / html.unescape(t)).exists()]
    assert not missing, missing
    assert page.count("<figure ") == figures and page.count("<figcaption>") == figures
    image = chromium_screenshot(folder / "index.html", folder.parent / "page.png", 1100, 1400)
    ink = (image.mean(axis=2) < 0.5).mean()  # dark pixels: text and table rules
    assert 0.005 < ink < 0.5, ink
    return page


@pytest.mark.xdist_group("reproduced_study")
def test_reproduce_page_and_no_redraw_of_unchanged_figures(tmp_path, reproduced_study):
    """The page of conftest's reproduced study (copied here), then reproduce() again in this
    process into the complete copy: every run loaded, no figure redrawn."""
    from drake_cable_arm.studies.reproduce import reproduce

    lines = []

    def log(*args, **kwargs):
        lines.append(" ".join(map(str, args)))

    folder = tmp_path / "study"
    shutil.copytree(reproduced_study[0], folder)
    page = check_page(folder, 22)
    # The tables, the logs of all 9 runs and each scenario's resolved file.
    assert "<table>" in page and "Table 2" in page
    assert len(re.findall(r'href="[^"]+\.npz"', page)) == 9
    assert page.count("scenario.yaml") == 3
    captions = (folder / "figures" / "captions.md").read_text()
    assert captions.count("\n- `") == 22 and "H_true = tau_applied - Mbar qdd" in captions
    first = reproduced_study[1].stdout.splitlines()
    assert any("22 figures in" in line and "(22 drawn, 0 unchanged" in line for line in first)
    check_figure_names(folder, page)
    # At 1280 px nothing overflows the window (measured: 1517 px before the tables had their
    # own box); experiment two's table is wider than the page and scrolls inside its box.
    page_width, scrolled = map(int, chromium_measure(folder / "index.html", WIDTHS).split(","))
    assert page_width <= 1280 and scrolled > 0, (page_width, scrolled)
    # Again into the complete folder: every run loaded, no figure redrawn, the same files.
    stamps = {p: p.stat().st_mtime_ns for p in (folder / "figures").glob("*.png")}
    reproduce(str(folder), jobs=1, duration=0.2, dpi=STUDY_DPI, log=log)
    assert any("9 runs in" in line and "(9 already saved, loaded)" in line for line in lines)
    assert any("(0 drawn, 22 unchanged since they were drawn" in line for line in lines)
    assert {p: p.stat().st_mtime_ns for p in (folder / "figures").glob("*.png")} == stamps


def check_figure_names(folder, page):
    """Each figure of the page is named by the title drawn over its plot (the caption file
    records it); a paper figure's number is the one in its file name, and no figure carries a
    number of the page's own."""
    import json

    titles = {}
    for path in (folder / "figures").glob("*_captions.json"):
        titles.update({e["file"]: e["title"] for e in json.loads(path.read_text())["figures"]})
    named = re.findall(
        r'<figure id="[^"]+">.*?<b>([^<]+)</b> \(<code>figures/([^<]+)</code>\)', page
    )
    assert len(named) == len(titles) == 22
    for label, name in named:
        label, first = html.unescape(label), titles[name].splitlines()[0]
        if "$" not in first:
            assert label.startswith(first), (label, first)
        number = re.search(r"_fig(\d+)_", name)
        assert not re.search(r"\bFigure \d", label)
        if number:
            assert f"(cf. paper Fig. {number.group(1)})" in label, (label, name)
        else:
            assert "Fig." not in label, (label, name)


def test_a_title_with_a_pipe_keeps_the_columns():
    """A controller titled with ``|`` (issue 30): the Markdown tables escape it, the page reads
    it back, and every row has the header's cells."""
    title = "TDE | PD"
    rows = [
        {"scenario": "s", "controller": "tde_pd", "title": title, "joint": 1, "rmse": 0.5},
        {"scenario": "s", "controller": "sm_sta", "title": "B", "joint": 1, "rmse": 0.25},
    ]
    tables = [rows_to_markdown(rows), rows_to_markdown([{title: 1.0, "winner": title}])]
    campaign = type("Campaign", (), {"grid": {}, "controllers": ["tde_pd", "sm_sta"]})
    row = dict(n=8, median_diff=-0.1, ci_low=-0.2, ci_high=-0.05, p_value=0.004, p_holm=0.008)
    paired = [dict(row, metric="rmse_deg_w0_sum", a="tde_pd", b="sm_sta", verdict="tde_pd")]
    names = {"tde_pd": title, "sm_sta": "B"}
    tables.append("\n".join(paired_markdown(campaign, paired, names)))
    for text in tables:
        assert f"{title} " not in text.replace("\\|", "")  # no bare | left in a title
        page = markdown_to_html(text)
        (head,) = re.findall(r"<thead><tr>(.*?)</tr></thead>", page)
        body = re.findall(r"<tr>(.*?)</tr>", page.split("<tbody>")[1])
        assert body and all(r.count("<td>") == head.count("<th>") for r in body), page
        assert title in html.unescape(page)
    assert "<td>TDE | PD</td><td>1</td><td>0.5</td>" in markdown_to_html(tables[0])


def test_campaign_page(tmp_path):
    from drake_cable_arm.studies.campaign import load_campaign, run_campaign

    spec = tmp_path / "c.yaml"
    spec.write_text(
        textwrap.dedent("""\
        name: pages
        scenario: paper-simulation
        set: {duration: 0.2, metrics.windows: [[0.0, 0.2], [0.1, 0.2]]}
        controllers: [cnftsm_sta, sm_sta]
        samples: 3
        seed: 2
        vary:
          plant.payload_mass: !Uniform {min: 0.0, max: 0.5}
        """)
    )
    out = tmp_path / "camp"
    # The figures at STUDY_DPI: the page's figures and captions are checked, not their size.
    run_campaign(
        load_campaign(str(spec)), str(out), workers=1, dpi=STUDY_DPI, log=lambda *a, **k: None
    )
    page = check_page(out, 2)  # the RMSE distribution and RMSE against the payload mass
    assert "payload mass (kg)" in page and 'href="runs.parquet"' in page


def test_index_page_is_generic(tmp_path):
    """What ``margin`` (or any study) calls: a folder, a title, Markdown tables, figures with
    captions and links."""
    (tmp_path / "f.png").write_bytes(b"")
    path = write_index_page(
        str(tmp_path),
        "margin",
        tables=[("Margins", "| a | b |\n|---|---|\n| 1 | 2 |\n\n- one **item**")],
        figures=[("f.png", "what it shows"), ("gone.png", "missing one")],
        links=[("log", "f.png")],
    )
    page = Path(path).read_text()
    assert "<td>1</td><td>2</td>" in page and "<li>one <b>item</b></li>" in page
    assert "<b>Figure 1</b>" in page and "gone.png is missing" in page
    assert markdown_to_html("# T\n\ntext") == "<h2>T</h2>\n<p>text</p>"
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]
