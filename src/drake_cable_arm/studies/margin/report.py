"""A margin study's answer: ``margins.csv`` (one row per controller and grid point: the last
stable value, the first unstable one and why it is unstable, or that no boundary lies in the
range), ``summary.md`` and a figure of the boundaries."""

import os

from ...files import atomic_write
from ...reporting.tables import distinct_titles, heading, rows_to_csv, rows_to_markdown
from .run import criterion, decisive, failure_cause, is_stable, sample_of

COLUMNS = (
    "controller",
    "parameter",
    "stable_up_to",
    "unstable_from",
    "cause",
    "criterion",
    "fails_at_s",
    "verdict_stable",
    "verdict_unstable",
    "evidence",
    "seeds_held",
    "confirm_held",
    "note",
)


def _run(spec, rows, search, position, trial=0):
    g, c = search.key
    return rows[(sample_of(spec, g, position, trial), c)]


def _held(spec, rows, search):
    """(seeds_held, confirm_held, note) of a search's decisive points: how many of the
    replicate seeds gave each point its search run's stability ("3/3"), whether the longer
    run did ("yes"/"no"), and in words each trial that did not."""
    seeds, confirm, broke = [0, 0], "", []
    for p in decisive(search):
        base = is_stable(spec, _run(spec, rows, search, p))
        for k in range(1, spec.trials):
            run = _run(spec, rows, search, p, k)
            same = is_stable(spec, run) == base
            if k <= spec.replicates:
                seeds[0] += same
                seeds[1] += 1
            else:
                confirm = "yes" if same and confirm != "no" else "no"
            if not same:
                now = "stable" if not base else criterion(spec, run) or "unstable"
                also = f" ({run['verdict']})" if run["verdict"] != now else ""
                broke.append(
                    f"at {spec.value(p):g} a run {spec.trial_label(k)} is {now}{also}, "
                    f"not {'stable' if base else 'unstable'}"
                )
    shown = f"{seeds[0]}/{seeds[1]}" if seeds[1] else ""
    return shown, confirm, "; ".join(broke)


def margin_rows(spec, searches, rows):
    """One row per search: the grid values, then COLUMNS with ``title`` after ``controller``
    (the controller's title, which the Markdown shows in its place): the boundary, ``cause``
    (the verified failure cause, or the criterion), ``criterion`` (which of ``fail_on``
    decided the unstable side), ``fails_at_s`` (when the first unstable run failed, s), the
    verdicts on either side and the unstable side's evidence (the stable side's when there
    is none), whether the decisive points held over the replicate seeds and the longer run,
    and ``note`` (what the ends of the range showed, what did not hold)."""
    points = spec.grid_points
    names = distinct_titles(spec.controllers)
    out = []
    for s in searches:
        g, c = s.key
        row = dict(points[g])
        row.update(controller=c, title=names.get(c, c), parameter=spec.parameter)
        stable = spec.value(s.stable) if s.stable is not None else ""
        unstable = spec.value(s.unstable) if s.unstable is not None else ""
        cause, decided, fails_at, note = "", "", "", ""
        good = _run(spec, rows, s, s.stable) if s.stable is not None else None
        bad = _run(spec, rows, s, s.unstable) if s.unstable is not None else None
        if bad is not None:
            cause, decided = failure_cause(spec, bad), criterion(spec, bad)
            fails_at = bad["diverged_at"] if bad["diverged"] else ""
        span = f"[{spec.value(0):g}, {spec.value(s.top):g}]"
        if s.outcome == "stable":
            note = f"no boundary in {span}: stable at both ends"
        elif s.outcome == "unstable":
            note = f"no boundary in {span}: unstable at both ends"
        elif s.stable > s.unstable:
            note = f"stable above the boundary: unstable at {span[1:-1].split(', ')[0]}"
        extra = []
        if cause == "integrator":
            extra.append(
                "the unstable side fails by the integrator, not the loop: this boundary is "
                "the simulator setting's"
            )
        elif cause == "controller_error":
            extra.append("the unstable side is a controller error")
        seeds, confirm, broke = _held(spec, rows, s)
        if broke:
            extra.append(f"did not hold: {broke}")
        note = "; ".join([note] + extra if note else extra)
        row.update(stable_up_to=stable, unstable_from=unstable, cause=cause, criterion=decided)
        row.update(
            fails_at_s=fails_at,
            verdict_stable=good["verdict"] if good is not None else "",
            verdict_unstable=bad["verdict"] if bad is not None else "",
            evidence=(bad if bad is not None else good)["verdict_evidence"],
            seeds_held=seeds,
            confirm_held=confirm,
            note=note,
        )
        out.append(row)
    return out


def markdown(spec, margins, rows, wall, reused=0):
    """summary.md's text."""
    what = (
        "whole numbers, exactly"
        if spec.integer
        else f"to a tolerance of {spec.tolerance:g} (bisected on {2**spec.levels} steps)"
    )
    failure = " or ".join(criteria_text(spec))
    lines = heading(f"Margin {spec.name}", spec.description)
    lines += [
        f"Scenario {spec.scenario.name} ({spec.scenario.duration:g} s); parameter "
        f"`{spec.parameter}` over [{spec.low:g}, {spec.high:g}], {what}; unstable means "
        f"{failure} (`fail_on`: {', '.join(spec.fail_on)}). One boundary is assumed in the "
        "range, checked at its two ends. "
        + (
            "Each decisive point (either side of a boundary, or the ends) was run again "
            + "; ".join(spec.trial_label(k) for k in range(1, spec.trials))
            + " (`seeds_held`, `confirm_held`). "
            if spec.trials > 1
            else ""
        )
        + f"{len(rows)} runs"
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


def criteria_text(spec):
    """Each criterion of ``spec.fail_on`` in words, with its threshold."""
    from ...reporting import stability as st

    words = {
        "diverged": "a failed run (divergence, named by its verified cause)",
        "growing": (
            f"a growing error (the envelope over the last two thirds, fitted exponentially "
            f"through {st.GROWTH_WINDOWS} window peaks, grows more than x{st.GROWTH_FACTOR:g} "
            f"and ends above {st.GROWTH_FLOOR_DEG:g} deg)"
        ),
        "limit_cycle": (
            f"a limit cycle ({st.LIMIT_CYCLE_CYCLES} or more cycles over the last third "
            f"swinging +-{st.LIMIT_CYCLE_DEG:g} deg of error or +-{st.LIMIT_CYCLE_TAU_NM:g} "
            "N m of torque about the trend)"
        ),
        "saturated": (
            f"saturation (the torque limit engaged on more than "
            f"{100 * st.SATURATED_SHARE:g}% of one joint's samples)"
        ),
        "rmse_ceiling": (
            f"an RMSE above {spec.rmse_ceiling_deg or 0:g} deg on any joint (metrics window 0)"
        ),
    }
    return [words[c] for c in spec.fail_on]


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
        f"{spec.low:g} and {spec.high:g}), per grid point where the study has a grid: "
        "coloured by controller where stable, hatched by the criterion that decided the "
        "unstable side (the legend names each); see summary.md for how each boundary was "
        "bracketed, verified and confirmed."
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
