"""A margin study's answer: ``margins.csv`` (one row per controller and grid point: the last
stable value, the first unstable one and why it is unstable, or that no boundary lies in the
range), ``summary.md`` and a figure of the boundaries."""

import os

from ...files import atomic_write
from ...reporting.tables import distinct_titles, rows_to_csv, rows_to_markdown
from .run import failure_cause, stride

COLUMNS = ("controller", "parameter", "stable_up_to", "unstable_from", "cause")


def _run(spec, rows, search, position):
    g, c = search.key
    return rows[(g * stride(spec) + position, c)]


def margin_rows(spec, searches, rows):
    """One row per search: the grid values, then COLUMNS with ``title`` after ``controller``
    (the controller's title, which the Markdown shows in its place), ``fails_at_s`` (when the
    first unstable run failed, s) and ``note`` (what the ends of the range showed)."""
    points = spec.grid_points
    names = distinct_titles(spec.controllers)
    out = []
    for s in searches:
        g, c = s.key
        row = dict(points[g])
        row.update(controller=c, title=names.get(c, c), parameter=spec.parameter)
        stable = spec.value(s.stable) if s.stable is not None else ""
        unstable = spec.value(s.unstable) if s.unstable is not None else ""
        cause, fails_at, note = "", "", ""
        if s.unstable is not None:
            run = _run(spec, rows, s, s.unstable)
            cause = failure_cause(spec, run)
            fails_at = run["diverged_at"] if run["diverged"] else ""
        span = f"[{spec.value(0):g}, {spec.value(s.top):g}]"
        if s.outcome == "stable":
            note = f"no boundary in {span}: stable at both ends"
        elif s.outcome == "unstable":
            note = f"no boundary in {span}: unstable at both ends"
        elif s.stable > s.unstable:
            note = f"stable above the boundary: unstable at {span[1:-1].split(', ')[0]}"
        if cause == "integrator":
            note = (note + "; " if note else "") + (
                "the unstable side fails by the integrator, not the loop: this boundary is "
                "the simulator setting's"
            )
        elif cause == "controller_error":
            note = (note + "; " if note else "") + "the unstable side is a controller error"
        row.update(stable_up_to=stable, unstable_from=unstable, cause=cause)
        row.update(fails_at_s=fails_at, note=note)
        out.append(row)
    return out


def markdown(spec, margins, rows, wall, reused=0):
    """summary.md's text."""
    what = (
        "whole numbers, exactly"
        if spec.integer
        else f"to a tolerance of {spec.tolerance:g} (bisected on {2**spec.levels} steps)"
    )
    failure = (
        f"a failed run, or an RMSE above {spec.rmse_ceiling_deg:g} deg on any joint "
        "(metrics window 0)"
        if spec.rmse_ceiling_deg is not None
        else "a failed run (divergence, named by its verified cause)"
    )
    lines = [f"# Margin {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [
        f"Scenario {spec.scenario.name} ({spec.scenario.duration:g} s); parameter "
        f"`{spec.parameter}` over [{spec.low:g}, {spec.high:g}], {what}; unstable means "
        f"{failure}. One boundary is assumed in the range, checked at its two ends. "
        f"{len(rows)} runs"
        + (f" ({reused} of them stored by an earlier invocation)" if reused else "")
        + f"; {wall:.1f} s wall for this invocation.",
        "",
        rows_to_markdown(margins),
        "",
    ]
    failed = [r for r in rows if r["diverged"]]
    if failed:
        first = min(failed, key=lambda r: (r["value"], r["sample"], r["controller"]))
        title = distinct_titles(spec.controllers).get(first["controller"], first["controller"])
        lines += [
            "A failed run's message (the first at the lowest value):",
            "",
            f"> {title} at {spec.parameter} = {first['value']:g}: {first['failure_error']}",
            "",
        ]
    return "\n".join(lines)


def write_report(spec, margins, rows, out_dir, wall, figures=True, fmt="png", dpi=300, reused=0):
    """Writes margins.csv, summary.md and (``figures``) figures/margins.<fmt>; returns the
    paths relative to ``out_dir``."""
    csv = os.path.join(out_dir, "margins.csv")
    md = os.path.join(out_dir, "summary.md")
    atomic_write(csv, lambda f: f.write(rows_to_csv(margins)))
    atomic_write(md, lambda f: f.write(markdown(spec, margins, rows, wall, reused) + "\n"))
    paths = [csv, md]
    if figures:
        from ...reporting.margin_figure import plot_margins

        folder = os.path.join(out_dir, "figures")
        os.makedirs(folder, exist_ok=True)
        paths.append(
            plot_margins(
                margins,
                spec.parameter,
                (spec.low, spec.high),
                [k for k in spec.grid],
                os.path.join(folder, f"margins.{fmt}"),
                fmt,
                dpi,
            )
        )
    paths.append(write_margin_page(spec, out_dir, figures, fmt))
    return [os.path.relpath(p, out_dir) for p in paths]


def write_margin_page(spec, out_dir, figures=True, fmt="png"):
    """index.html of a margin folder: summary.md, the margins figure with its caption and the
    files (``reporting.index_page``)."""
    from ...reporting.index_page import read_text, write_index_page

    figure = f"figures/margins.{fmt}"
    caption = (
        f"Each controller's stability boundary in {spec.parameter} (bisection between "
        f"{spec.low:g} and {spec.high:g}), per grid point where the study has a grid; "
        "see summary.md for how each boundary was bracketed and verified."
    )
    return write_index_page(
        out_dir,
        f"margin {getattr(spec, 'name', '') or spec.parameter}",
        tables=[("Summary", read_text(os.path.join(out_dir, "summary.md")))],
        figures=[(figure, caption)] if figures else [],
        links=[
            (name, name)
            for name in ("margins.csv", "summary.md", "runs.parquet", "spec.yaml")
            if os.path.exists(os.path.join(out_dir, name))
        ],
    )
