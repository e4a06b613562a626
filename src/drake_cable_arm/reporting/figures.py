"""The paper's figures, redrawn from our runs, and the signals the paper does not plot (the
sliding variable s, the TDE estimate H_hat and its error), as docs/results.md lists them; the
layouts and the detail rule are figure_panels'. Each figure's caption (``figure_caption``) is
kept in ``<prefix>_captions.json``; a figure is redrawn only when what it is drawn from
changed; it claims a paper figure only for a scenario with ``paper_table`` set.
"""

import hashlib
import json
import os

import numpy as np

from ..controllers import CONTROLLERS, find_spec
from ..files import atomic_write, read_regular
from ..scenario.schema import FIGURE_KINDS
from .figure_panels import detail_window, draw_overlaid, draw_stacked, fit_panels
from .figure_style import (
    DEFAULT_DPI,
    HEADER_IN,
    ROW_IN,
    WIDTH_IN,
    check_format,
    controller_styles,
    journal_style,
    plt,
    save,
)
from .metrics import clip_windows, window_mask

TITLES = {
    "tracking": "trajectory tracking",
    "errors": "tracking errors",
    "inputs": "control inputs",
    "errors_initial": "tracking errors, initial phase",
    "errors_peak": "tracking errors, peak phase",
    "errors_steady": "tracking errors, steady phase",
    "sliding": "sliding variables s (each controller's own manifold: eqs. 10, 12, 35)",
    "tde_estimate": r"TDE estimates $\hat{H}$ (eqs. 7-8)",
    "tde_error": r"TDE estimation error $H - \hat{H}$ (eqs. 5, 7-8)",
}
assert set(TITLES) == set(FIGURE_KINDS)
PHASES = {
    "errors_initial": "initial_phase",
    "errors_peak": "peak_phase",
    "errors_steady": "steady_phase",
}
WITH_DETAIL = ("tracking", "inputs", "sliding", "tde_estimate", "tde_error")
STACKED = ("inputs", "sliding")  # one row per controller: chattering hides nothing
# What each figure shows, for its caption (figure_caption adds the scenario and the detail).
CAPTIONS = {
    "tracking": "Joint angles q of every controller and the reference q_r (dashed), in degrees.",
    "errors": "Tracking errors e = q_r - q of every controller, in degrees.",
    "inputs": "Motor torque commands tau_m, N m: one row per joint and controller on one "
    "scale per joint, so that no controller's chattering covers another's.",
    "errors_phase": "Tracking errors e = q_r - q, degrees, over the {phase} {a:g}-{b:g} s.",
    "sliding": "Sliding variables s, one row per joint and controller (each controller has its "
    "own manifold and unit: rad/s for s = e_d + ..., rad for eq. 35's s = e + ...).",
    "tde_estimate": "TDE estimates H_hat of eqs. (7)-(8) of every controller, N m.",
    "tde_error": "TDE estimation error H_true - H_hat, N m: H_true = tau_applied - Mbar qdd "
    "(eq. 5) with the plant's true acceleration at each sample, H_hat the controller's "
    "estimate (7)-(8) at the same sample.",
}
DETAIL_RULE = (
    "Right column and grey band: the detail window, {w:.3g} s around the instant where the "
    "controllers differ most (the same rule for every figure: docs/results.md)."
)


def _signal(kind, logs, name=""):
    """(N x n array, axis label with %d for the joint) of ``kind``, or None if not logged."""
    if kind == "tracking":
        return np.rad2deg(logs["q"]), "$q_{%d}$ (deg)"
    if kind == "inputs":
        return logs["tau_m"], r"$\tau_{m,%d}$ (N m)"
    if kind == "sliding":
        unit = getattr(find_spec(name), "sliding_unit", "rad/s")
        return (logs["s"], f"$s_{{%d}}$ ({unit})") if "s" in logs else None
    if kind == "tde_estimate":
        return (logs["H_hat"], r"$\hat{H}_{%d}$ (N m)") if "H_hat" in logs else None
    if kind == "tde_error":
        if "H_hat" not in logs or "H_true" not in logs:
            return None
        return logs["H_true"] - logs["H_hat"], r"$(H - \hat{H})_{%d}$ (N m)"
    return np.rad2deg(logs["q_ref"] - logs["q"]), "$e_{%d}$ (deg)"


