"""The figure of a margin study: per controller (and grid point) a bar over the searched range,
stable up to the last stable value, unstable from the first unstable one."""

from .figure_style import DEFAULT_DPI, check_format, controller_styles, save


def plot_margins(margins, parameter, span, grid_keys, path, fmt="png", dpi=DEFAULT_DPI):
    """Writes the figure of ``margins`` (rows of ``studies.margin.report.margin_rows``) over
    ``span`` = (low, high) of ``parameter`` to ``path``; returns the path."""
    check_format(fmt, dpi)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    low, high = span
    fig, ax = plt.subplots(figsize=(7.0, 0.9 + 0.38 * len(margins)))
    labels = []
    for y, m in enumerate(margins):
        c = m["controller"]
        color = controller_styles([c])[c][1] or "0.3"
        stable, unstable = m["stable_up_to"], m["unstable_from"]
        if stable == "" or unstable == "":
            good = (low, high) if unstable == "" else None
            bad = (low, high) if stable == "" else None
        elif stable <= unstable:
            good, bad = (low, stable), (unstable, high)
        else:
            good, bad = (stable, high), (low, unstable)
        if good is not None:
            ax.barh(y, good[1] - good[0], left=good[0], color=color, alpha=0.8, height=0.6)
        if bad is not None:
            ax.barh(
                y,
                bad[1] - bad[0],
                left=bad[0],
                color="0.85",
                hatch="///",
                height=0.6,
                edgecolor="0.5",
            )
        grid = ", ".join(f"{k} {m[k]}" for k in grid_keys)
        labels.append(m.get("title", c) + (f" ({grid})" if grid else ""))
    ax.set_yticks(range(len(margins)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(low, high)
    ax.set_xlabel(parameter)
    ax.set_title(
        f"stability boundary of {parameter}: coloured stable, hatched unstable", fontsize=9
    )
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return save(fig, path, fmt, dpi)
