"""The figure of ``identify``: on the held-out part of the log, the measured joint angles and
what the start and the identified models predict, and both models' errors."""

import numpy as np

from .figure_style import DEFAULT_DPI, ROW_IN, WIDTH_IN, save

MODELS = (
    ("start", "start model", "tab:red", "--"),
    ("identified", "identified model", "tab:blue", "-"),
)


def plot_validation(t, measured, predicted, path, dpi=DEFAULT_DPI, fmt="png"):
    """Writes the figure to ``path`` in ``fmt`` (png at ``dpi``, svg or pdf): ``t`` (N,) s,
    ``measured`` (N, n) rad and ``predicted`` {"start": (N, n), "identified": (N, n)} rad
    (NaN between segments)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = measured.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(WIDTH_IN, 0.9 + ROW_IN * n), squeeze=False)
    for i in range(n):
        ax, err = axes[i]
        ax.plot(t, np.degrees(measured[:, i]), color="black", lw=0.8, label="measured")
        for key, label, color, ls in MODELS:
            ax.plot(t, np.degrees(predicted[key][:, i]), color=color, ls=ls, lw=0.9, label=label)
            err.plot(
                t, np.degrees(measured[:, i] - predicted[key][:, i]), color=color, ls=ls, lw=0.8
            )
        ax.set_ylabel(f"q{i + 1}, deg")
        err.set_ylabel("measured - model, deg")
    for ax in axes[-1]:
        ax.set_xlabel("t, s")
    axes[0][0].legend(loc="best", fontsize=7)
    axes[0][0].set_title("held-out log: open-loop segments", fontsize=9)
    axes[0][1].set_title("prediction error", fontsize=9)
    fig.tight_layout()
    return save(fig, path, fmt, dpi)