def plot_figure(
    kind, runs, path, *, title, metrics=None, window=None, fmt="png", dpi=DEFAULT_DPI, specs=None
):
    """Draws one figure of ``kind`` from ``runs`` ({controller: aligned logs}) into ``path``.

    ``window`` [start, end] limits the time axis (the error phases); ``metrics`` is unused
    (kept for callers); ``specs`` ({name: ControllerSpec}) names and colours controllers that
    are not built-ins (plug-ins). Returns ``path``, or None when no run logged the signal
    (e.g. H_hat of a controller without that output).
    """
    check_format(fmt, dpi)
    with journal_style():  # saving reads the style too (the whole page, svg ids)
        fig = draw_figure(
            kind, runs, title=title, metrics=metrics, window=window, specs=specs, dpi=dpi
        )
        return None if fig is None else save(fig, path, fmt, dpi)


def figure_data(kind, runs):
    """{controller: (N x n array, axis label)} of the runs that logged ``kind``'s signal."""
    data = {name: _signal(kind, logs, name) for name, logs in runs.items()}
    return {name: d for name, d in data.items() if d is not None}


def figure_detail(kind, runs):
    """The detail window [lo, hi] of ``kind`` (the rule of figure_panels), or None."""
    data = figure_data(kind, runs)
    if kind not in WITH_DETAIL or not data or (len(data) < 2 and kind not in STACKED):
        return None
    first = runs[next(iter(data))]
    reference = [np.rad2deg(first["q_ref"])] if kind == "tracking" else []  # drawn with them
    joints = range(first["q"].shape[1])
    curves = [[y[:, i] for y, _ in data.values()] + [r[:, i] for r in reference] for i in joints]
    return detail_window(first["t"], curves)


def draw_figure(kind, runs, *, title, metrics=None, window=None, specs=None, dpi=None):
    """The matplotlib Figure of ``plot_figure`` (the caller closes it), or None; ``dpi``: the
    resolution it will be saved at, if known (its texts are then measured for the layout at
    that resolution, and the saving reuses those measures)."""
    data = figure_data(kind, runs)
    if not data:
        return None
    first = runs[next(iter(data))]
    t, n = first["t"], first["q"].shape[1]
    mask = np.ones_like(t, dtype=bool) if window is None else window_mask(t, *window)
    styles = controller_styles(list(data), {**CONTROLLERS, **(specs or {})})
    detail = figure_detail(kind, runs) if window is None else None
    stacked = kind in STACKED
    rows = n * len(data) if stacked else n
    with journal_style():
        row_in = ROW_IN * (0.62 if stacked else 1.0)
        fig = plt.figure(figsize=(WIDTH_IN, HEADER_IN + row_in * rows), dpi=dpi)
        if stacked:
            main = draw_stacked(fig, t, mask, data, styles, n, detail)
        else:
            main = draw_overlaid(fig, t, mask, data, styles, first, kind, detail)
        main[-1].set_xlabel("time $t$ (s)")
        main[0].set_xlim(t[mask][0], t[mask][-1])
        # Above the panels, outside the data: one legend for every row, under the title.
        handles, labels = [], []
        for ax in main:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
        legend = fig.legend(
            handles,
            labels,
            loc="upper center",
            ncol=2,
            title=title,
            title_fontsize=9,
            handlelength=2.6,
            columnspacing=2.0,
        )
        fit_panels(fig, main, legend)  # no layout engine: the figure is drawn once, saved
    return fig


def figure_caption(scenario, kind, detail=None, window=None):
    """What a figure shows, in words (the caption index and the study page use it)."""
    if kind in PHASES:
        phase = PHASES[kind].replace("_", " ")
        text = CAPTIONS["errors_phase"].format(phase=phase, a=window[0], b=window[1])
    else:
        text = CAPTIONS[kind]
    text = f"{scenario.name} ({scenario.description}). {text}"
    if detail is not None:
        text += " " + DETAIL_RULE.format(w=detail[1] - detail[0])
        text += f" Here {detail[0]:.4g}-{detail[1]:.4g} s."
    return text


def figure_title(scenario, kind, number, run_duration, window=None):
    """The figure's title: scenario and kind; the paper figure only for a paper scenario; a
    shortened run and a cut phase window said as such."""
    title = f"{scenario.name}: {TITLES[kind]}"
    if number and scenario.paper_table:
        title += f" (cf. paper Fig. {number})"
    shortened = run_duration < scenario.duration - 1e-9
    if window is not None:
        cut = clip_windows([window], run_duration)[0]
        if list(cut) != list(window):
            title += (
                f"\nwindow {window[0]:g}-{window[1]:g} s cut to {cut[0]:g}-{cut[1]:g} s: "
                f"run shortened to {run_duration:g} of {scenario.duration:g} s"
            )
    elif shortened:
        title += f"\nrun shortened to {run_duration:g} of {scenario.duration:g} s"
    return title


