"""What every study's written answer is made of, built once; each study kind keeps only what
it says: ``Summary`` (a Markdown document), ``paired_rows`` and ``power_note`` (the paired
tests as a reader sees them), ``described``, ``summary_table`` and ``median_cell`` (per group
and metric, ``statistics.describe``), ``write_outputs`` (a folder's files written together,
summary.md last).
"""

import os

from ..errors import FAILURE_CAUSES
from ..files import write_together
from .statistics import ALPHA, _sortable, describe, fmt_interval, fmt_p, stream_seed
from .tables import pipe_table, rows_to_csv, rows_to_markdown, title_of


class Summary:
    """A Markdown document built in order: ``Summary(title, description)``, then its blocks;
    ``text()`` gives it (one newline at its end). ``Summary()`` (no title) builds a block of
    another document: its ``lines``."""

    def __init__(self, title="", description=""):
        self.lines = [f"# {title}", ""] if title else []
        self.para(description)

    def para(self, *parts):
        """A paragraph: ``parts`` joined (empty ones dropped); nothing if all are empty."""
        text = "".join(p for p in parts if p)
        if text:
            self.lines += [text, ""]
        return self

    def section(self, heading, *parts):
        """A ``## heading``, then the paragraph of ``parts`` (if any)."""
        self.lines += [f"## {heading}", ""]
        return self.para(*parts)

    def table(self, rows):
        """A table of ``rows`` (dicts, the first one's keys as the columns)."""
        if rows:
            self.lines += [rows_to_markdown(rows), ""]
        return self

    def grid(self, header, rows):
        """A table of ``header`` and ``rows`` of cells, each written as it is."""
        self.lines += pipe_table(header, rows) + [""]
        return self

    def bullets(self, items, intro=""):
        """A list (after the line ``intro``, if given); nothing if ``items`` is empty."""
        items = list(items)
        if items:
            self.lines += ([intro] if intro else []) + [f"- {i}" for i in items] + [""]
        return self

    def add(self, lines):
        """Lines as they are (a block built elsewhere)."""
        self.lines += list(lines)
        return self

    def failures(self, rows, example):
        """The failed runs of ``rows`` by verified cause (FAILURE_CAUSES, ``loop.failure``):
        per cause that occurred, how many and ``example(row)`` with the message of its first
        run."""
        found = []
        for cause in FAILURE_CAUSES:
            failed = [r for r in rows if r.get("failure") == cause]
            if failed:
                r = failed[0]
                found.append(
                    f"{cause}: {len(failed)} run{'s' if len(failed) > 1 else ''}; e.g. "
                    f"{example(r)}: {r.get('failure_error', '')}"
                )
        if found:
            self.section("Failed runs by verified cause").bullets(found)
        return self

    def text(self):
        return "\n".join(self.lines).rstrip("\n") + "\n"


def paired_rows(paired, names=None, lower="{} lower"):
    """The rows of a paired-comparison table for a reader: ``a - b`` by title (``names``
    {reference: title}, else each one's spec), ``n``, the median difference with its interval,
    p, p Holm and the verdict (``lower`` formatted with the lower one's title)."""
    out = []
    for r in paired:
        a, b = title_of(r["a"], names), title_of(r["b"], names)
        verdict = r["verdict"]
        out.append(
            {
                "metric": r["metric"],
                "a - b": f"{a} - {b}",
                "n": r["n"],
                "median a - b": fmt_interval(r["median_diff"], r["ci_low"], r["ci_high"]),
                "p": fmt_p(r["p_value"]),
                "p Holm": fmt_p(r["p_holm"]),
                "verdict": (
                    lower.format(title_of(verdict, names))
                    if verdict != "none"
                    else "no significant difference"
                ),
            }
        )
    return out


def power_note(paired):
    """A line saying when the sample count is too small for any verdict: the smallest two-sided
    p an exact signed-rank test of n pairs can give is 2 / 2^n, and Holm multiplies the
    smallest p of the file by its number of rows."""
    if not paired:
        return []
    n = min(r["n"] for r in paired)
    smallest = 2.0 / 2.0**n
    if n > 50 or smallest * len(paired) < ALPHA:
        return []
    return [
        f"Too few samples to decide: with n = {n} pairs the smallest p a signed-rank test can "
        f"give is {smallest:.2g}, and Holm over the {len(paired)} rows of paired.csv needs p < "
        f"{ALPHA / len(paired):.2g}; no verdict is possible at this sample count.",
        "",
    ]


def described(runs, metrics, seed, *key):
    """{metric: ``statistics.describe`` of ``runs``' values that did not diverge, seeded by
    ``seed`` and ``key`` and the metric, with the diverged runs counted}."""
    ok = [r for r in runs if not r["diverged"]]
    return {
        m: describe([r[m] for r in ok], stream_seed(seed, *key, m), len(runs) - len(ok))
        for m in metrics
    }


def summary_table(rows, metrics, seed, arms, group=(), column="controller", columns=None):
    """summary.csv's rows: per value of the ``group`` columns (a grid point, in order) and arm
    of ``arms`` (a ``controller`` of ``rows``), the ``described`` statistics of each metric
    (seeded by ``seed``, the point and the arm) after the group columns, ``column`` (the arm)
    and ``metric``. ``columns(runs)`` gives (columns before the statistics, columns after) and
    None for an arm without runs, which is then left out; without ``columns`` such an arm is
    described as one (n = 0)."""
    groups = {}
    for r in rows:
        groups.setdefault((tuple(r.get(g) for g in group), r["controller"]), []).append(r)
    out = []
    for point in sorted({k[0] for k in groups} or {()}, key=_sortable):
        for arm in arms:
            runs = groups.get((point, arm), [])
            before, after = columns(runs) if columns else ({}, {})
            if before is None:
                continue
            for m, stat in described(runs, metrics, seed, *point, arm).items():
                head = {**dict(zip(group, point)), column: arm, "metric": m}
                out.append({**head, **before, **stat, **after})
    return out


def median_cell(entry):
    """A summary row's median with its interval: ``1.21 [1.18, 1.25]``."""
    return fmt_interval(entry["median"], entry["median_ci_low"], entry["median_ci_high"])


def by_arm(summary, group=(), column="controller"):
    """{group values: {arm: {metric: row}}} of ``summary_table`` rows, in their order."""
    out = {}
    for e in summary:
        point = tuple(e.get(g) for g in group)
        out.setdefault(point, {}).setdefault(e[column], {})[e["metric"]] = e
    return out


def write_compared(out_dir, summary, paired, name, text):
    """Writes summary.csv, paired.csv and then ``name``, the Markdown ``text`` (together, see
    ``write_outputs``); returns their paths."""
    csv = [("summary.csv", rows_to_csv(summary)), ("paired.csv", rows_to_csv(paired))]
    return write_outputs(out_dir, csv + [(name, text)])


def write_outputs(out_dir, files):
    """Writes ``files`` ([(name, text)], names relative to ``out_dir``) together, in the given
    order (summary.md last); returns their paths."""
    return write_together(
        [(os.path.join(out_dir, name), lambda f, t=text: f.write(t), False) for name, text in files]
    )
