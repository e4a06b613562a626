"""The two panel layouts of a run figure and the one rule that picks its detail window
(docs/results.md): overlaid (one row per joint, every controller on it) and stacked (one row
per joint and controller, the rows of one joint on one scale: signals that chatter or whose
manifolds differ), each with a detail column; ``detail_window``: a window of
``DETAIL_FRACTION`` of the run within [``DETAIL_MIN_SAMPLES``, ``DETAIL_MAX_SAMPLES``] samples
where the smoothed (``SMOOTH_SAMPLES``) curves differ most (one curve: vary most).
"""

import numpy as np

from .figure_style import REFERENCE_STYLE
from .metrics import window_mask

DETAIL_FRACTION = 0.02
DETAIL_MIN_SAMPLES = 50
DETAIL_MAX_SAMPLES = 100  # 0.1 s at 1 kHz
SMOOTH_SAMPLES = 25


def _running_mean(x, width):
    width = max(1, min(width, x.shape[0]))
    box = np.ones(width) / width
    return np.column_stack([np.convolve(c, box, mode="same") for c in x.T])


def detail_window(t, per_joint_curves):
    """[lo, hi] of the detail rule; ``per_joint_curves`` is, per joint, the list of (N,)
    curves to compare (controllers, and the reference where it is drawn)."""
    score = np.zeros(t.size)
    for curves in per_joint_curves:
        stack = np.column_stack(curves)
        span = float(np.ptp(stack)) or 1.0
        if stack.shape[1] > 1:
            smooth = _running_mean(stack, SMOOTH_SAMPLES)
            score += (smooth.max(axis=1) - smooth.min(axis=1)) / span
        else:
            mean = _running_mean(stack, SMOOTH_SAMPLES)
            var = _running_mean((stack - mean) ** 2, SMOOTH_SAMPLES)
            score += np.sqrt(np.maximum(var[:, 0], 0.0)) / span
    k = int(np.argmax(score))
    h = t[1] - t[0] if t.size > 1 else 1.0
    half = int(round(DETAIL_FRACTION * (t[-1] - t[0]) / (2.0 * h)))
    half = max(min(half, DETAIL_MAX_SAMPLES // 2), DETAIL_MIN_SAMPLES // 2)
    lo, hi = max(0, k - half), min(t.size - 1, k + half)
    return float(t[lo]), float(t[hi])


def draw_overlaid(fig, t, mask, data, styles, first, kind, window):
    """Rows per joint, every controller on each; returns the main axes."""
    n = first["q"].shape[1]
    detail = window is not None
    grid = fig.add_gridspec(n, 2 if detail else 1, width_ratios=[3, 1] if detail else [1])
    main = []
    for i in range(n):  # row by row: each joint's full run, then its detail
        ax = fig.add_subplot(grid[i, 0], sharex=main[0] if main else None)
        main.append(ax)
        unit = ""
        if kind == "tracking":
            ax.plot(t[mask], np.rad2deg(first["q_ref"][mask, i]), label="reference $q_r$",
                    **REFERENCE_STYLE)  # fmt: skip
        for name, (y, label_fmt) in data.items():
            label, color, dash = styles[name]
            ax.plot(t[mask], y[mask, i], color=color, ls=dash, label=label)
            unit = label_fmt
        ax.set_ylabel(f"joint {i + 1}\n{unit % (i + 1)}")
        if i < n - 1:
            ax.tick_params(labelbottom=False)
        if detail:
            sub = fig.add_subplot(grid[i, 1])
            sel = window_mask(t, *window)
            if kind == "tracking":
                sub.plot(t[sel], np.rad2deg(first["q_ref"][sel, i]), **REFERENCE_STYLE)
            for name, (y, _) in data.items():
                _, color, dash = styles[name]
                sub.plot(t[sel], y[sel, i], color=color, ls=dash)
            _mark_detail(sub, ax, window, last=i == n - 1, titled=i == 0)
    return main


def draw_stacked(fig, t, mask, data, styles, n, window):
    """Rows per joint and controller (one shared scale per joint); returns the main axes."""
    names = list(data)
    rows = n * len(names)
    detail = window is not None
    grid = fig.add_gridspec(rows, 2 if detail else 1, width_ratios=[3, 1] if detail else [1])
    main, details = [], []
    for i in range(n):
        for c, name in enumerate(names):
            r = i * len(names) + c
            ax = fig.add_subplot(grid[r, 0], sharex=main[0] if main else None)
            y, label_fmt = data[name]
            label, color, dash = styles[name]
            ax.plot(t[mask], y[mask, i], color=color, lw=0.6, label=label)
            ax.set_ylabel(label_fmt % (i + 1), fontsize=7)
            ax.text(0.005, 0.94, f"joint {i + 1}: {label}", transform=ax.transAxes, fontsize=6.5,
                    va="top", ha="left", color=color, zorder=5,
                    bbox=dict(facecolor="white", alpha=0.8, lw=0, pad=1.0))  # fmt: skip
            if r < rows - 1:
                ax.tick_params(labelbottom=False)
            main.append(ax)
            if detail:
                sub = fig.add_subplot(grid[r, 1])
                sel = window_mask(t, *window)
                sub.plot(t[sel], y[sel, i], color=color, lw=0.8, marker=".", ms=1.5)
                _mark_detail(sub, ax, window, last=r == rows - 1, titled=r == 0)
                details.append(sub)
        group = main[i * len(names) :]
        _share_y(group, data, names, i, mask)
        if detail:
            _share_y(details[i * len(names) :], data, names, i, window_mask(t, *window))
    return main


def _share_y(axes, data, names, i, mask):
    """One scale for the rows of joint i (the signals may have different units: only where
    they share one)."""
    units = {data[n][1] for n in names}
    if len(units) != 1:
        return
    lo = min(float(np.min(data[n][0][mask, i])) for n in names)
    hi = max(float(np.max(data[n][0][mask, i])) for n in names)
    pad = 0.05 * (hi - lo or 1.0)
    for ax in axes:
        ax.set_ylim(lo - pad, hi + pad)


def _mark_detail(ax, main_ax, window, last, titled=True):
    lo, hi = window
    ax.set_xlim(lo, hi)
    if titled:
        ax.set_title(f"detail {lo:.4g}-{hi:.4g} s", fontsize=7, pad=2)
    main_ax.axvspan(lo, hi, color="0.85", zorder=0, lw=0)
    if last:
        ax.set_xlabel("time $t$ (s)")
    else:
        ax.tick_params(labelbottom=False)


PAD_IN = 0.04  # between the page's edge and what is drawn on it
GAP_PT = 3.0  # between the texts of neighbouring panels (and the legend), points


def fit_panels(fig, main, legend):
    """Places the panels of a run figure and its ``legend`` on the page without a layout
    engine and without drawing the figure: the extents of the texts around the panels (tick
    labels, axis labels, offsets, the detail title) and of the legend are measured with the
    figure's renderer, and the grid's margins and gaps set from them, so that nothing
    overlaps or leaves the page; the legend sits above the panels, centred under the top edge,
    and the labels of the main column are aligned on one line (as ``align_ylabels`` would,
    without measuring every panel's ticks again for each label). The figure is then drawn
    once, when it is saved."""
    renderer = fig.canvas.get_renderer()
    dpi = fig.dpi
    width, height = fig.get_size_inches()
    details = [ax for ax in fig.axes if ax not in main]
    columns = [main] + ([details] if details else [])
    gap = GAP_PT / 72.0
    # The legend's box PAD_IN under the top edge (it hangs borderaxespad font sizes below its
    # anchor), then the panels' texts.
    hang = legend.borderaxespad * legend.prop.get_size_in_points() / 72.0
    legend.set_bbox_to_anchor((0.5, 1.0 - (PAD_IN - hang) / height), transform=fig.transFigure)
    head = PAD_IN + legend.get_window_extent(renderer).height / dpi + gap
    # A first guess near the outcome, so that the tick labels measured are those drawn (the
    # number of ticks follows the panels' size).
    _place(fig, main, 0.75, 0.12, 0.45 if details else 0.0, 0.42, head + 0.15, 0.08)
    labels = [ax.yaxis.label for ax in main]
    for label in labels:  # measured on their own: the tick labels first
        label.set_visible(False)

    def extents(ax, last):
        """(left, right, bottom, top) inches that ax's texts reach beyond its frame (the
        time axis is labelled on the last row only)."""
        frame = ax.get_window_extent(renderer)
        boxes = [ax.yaxis.get_tightbbox(renderer)]
        if last:
            boxes.append(ax.xaxis.get_tightbbox(renderer))
        if ax.title.get_text():
            boxes.append(ax.title.get_window_extent(renderer))
        boxes = [b for b in boxes if b is not None and b.width > 0]
        return tuple(
            max(0.0, d / dpi)
            for d in (
                frame.x0 - min(b.x0 for b in boxes),
                max(b.x1 for b in boxes) - frame.x1,
                frame.y0 - min(b.y0 for b in boxes),
                max(b.y1 for b in boxes) - frame.y1,
            )
        )

    reach = [[extents(ax, ax is column[-1]) for ax in column] for column in columns]
    for label in labels:
        label.set_visible(True)
    ticks = max(e[0] for e in reach[0])
    pad = main[0].yaxis.labelpad / 72.0
    label_w = max(label.get_window_extent(renderer).width for label in labels) / dpi
    rows_gap = 0.0
    if len(main) > 1:  # what hangs below a row and above the next one
        below = max(e[2] for column in reach for e in column[:-1])
        rows_gap = below + max(e[3] for column in reach for e in column[1:]) + gap
    _place(
        fig,
        main,
        left=PAD_IN + label_w + pad + ticks,
        right=max(e[1] for e in reach[-1]) + PAD_IN,
        between=max(e[0] for e in reach[1]) + max(e[1] for e in reach[0]) + gap if details else 0,
        bottom=max(column[-1][2] for column in reach) + PAD_IN,
        top=head + max(column[0][3] for column in reach),
        rows_gap=rows_gap,
    )
    panel_w = main[0].get_position().width * width
    for ax in main:  # one line for every label, left of the widest tick labels
        ax.yaxis.set_label_coords(-(ticks + pad) / panel_w, 0.5)


def _place(fig, main, left, right, between, bottom, top, rows_gap):
    """Sets the grid of ``main`` to these margins, column gap and row gap (inches) and moves
    every panel to its cell."""
    width, height = fig.get_size_inches()
    grid = main[0].get_subplotspec().get_gridspec()
    nrows, ncols = grid.get_geometry()
    cell_w = (width - left - right - between) / ncols
    cell_h = (height - top - bottom - rows_gap * (nrows - 1)) / nrows
    grid.update(
        left=left / width,
        right=1.0 - right / width,
        bottom=bottom / height,
        top=1.0 - top / height,
        wspace=between / cell_w,
        hspace=rows_gap / cell_h,
    )
    for ax in fig.axes:
        ax.set_position(ax.get_subplotspec().get_position(fig))
