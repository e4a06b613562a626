"""The index pages of the studies (``index_page.write_index_page`` filled in): reproduce's,
a campaign's, a margin's and a tune's. Each lists what its folder holds, from the files
themselves."""

import os

from pydrake.common.yaml import yaml_dump_typed

from ..files import atomic_write
from .figures import captions_path
from .index_page import captions_from, read_text, write_index_page
from .tables import title_of


def write_scenario_file(scenario, folder):
    """``folder``/scenario.yaml: the scenario as resolved (every value, defaults included),
    the file a run can be repeated from (``simulate --scenario``); returns its path."""
    path = os.path.join(folder, "scenario.yaml")
    text = "# The scenario as resolved for this study: simulate --scenario this file\n"
    text += yaml_dump_typed(scenario)
    atomic_write(path, lambda f: f.write(text))
    return path


def _figures_of(out_dir, scenarios):
    figures = []
    for scenario in scenarios:
        path = captions_path(scenario, os.path.join(out_dir, "figures"))
        if os.path.isfile(path):
            figures += [
                entry
                for entry in captions_from(os.path.dirname(path))
                if os.path.basename(entry[0]).startswith(f"{scenario.figure_prefix}_")
            ]
    return figures


def write_reproduce_page(out_dir, scenarios, all_runs, command="", titles=None):
    """index.html of a reproduce folder: tables.md, every figure with its caption, and per
    scenario its resolved scenario.yaml and each run's log and metrics (named by the
    controller's title, ``titles`` {key: title} or its spec's); also the caption index
    figures/captions.md."""
    links = []
    for scenario in scenarios:
        folder = os.path.join(out_dir, scenario.name)
        write_scenario_file(scenario, folder)
        links.append((f"{scenario.name}: scenario (resolved)", f"{scenario.name}/scenario.yaml"))
        links.append((f"{scenario.name}: metrics table", f"{scenario.name}/metrics.md"))
        for ext in ("md", "csv"):  # with --replicates N > 1
            if os.path.isfile(os.path.join(folder, f"replicates.{ext}")):
                rel = f"{scenario.name}/replicates.{ext}"
                links.append((f"{scenario.name}: metrics over the noise seeds ({ext})", rel))
        for controller in all_runs.get(scenario.name, {}):
            for ext, what in (("npz", "log (npz)"), ("csv", "log (csv)")):
                rel = f"{scenario.name}/{controller}.{ext}"
                if os.path.isfile(os.path.join(out_dir, rel)):
                    title = title_of(controller, titles)
                    links.append((f"{scenario.name} / {title}: {what}", rel))
    names = ", ".join(s.name for s in scenarios)
    figures = _figures_of(out_dir, scenarios)
    if figures:
        index = "# Figures and what they show\n\n" + "".join(
            f"- `{os.path.basename(f)}`: {c}\n" for f, c, _ in figures
        )
        atomic_write(os.path.join(out_dir, "figures", "captions.md"), lambda f: f.write(index))
    return write_index_page(
        out_dir,
        "drake-cable-arm reproduce",
        intro=(command or "reproduce") + f": scenarios {names}. Logs are .npz files (numpy): "
        "np.load(path) gives every signal by name (units in docs/results.md).",
        tables=[("Tables", read_text(os.path.join(out_dir, "tables.md")))],
        figures=figures,
        links=links,
    )


def write_campaign_page(out_dir, campaign):
    """index.html of a campaign folder: summary.md, the figures with captions, the rows,
    the samples and the specification."""
    links = (
        ("every run: one row each (Parquet)", "runs.parquet"),
        ("summary table (CSV)", "summary.csv"),
        ("paired comparisons (CSV)", "paired.csv"),
        ("the campaign as resolved", "campaign.yaml"),
        ("one scenario file per sample (replay: simulate --scenario ...)", "samples"),
    )
    figures = captions_from(os.path.join(out_dir, "figures"))
    return _summary_page(out_dir, f"campaign {campaign.name}", figures, links, campaign.description)


def write_margin_page(spec, out_dir, figures=True, fmt="png"):
    """index.html of a margin folder: summary.md, the margins figure with its caption and the
    files."""
    caption = (
        f"Each controller's stability boundary in {spec.parameter} (bisection between "
        f"{spec.low:g} and {spec.high:g}), per grid point where the study has a grid: "
        "coloured by controller where stable, hatched by the criterion that decided the "
        "unstable side (the legend names each); see summary.md for how each boundary was "
        "bracketed, verified and confirmed."
    )
    shown = [(f"figures/margins.{fmt}", caption)] if figures else []
    links = [(name, name) for name in ("margins.csv", "summary.md", "runs.parquet", "spec.yaml")]
    return _summary_page(
        out_dir, f"margin {getattr(spec, 'name', '') or spec.parameter}", shown, links
    )


def _summary_page(out_dir, title, figures, links, intro=""):
    """index.html of a study folder around its summary.md, linking those of ``links``
    ((label, name) pairs) that the folder holds."""
    return write_index_page(
        out_dir,
        title,
        intro=intro or "",
        tables=[("Summary", read_text(os.path.join(out_dir, "summary.md")))],
        figures=figures,
        links=[(k, n) for k, n in links if os.path.exists(os.path.join(out_dir, n))],
    )


TUNE_CAPTIONS = {  # by the figure's name without its format's suffix
    "objective": "The tuning objective of every simulated candidate per generation (grey), "
    "the best so far (red) and the start (dashed); log scale where all are positive.",
    "errors": "Tracking errors, degrees, with the start gains and with the tuned gains on "
    "the tuning scenario.",
}


def write_tune_page(out_dir, title="tune"):
    """index.html of a tune folder: comparison.md (a study) or summary.md, its figures
    (every subfolder's, a study's tunes), the best gains and the reports."""
    figures, links = [], []
    for root, _, files in sorted(os.walk(out_dir)):
        rel = os.path.relpath(root, out_dir)
        for name in sorted(files):
            path = name if rel == "." else f"{rel}/{name}"
            stem, suffix = os.path.splitext(name)
            if suffix in (".png", ".svg", ".pdf") and stem in TUNE_CAPTIONS:
                where = "" if rel in (".", "figures") else f" ({rel.split('/')[0]})"
                figures.append((path, TUNE_CAPTIONS[stem] + where))
            elif name.endswith((".yaml", ".md", ".csv", ".json")) and name != "index.html":
                links.append((path, path))
    return write_index_page(
        out_dir,
        title,
        tables=[
            (heading, read_text(os.path.join(out_dir, name)))
            for heading, name in (("Comparison", "comparison.md"), ("Summary", "summary.md"))
            if os.path.isfile(os.path.join(out_dir, name))
        ],
        figures=figures,
        links=links,
    )
