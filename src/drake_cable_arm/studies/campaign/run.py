"""A campaign as a study kind (``driver.Study``): every sample drawn and checked, each run
resolved here, the missing runs asked for once; the driver claims the folder, runs and stores
them; the report is the summary."""

import os

from ...errors import FAILURE_CAUSES
from ...files import atomic_write
from ...reporting.stability import Verdict
from ..driver import run_study
from ..evaluate import Task, first_columns, metric_columns, scenario_text
from ..identity import inputs_comment
from ..store import schema_of
from .sampling import columns, make_sample


def plan(campaign):
    """Every sample of ``campaign``, drawn and checked (ValueError naming the first bad one)."""
    return [make_sample(campaign, i) for i in range(campaign.num_samples)]


def _schema(samples):
    """The schema of every part: a row's columns, the samples' varied and gridded ones."""
    template = columns(samples[0].values) if samples else {}
    n = max([r.num_joints for s in samples for r in s.runs.values()] or [1])
    windows = max([len(s.scenario.metrics.windows) for s in samples] or [1])
    probe = {
        **first_columns(0, "", template),
        **metric_columns(None, windows, n),
        **Verdict("bounded").columns(),
        "wall_time": 0.0,
        "build_time": 0.0,
    }
    return schema_of([probe] + [columns(s.values) for s in samples])


class CampaignStudy:
    """``campaign`` as a ``driver.Study``: its samples planned (drawn, checked, resolved)."""

    kind = "campaign"
    table = "runs.parquet"
    keys = ("sample", "controller")

    def __init__(self, campaign, figures=True, figure_format="png", dpi=300):
        self.campaign = campaign
        self.name = campaign.name
        self.samples = plan(campaign)  # every draw checked before anything is written
        self.total = campaign.num_samples * len(campaign.controllers)
        rank = {c: k for k, c in enumerate(campaign.controllers)}
        self.order = lambda row: (row["sample"], rank.get(row["controller"], len(rank)))
        self.figures = (figures, figure_format, dpi)
        self.schema = _schema(self.samples)
        self.expected = {(s.index, c) for s in self.samples for c in campaign.controllers}

    def identity(self):
        c = self.campaign
        return c.hash(), c.canonical(), c.inputs

    def first_runs(self):
        from ...scenario import resolve_run

        return [resolve_run(self.campaign.scenario, self.campaign.controllers[0])]

    def opened(self, store, done, log):
        c, out_dir = self.campaign, store.out_dir
        write_samples(c, self.samples, out_dir, log)
        log(
            f"campaign {c.name} ({c.hash()}): {c.num_samples} samples x "
            f"{len(c.controllers)} controllers = {self.total} runs"
            + (f"; {len(done)} already in {out_dir}, resuming" if done else ""),
            flush=True,
        )

    def ask(self, done, workers):
        tasks = [
            Task(s.runs[c], s.index, columns(s.values))
            for s in self.samples
            for c in self.campaign.controllers
            if (s.index, c) not in done
        ]
        return tasks or None

    def progress(self, row):
        if not row["diverged"]:
            return ""
        return f"  ({row['failure'] or 'diverged'}: sample {row['sample']} {row['controller']})"

    def report(self, rows, out_dir, session):
        from .summary import write_summary

        log, (figures, figure_format, dpi) = session.log, self.figures
        if figures is not None:
            paths = write_summary(
                self.campaign, rows, out_dir, figures=figures, figure_format=figure_format, dpi=dpi
            )
            written = ", ".join(os.path.relpath(p, out_dir) for p in paths)
            log(f"wrote {written} in {out_dir}", flush=True)
        failed = {c: sum(r.get("failure") == c for r in rows) for c in FAILURE_CAUSES}
        if any(failed.values()):
            log(
                "failed runs by verified cause: "
                + ", ".join(f"{c} {k}" for c, k in failed.items() if k)
                + " (summary.md gives an example of each)",
                flush=True,
            )
        log(f"campaign {self.name}: {len(rows)} runs in {session.wall:.1f} s wall", flush=True)
        return rows


def run_campaign(campaign, out_dir, *, figures=True, figure_format="png", dpi=300, **run):
    """Runs ``campaign`` into ``out_dir`` (resuming what is there); returns the rows. Figures
    as ``figure_format`` (png, svg, pdf) at ``dpi``; ``run``: ``driver.run_study``'s
    ``workers``, ``scheduler``, ``log`` and ``first_run_check`` (the integrator checked on the
    base scenario first when its arm or simulator block is new, ``loop.first_run``)."""
    return run_study(CampaignStudy(campaign, figures, figure_format, dpi), out_dir, **run)


def write_samples(campaign, samples, out_dir, log):
    """``samples/<i>.yaml``: each sample's scenario, headed by its inputs' SHA-256 (rewritten
    when it differs from the plan)."""
    folder = os.path.join(out_dir, "samples")
    os.makedirs(folder, exist_ok=True)
    rewritten = []
    for s in samples:
        text = inputs_comment(s.scenario, campaign.controllers) + scenario_text(s.scenario)
        path = os.path.join(folder, f"{s.index}.yaml")
        if _differs(path, text):
            if os.path.lexists(path):
                rewritten.append(os.path.basename(path))
            atomic_write(path, lambda f, t=text: f.write(t))
    if rewritten:
        log(
            f"rewrote samples/{', samples/'.join(rewritten[:3])}"
            f"{f' and {len(rewritten) - 3} more' if len(rewritten) > 3 else ''}: "
            f"{'they' if len(rewritten) > 1 else 'it'} differed from this campaign's plan "
            "(damaged or edited)",
            flush=True,
        )


def _differs(path, text):
    """True unless ``path`` is a file holding exactly ``text``."""
    if os.path.islink(path) or not os.path.isfile(path):
        return True
    try:
        with open(path, encoding="utf-8") as f:
            return f.read(len(text) + 1) != text
    except (OSError, UnicodeDecodeError):
        return True