def figure_path(scenario, spec, out_dir, fmt="png"):
    number = f"fig{spec.number}_" if spec.number and scenario.paper_table else ""
    return os.path.join(out_dir, f"{scenario.figure_prefix}_{number}{spec.kind}.{fmt}")


def captions_path(scenario, out_dir):
    """The caption file of ``scenario``'s figures in ``out_dir``."""
    return os.path.join(out_dir, f"{scenario.figure_prefix}_captions.json")


def scenario_figures(scenario, runs, out_dir, *, fmt="png", dpi=DEFAULT_DPI, specs=None):
    """All figures the scenario lists, from ``runs`` ({controller: aligned logs}): a list of
    {path, file, kind, title, caption, key, drawn} (a figure of a signal no run logged is
    skipped). ``specs``: as in plot_figure.

    A figure whose inputs (its data, title, window, format and the figure code) are those it
    was drawn from is not redrawn; ``<prefix>_captions.json`` beside the figures records each
    figure's caption and that key."""
    check_format(fmt, dpi)
    os.makedirs(out_dir, exist_ok=True)
    run_duration = float(next(iter(runs.values()))["t"][-1])
    written = _captions_text(scenario, out_dir)
    previous = _read_captions(written)
    entries = []
    for spec in scenario.figures:
        window = None
        if spec.kind in PHASES:
            window = list(getattr(scenario.metrics, PHASES[spec.kind]))
        title = figure_title(scenario, spec.kind, spec.number, run_duration, window)
        shown = clip_windows([window], run_duration)[0] if window is not None else None
        data = figure_data(spec.kind, runs)
        if not data:
            continue
        path = figure_path(scenario, spec, out_dir, fmt)
        key = _figure_key(spec.kind, runs, data, title, shown, fmt, dpi, specs)
        detail = figure_detail(spec.kind, runs) if shown is None else None
        caption = figure_caption(scenario, spec.kind, detail, shown)
        old = previous.get(os.path.basename(path), {})
        drawn = not (old.get("key") == key and os.path.isfile(path))
        if drawn:
            plot_figure(spec.kind, runs, path, title=title, window=shown, fmt=fmt, dpi=dpi,
                        specs=specs)  # fmt: skip
        entries.append(dict(path=path, file=os.path.basename(path), kind=spec.kind,
                            title=title, caption=caption, key=key, drawn=drawn))  # fmt: skip
    record = [{k: e[k] for k in ("file", "kind", "title", "caption", "key")} for e in entries]
    text = json.dumps({"scenario": scenario.name, "figures": record}, indent=1)
    if written != text:  # unchanged: the file is left as it is
        atomic_write(captions_path(scenario, out_dir), lambda f: f.write(text))
    return entries


def _captions_text(scenario, out_dir):
    try:
        return read_regular(captions_path(scenario, out_dir), "captions").decode("utf-8")
    except (OSError, ValueError):
        return None


def _read_captions(text):
    """{file: entry} of a captions file's ``text`` ({} for none, or a damaged one)."""
    try:
        return {e["file"]: e for e in json.loads(text)["figures"]}
    except (ValueError, KeyError, TypeError):
        return {}


_CODE_DIGEST = []


def _code_digest():
    """A digest of the code that draws a figure (this module, its panels and its style)."""
    if not _CODE_DIGEST:
        digest = hashlib.sha256()
        here = os.path.dirname(os.path.abspath(__file__))
        for name in ("figures.py", "figure_panels.py", "figure_style.py"):
            with open(os.path.join(here, name), "rb") as f:
                digest.update(f.read())
        _CODE_DIGEST.append(digest.hexdigest())
    return _CODE_DIGEST[0]


def _figure_key(kind, runs, data, title, window, fmt, dpi, specs):
    """A digest of everything a figure is drawn from."""
    digest = hashlib.sha256(_code_digest().encode())
    styles = controller_styles(list(data), {**CONTROLLERS, **(specs or {})})
    digest.update(json.dumps([kind, title, window, fmt, float(dpi), styles], default=str).encode())
    for name, (y, label) in data.items():
        logs = runs[name]
        digest.update(f"{name}|{label}".encode())
        for arr in (logs["t"], y, logs["q_ref"] if kind == "tracking" else np.zeros(0)):
            digest.update(np.ascontiguousarray(arr, dtype=float).tobytes())
    return digest.hexdigest()
