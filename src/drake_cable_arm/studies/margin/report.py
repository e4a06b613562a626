"""A margin study's answer: ``margins.csv``, ``summary.md`` and a figure of the boundaries
(their columns and content: docs/margin.md, "Outputs")."""

import os

from ...reporting.summary import Summary, write_outputs
from ...reporting.tables import distinct_titles, rows_to_csv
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


_CAUSE_NOTES = {  # a note on a boundary that is not the loop's
    "integrator": "the unstable side fails by the integrator, not the loop: this boundary is "
    "the simulator setting's",
    "controller_error": "the unstable side is a controller error",
}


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
    """margins.csv's rows, one per search: the grid values, then COLUMNS with ``title`` after
    ``controller`` (the controller's title, which the Markdown shows in its place)."""
    names = distinct_titles(spec.controllers)
    out = []
    for s in searches:
        g, c = s.key
        good = _run(spec, rows, s, s.stable) if s.stable is not None else None
        bad = _run(spec, rows, s, s.unstable) if s.unstable is not None else None
        cause = failure_cause(spec, bad) if bad is not None else ""
        notes = []
        if s.outcome in ("stable", "unstable"):
            span = f"[{spec.value(0):g}, {spec.value(s.top):g}]"
            notes.append(f"no boundary in {span}: {s.outcome} at both ends")
        elif s.stable > s.unstable:
            notes.append(f"stable above the boundary: unstable at {spec.value(0):g}")
        notes += [_CAUSE_NOTES[cause]] if cause in _CAUSE_NOTES else []
        seeds, confirm, broke = _held(spec, rows, s)
        notes += [f"did not hold: {broke}"] if broke else []
        row = dict(spec.grid_points[g])
        row.update(controller=c, title=names.get(c, c), parameter=spec.parameter)
        row.update(
            stable_up_to=spec.value(s.stable) if good is not None else "",
            unstable_from=spec.value(s.unstable) if bad is not None else "",
            cause=cause,
            criterion=criterion(spec, bad) if bad is not None else "",
            fails_at_s=bad["diverged_at"] if bad is not None and bad["diverged"] else "",
            verdict_stable=good["verdict"] if good is not None else "",
            verdict_unstable=bad["verdict"] if bad is not None else "",
            evidence=(bad if bad is not None else good)["verdict_evidence"],
            seeds_held=seeds,
            confirm_held=confirm,
            note="; ".join(notes),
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
    again = "; ".join(spec.trial_label(k) for k in range(1, spec.trials))
    doc = Summary(f"Margin {spec.name}", spec.description)
    doc.para(
        f"Scenario {spec.scenario.name} ({spec.scenario.duration:g} s); parameter "
        f"`{spec.parameter}` over [{spec.low:g}, {spec.high:g}], {what}; unstable means "
        f"{' or '.join(criteria_text(spec))} (`fail_on`: {', '.join(spec.fail_on)}). One "
        "boundary is assumed in the range, checked at its two ends. ",
        f"Each decisive point (either side of a boundary, or the ends) was run again {again} "
        "(`seeds_held`, `confirm_held`). "
        if spec.trials > 1
        else "",
        f"{len(rows)} runs",
        f" ({reused} of them stored by an earlier invocation)" if reused else "",
        f"; {wall:.1f} s wall for this invocation.",
    )
    doc.table(margins)
    names = distinct_titles(spec.controllers)
    failed = sorted(rows, key=lambda r: (r["value"], r["sample"], r["controller"]))
    doc.failures(
        failed,
        lambda r: (
            f"{names.get(r['controller'], r['controller'])} at {spec.parameter} = {r['value']:g}"
        ),
    )
    return doc.text()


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
    from ...reporting.margin_figure import plot_margins
    from ...reporting.study_pages import write_margin_page

    text = markdown(spec, margins, rows, wall, reused)
    paths = write_outputs(out_dir, [("margins.csv", rows_to_csv(margins)), ("summary.md", text)])
    if figures:
        folder = os.path.join(out_dir, "figures")
        os.makedirs(folder, exist_ok=True)
        figure = os.path.join(folder, f"margins.{fmt}")
        span = (spec.low, spec.high)
        paths.append(plot_margins(margins, spec.parameter, span, list(spec.grid), figure, fmt, dpi))
    paths.append(write_margin_page(spec, out_dir, figures, fmt))
    return [os.path.relpath(p, out_dir) for p in paths]
