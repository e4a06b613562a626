"""Metric tables: rows per controller and joint, as Markdown and CSV, and the tables that set
ours beside the paper's printed numbers (``reporting.paper``).

A row names its controller twice: ``controller``, the key its files are filed under (what a
script reads from the CSV), and ``title``, its ControllerSpec's title (what a reader sees: the
Markdown shows the title in the ``controller`` column). ``titles`` ({key: title}) gives them;
a key it lacks is looked up (``controllers.controller_title``).
"""

import csv
import io
import math

import numpy as np

from ..controllers import controller_title
from .paper import PAPER_TABLE2, PAPER_TABLE3_CHANGE


def title_of(name, titles=None):
    """The title of the controller ``name``: ``titles[name]`` if given, else its spec's."""
    return (titles or {}).get(name) or controller_title(name)


def distinct_titles(names, titles=None):
    """{name: title} of ``names`` (``titles`` or their specs'), a title two of them share
    followed by the name in parentheses, so that no two controllers read alike."""
    found = {n: title_of(n, titles) for n in names}
    shared = [t for t in found.values() if list(found.values()).count(t) > 1]
    return {n: f"{t} ({n})" if t in shared and t != n else t for n, t in found.items()}


def _fmt(x, digits=4):
    if math.isinf(x):
        return "never"
    return "n/a" if math.isnan(x) else f"{x:.{digits}g}"


def metrics_rows(scenario, runs, config, titles=None):
    """Rows (dicts) of a scenario's metric table, one per controller and joint."""
    rows = []
    for r in runs:
        title = title_of(r.controller, titles)
        for i in range(r.rmse_deg.shape[1]):
            row = {"scenario": scenario, "controller": r.controller, "title": title}
            row["joint"] = i + 1
            for w, (start, end) in enumerate(r.windows):
                row[f"rmse_deg_{start:g}-{end:g}s"] = r.rmse_deg[w, i]
                row[f"max_deg_{start:g}-{end:g}s"] = r.max_deg[w, i]
            row[f"convergence_s_{config.convergence_threshold_deg:g}deg"] = r.convergence_s[i]
            row["tau_rms_Nm"] = r.tau_rms[i]
            row["tau_total_variation_Nm"] = r.tau_tv[i]
            if r.settling_s is not None:
                row[f"settling_s_{config.settling_band_pct:g}pct"] = r.settling_s[i]
                row["overshoot_pct"] = r.overshoot_pct[i]
            rows.append(row)
    return rows


def escape_cell(text):
    """``text`` as one cell of a Markdown pipe table: its ``|`` escaped (``\\|``), so that a
    title holding one does not split its cell (the study pages read it back as ``|``)."""
    return str(text).replace("|", "\\|")


def pipe_table(header, rows):
    """The lines of a Markdown table of ``header`` and ``rows`` of cells, each as ``str``
    gives it with its ``|`` escaped (``escape_cell``)."""
    lines = ["| " + " | ".join(map(escape_cell, cells)) + " |" for cells in [header, *rows]]
    return [lines[0], "|" + "---|" * len(header), *lines[1:]]


def rows_to_markdown(rows):
    """A Markdown table of ``rows`` (a float to 4 digits, ``never`` for inf); where they have
    both ``controller`` and ``title``, the ``controller`` column shows the title (the reader's
    name) and no ``title`` column is drawn."""
    if not rows:
        return ""
    keys = list(rows[0])
    titled = "controller" in keys and "title" in keys
    if titled:
        keys.remove("title")

    def cell(row, k):
        v = row["title"] if titled and k == "controller" else row.get(k, "")
        return _fmt(v) if isinstance(v, float) else v

    return "\n".join(pipe_table(keys, [[cell(row, k) for k in keys] for row in rows]))


def rows_to_csv(rows):
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()}
            )
    return buf.getvalue()


def paper_number(table, kind, controller, joint):
    """The paper's number of ``kind`` (``rmse``, ``max``) for joint ``joint`` (from 1) of
    ``controller``: its Table 2 error (``table2``, deg) or Table 3 change (``table3``, %); NaN
    where it prints none."""
    if joint <= 2 and table == "table2" and controller in PAPER_TABLE2[kind]:
        return PAPER_TABLE2[kind][controller][joint - 1]
    if joint <= 2 and table == "table3" and controller in PAPER_TABLE3_CHANGE["controllers"]:
        return PAPER_TABLE3_CHANGE[kind][joint - 1]
    return math.nan


def paper_table2_rows(runs, titles=None):
    """Ours beside the paper's Table 2 (experiment one): RMSE and max error, 20-40 s."""
    rows = []
    for r in runs:
        if r.controller not in PAPER_TABLE2["rmse"]:
            continue
        for i in range(min(2, r.rmse_deg.shape[1])):
            row = {"controller": r.controller, "title": title_of(r.controller, titles)}
            row["joint"] = i + 1
            for kind in ("rmse", "max"):
                row[f"{kind}_deg_ours"] = float(getattr(r, f"{kind}_deg")[0, i])
                row[f"{kind}_deg_paper"] = paper_number("table2", kind, r.controller, i + 1)
            rows.append(row)
    return rows


def payload_change_rows(runs_without, runs_with, titles=None):
    """Experiment two vs one: % change of RMSE and max error (the paper's Table 3 reports it
    for the proposed controller)."""
    base = {r.controller: r for r in runs_without}
    rows = []
    for r in runs_with:
        if r.controller not in base:
            continue
        b = base[r.controller]
        for i in range(r.rmse_deg.shape[1]):
            row = {"controller": r.controller, "title": title_of(r.controller, titles)}
            row["joint"] = i + 1
            for kind in ("rmse", "max"):
                without, with_ = (getattr(x, f"{kind}_deg")[0, i] for x in (b, r))
                row[f"{kind}_deg_without"] = float(without)
                row[f"{kind}_deg_with"] = float(with_)
                row[f"{kind}_change_pct_ours"] = float(100 * (with_ / without - 1))
            for kind in ("rmse", "max"):
                row[f"{kind}_change_pct_paper"] = paper_number("table3", kind, r.controller, i + 1)
            rows.append(row)
    return rows


def ordering_verdict(runs, window_index=-1, titles=None):
    """Plain-language check of the paper's ordering on these runs: per joint, which controller
    (by title) is most precise (lowest RMSE in the window) and which converges first."""
    lines = []
    names = [title_of(r.controller, titles) for r in runs]
    if not runs:
        return lines
    for i in range(runs[0].rmse_deg.shape[1]):
        rm = [r.rmse_deg[window_index, i] for r in runs]
        ct = [r.convergence_s[i] for r in runs]
        parts = [
            f"most precise {names[int(np.argmin(rm))]}, least precise {names[int(np.argmax(rm))]}"
        ]
        if min(ct) == max(ct):
            parts.append(
                "convergence: a tie ("
                + ("none converges" if math.isinf(ct[0]) else f"all at {ct[0]:g} s")
                + ")"
            )
        else:
            parts.append(
                f"fastest convergence {names[int(np.argmin(ct))]}, "
                f"slowest {names[int(np.argmax(ct))]}"
            )
        lines.append(f"joint {i + 1}: " + "; ".join(parts))
    return lines
