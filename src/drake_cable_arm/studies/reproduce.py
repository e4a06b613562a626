"""The paper's study from one call: scenarios x controllers (by default the paper's three x every
registered controller; any scenario file and plug-in reference too), then the metric tables
(Markdown and CSV, with the paper's numbers beside ours) and the figures.

A kind of study on the one driver (``driver.run_study``). Interruptible and resumable: SIGINT
or SIGTERM stops it within seconds (``execution.TaskPool``) with every finished run saved (its
npz, and csv if asked) and nothing partial; a re-run into the same folder loads the runs
already saved for the same inputs and simulates only the rest. What is saved is the study
store's (``studies.store``, kind ``reproduce``, shared: one folder may hold several studies'
runs): ``DIR/reproduce.json`` (the identity of the study last
run into the folder: its hash, the SHA-256 of every input file, its canonical text) and
``DIR/runs.parquet/``, one record per saved run (scenario, controller, noise seed, its
``run_key`` and the SHA-256 of each of its files), written after the run's files. A run is
loaded only when its record has the same key and its files the recorded content; anything else
is simulated again.

Noise replicates (``replicates`` > 1): every run again with sensor-noise seeds ``seed + 1``,
``seed + 2``, ... (``replicate_runs``), each its own record (its key holds its seed), saved
under ``DIR/replicates/seed-<seed>/``; ``reporting.replicates`` tabulates them.
"""

import hashlib
import json
import os
import time
from collections.abc import Sequence

from ..controllers import canonical_reference, controller_name, controller_spec, registered
from ..errors import ConfigError
from ..files import check_outputs, writable_dir
from ..loop.records import load_saved_run, output_names
from ..loop.simulate import run_scenario
from ..reporting.figure_style import DEFAULT_DPI, check_format
from ..reporting.figures import scenario_figures
from ..reporting.report import write_study_tables
from ..reporting.study_pages import write_reproduce_page
from ..reporting.tables import distinct_titles
from ..scenario import PAPER_SCENARIOS, load_scenario
from ..scenario.run_spec import resolve_run
from .driver import capped_workers, run_study
from .execution import Interrupted
from .identity import file_digest
from .replicates import (
    check_replicates,
    no_noise_note,
    replicate_dir,
    replicate_runs,
    seed_matters,
    study_identity,
)


def _run(task):
    """One run in a worker, ``task`` = (RunSpec, its folder, csv, replicate): simulate, save its
    logs (the .csv too with ``csv``), return the RunResult."""
    run, out_dir, csv, _ = task
    return run_scenario(run, out_dir=out_dir, out_field="--out", csv=csv)


def _part_name(scenario, controller, replicate=0, seed=0):
    label = f"{scenario}/{controller}" + (f"/seed-{seed}" if replicate else "")
    return "part-" + hashlib.sha256(label.encode()).hexdigest()[:16]


def _record(result, replicate, seed):
    """The record of a run just saved: its key, seed and its files' content."""
    files = [os.path.basename(p) for p in result.paths]
    return {
        "scenario": result.scenario,
        "controller": result.controller,
        "seed": int(seed),
        "replicate": int(replicate),
        "key": result.key,
        "files": json.dumps(files),
        "sha256": json.dumps([file_digest(p) for p in result.paths]),
    }


def _saved(store, run, replicate, out_dir, csv):
    """The RunResult (``skipped``) of replicate ``replicate`` of ``run`` when the store records
    it with the same key (which holds its seed) and its files hold the recorded content; else
    None (it is simulated again)."""
    path = store.part_path(_part_name(run.scenario.name, run.name, replicate, run.seed))
    if not os.path.isfile(path):
        return None
    rows = store.read(path)
    row = rows[0] if len(rows) == 1 else {}
    if row.get("key") != run.key:
        return None
    try:
        held = dict(zip(json.loads(row["files"]), json.loads(row["sha256"])))
    except (TypeError, ValueError):
        return None
    where = replicate_dir(out_dir, run, replicate)
    folder = os.path.join(where, run.scenario.name)
    for name in output_names(run.name, csv):
        if held.get(name) != file_digest(os.path.join(folder, name)):
            return None
    return load_saved_run(where, run.scenario.name, run.name, run.key, csv)


def _plot(task):
    """A scenario's figures in a worker, ``task`` = (scenario reference, {controller: logs},
    folder, controller references, format, dpi): [(path, drawn?)]."""
    scenario_ref, runs, folder, controllers, fmt, dpi = task
    for ref in controllers:  # the worker finds plug-ins by their references, not by names
        controller_spec(ref)
    entries = scenario_figures(load_scenario(scenario_ref), runs, folder, fmt=fmt, dpi=dpi)
    return [(e["path"], e["drawn"]) for e in entries]


def plan_study(scenarios, controllers, duration=None):
    """Checks a study before anything runs and returns ({scenario ref: Scenario}, [controller
    references], made absolute where they name files, {(scenario ref, controller reference):
    RunSpec}): every run resolved once, here.

    Refused (ConfigError): an unknown scenario or controller, two scenarios of one name or two
    controllers filed under one name (their outputs would collide), gains a scenario gives a
    controller that are not valid for it, a duration out of range.
    """
    loaded = {ref: load_scenario(ref) for ref in scenarios}
    _refuse_collisions(loaded, [s.name for s in loaded.values()], "--scenario", "named")
    refs = [canonical_reference(c) for c in controllers]
    _refuse_collisions(controllers, [controller_name(r) for r in refs], "--controllers", "filed as")
    runs = {}
    for ref, scenario in loaded.items():
        for c in refs:
            try:
                runs[ref, c] = resolve_run(scenario, c, duration=duration)
            except ConfigError as err:
                raise err.within(f"scenario {ref}: ") from None
    return loaded, refs, runs


def _refuse_collisions(given, names, field, verb):
    seen = {}
    for ref, name in zip(given, names):
        if name in seen:
            raise ConfigError(
                f"{field} {seen[name]} and {ref} are both {verb} {name!r}: their outputs would "
                "collide",
                path=field,
            )
        seen[name] = ref


def _label(run, replicate):
    return f"{run.scenario.name}/{run.name}" + (f" seed {run.seed}" if replicate else "")


class ReproduceStudy:
    """``reproduce`` as a ``driver.Study``: the runs planned (``plan_study``), one record per
    saved run, its own part (named by the run, stamped with its key) in a shared folder."""

    kind = "reproduce"
    name = "reproduce"
    table = "runs.parquet"
    keys = ("scenario", "controller", "seed")
    shared = True
    stamp_column = "key"
    total = None
    batch_rows = 1  # a run's record as soon as its files are saved
    progress_file = None  # stdout
    worker = staticmethod(_run)

    def __init__(self, scenarios, controllers, runs, tasks, options):
        self.scenarios, self.controllers, self.runs = scenarios, controllers, runs
        self.tasks = tasks
        self.options = options  # duration, replicates, csv, jobs, figures, format, dpi, titles
        self.identity_ = study_identity(
            scenarios, controllers, tasks, options["duration"], options["replicates"]
        )
        # The longest runs first, so that the workers finish together.
        self.longest_first = sorted(tasks, key=lambda task: -task[0].duration)
        self.results = {run.scenario.name: {} for run, _ in tasks}
        self.todo, self.count, self.log = [], 0, print

    def identity(self):
        digest, inputs, canonical = self.identity_
        return digest, canonical, inputs

    def first_runs(self):
        return [self.runs[ref, self.controllers[0]] for ref in self.scenarios]

    def checked(self, store):
        """Before the folder is claimed: every run's outputs and the figures' folder can be
        written; the heading lines."""
        out_dir, options, tasks, log = store.out_dir, self.options, self.tasks, self.log
        for run, i in tasks:
            where = os.path.join(replicate_dir(out_dir, run, i), run.scenario.name)
            check_outputs(where, output_names(run.name, options["csv"]), "--out")
        if options["figures"]:
            writable_dir(os.path.join(out_dir, "figures"), "--out", "--out: the figures' folder")
        jobs = capped_workers(options["jobs"], len(tasks), log, "--jobs")
        replicates = options["replicates"]
        seeds = f" x up to {replicates} noise seeds ({len(tasks)} runs)" if replicates > 1 else ""
        log(
            f"reproduce: {len(self.scenarios)} scenarios x {len(self.controllers)} controllers"
            f"{seeds} on {jobs} process{'es' if jobs > 1 else ''}",
            flush=True,
        )
        for s in self.scenarios.values() if replicates > 1 else ():
            if not seed_matters(s):
                note = no_noise_note(s, ": its runs do not depend on the seed, so it runs once")
                log(note, flush=True)

    def opened(self, store, done, log):
        self.log, self.start, self.out_dir = log, time.perf_counter(), store.out_dir
        csv = self.options["csv"]
        for run, replicate in self.longest_first:
            saved = _saved(store, run, replicate, store.out_dir, csv)
            if saved is None:
                self.todo.append((run, replicate_dir(self.out_dir, run, replicate), csv, replicate))
            else:
                self.finished(replicate, saved)
                row = {"scenario": saved.scenario, "controller": saved.controller}
                log(self.progress(dict(row, replicate=replicate, seed=run.seed)), flush=True)

    def finished(self, replicate, result):
        self.results[result.scenario][result.controller, replicate] = result

    def progress(self, row):
        """The line of a run saved (``row``, its record) or loaded."""
        result = self.results[row["scenario"]][row["controller"], row["replicate"]]
        how = (
            "already saved, loaded"
            if result.skipped
            else f"simulated in {result.wall_time:.2f} s (built in {result.build_time:.2f} s)"
        )
        self.count += 1
        seed = f" (seed {row['seed']})" if row["replicate"] else ""
        return (
            f"[{self.count}/{len(self.tasks)}] {result.scenario} / {result.controller}{seed}: {how}"
        )

    def ask(self, done, workers):
        tasks, self.todo = self.todo or None, []  # every run to do, once
        return tasks

    def record(self, task, result):
        run, _, _, replicate = task
        self.finished(replicate, result)
        return _record(result, replicate, run.seed)  # its line follows once it is stored

    def write_part(self, store, rows):
        for row in rows:
            name = _part_name(row["scenario"], row["controller"], row["replicate"], row["seed"])
            store.write_part([row], name, stamp=row["key"])

    def interrupted(self, err, tasks):
        label = [_label(run, replicate) for run, _, _, replicate in tasks]
        done, missing = [label[i] for i in err.finished], [label[i] for i in err.unfinished]
        loaded = len(self.longest_first) - len(tasks)
        out_dir = self.out_dir
        err.report = (
            f"{len(done)} of {len(tasks)} runs finished"
            f"{f' ({loaded} more already saved, loaded)' if loaded else ''}"
            f" and saved in {out_dir}"
            f"{' (' + ', '.join(done) + ')' if done else ''}; not finished: "
            f"{', '.join(missing)}; nothing partial was left; run the same command again to "
            "complete it"
        )

    def every(self):
        """{scenario name: {controller name: [RunResult per replicate]}} in the given order."""
        names = list(dict.fromkeys(run.name for run, _ in self.tasks))
        counts = max(i for _, i in self.tasks) + 1 if self.tasks else 0
        return {
            scenario: {
                c: [by_c[c, i] for i in range(counts) if (c, i) in by_c]
                for c in names
                if (c, 0) in by_c
            }
            for scenario, by_c in self.results.items()
        }

    def report(self, rows, out_dir, session):
        log, options = session.log, self.options
        skipped = sum(r.skipped for by_c in self.results.values() for r in by_c.values())
        log(
            f"{len(self.tasks)} runs in {time.perf_counter() - self.start:.1f} s wall"
            f"{f' ({skipped} already saved, loaded)' if skipped else ''}",
            flush=True,
        )
        scenarios, every = self.scenarios, self.every()
        titles = options["titles"]
        all_runs = {s: {c: rs[0] for c, rs in by_c.items()} for s, by_c in every.items()}
        seeds = {}
        for run, _ in self.tasks:
            seeds.setdefault(run.scenario.name, set()).add(run.seed)
        replicates = (every, seeds) if options["replicates"] > 1 else None
        text = write_study_tables(scenarios.values(), all_runs, out_dir, titles, replicates)
        if options["figures"]:
            self.figures(session, all_runs, out_dir)
        page = write_reproduce_page(out_dir, list(scenarios.values()), all_runs, titles=titles)
        log(f"study page: {page}", flush=True)
        return text

    def figures(self, session, all_runs, out_dir):
        fig_start = time.perf_counter()
        folder = os.path.join(out_dir, "figures")
        fmt, dpi = self.options["figure_format"], self.options["dpi"]
        tasks = [
            (ref, {c: r.logs for c, r in all_runs[s.name].items()}, folder, self.controllers)
            + (fmt, dpi)
            for ref, s in self.scenarios.items()
        ]
        try:
            plots = session.map(tasks, fn=_plot)
        except Interrupted as err:
            err.report = (
                f"every run is saved in {out_dir} and the tables are written; the figures "
                "are not all made: run the same command again to make them"
            )
            raise
        made = [drawn for ps in plots for _, drawn in ps]
        session.log(
            f"{len(made)} figures in {folder} ({sum(made)} drawn, "
            f"{len(made) - sum(made)} unchanged since they were drawn; "
            f"{time.perf_counter() - fig_start:.1f} s)",
            flush=True,
        )


def reproduce(
    out_dir: str = "results",
    jobs: int | None = None,
    duration: float | None = None,
    figures: bool = True,
    log=print,
    scenarios: Sequence[str] = PAPER_SCENARIOS,
    controllers: Sequence[str] | None = None,
    figure_format: str = "png",
    dpi: float = DEFAULT_DPI,
    csv: bool = False,
    first_run_check: bool = False,
    replicates: int = 1,
) -> str:
    """Runs ``scenarios`` (built-in names or YAML paths; default: the paper's three) x
    ``controllers`` (names or plug-in references; default: the built-ins and the installed
    plug-ins) into ``out_dir`` on ``jobs`` processes (default: one per CPU), then writes the
    tables (the study's ``<scenario>/metrics.md``, each run's ``<controller>.metrics.md`` beside
    its log, ``tables.md``) and figures (``figure_format`` png, svg or pdf; ``dpi`` for png);
    returns tables.md's text.

    ``duration`` shortens every run (s); ``csv`` writes each run's .csv beside its .npz;
    ``first_run_check``: check the integrator of each scenario whose arm or simulator block is
    new (``loop.first_run``; the paper's scenarios are not) before the study runs. Every
    input and output location is checked before anything runs (ValueError);
    SIGINT/SIGTERM raise ``execution.Interrupted`` (see ``run_all``); calling it again with
    the same arguments completes an interrupted study.

    ``replicates``: runs per scenario and controller, with sensor-noise seeds ``seed``,
    ``seed + 1``, ... (``replicate_runs``; replicate 0 is the run of the tables above, saved
    where a single run is; the others under ``replicates/seed-<seed>/``); with more than one,
    each scenario's ``replicates.md`` and ``.csv`` (``reporting.replicates``) give each metric's
    median and the 95 % bootstrap interval of it, and tables.md adds them. A scenario without
    sensor noise runs once. A folder holding fewer replicates of the same study is completed.
    """
    start = time.perf_counter()
    check_format(figure_format, dpi)
    check_replicates(replicates)
    scenarios, controllers, runs = plan_study(
        scenarios, list(registered()) if controllers is None else list(controllers), duration
    )
    tasks = replicate_runs(runs.values(), replicates)
    for run in runs.values():
        for note in run.notes:
            log(f"note: {run.scenario.name} / {run.name}: {note}", flush=True)
    if out_dir is None:
        raise ConfigError(
            "--out is required: the folder the study's runs are saved in", path="--out"
        )
    writable_dir(out_dir, "--out")
    options = {"duration": duration, "replicates": replicates, "csv": csv, "jobs": jobs}
    options.update(figures=figures, figure_format=figure_format, dpi=dpi)
    # Every table names a controller by its title.
    options["titles"] = distinct_titles(
        [run.name for run in runs.values()], {run.name: run.title for run in runs.values()}
    )
    study = ReproduceStudy(scenarios, controllers, runs, tasks, options)
    study.log = log
    workers = capped_workers(jobs, len(tasks))
    text = run_study(study, out_dir, workers=workers, log=log, first_run_check=first_run_check)
    log(f"reproduce finished in {time.perf_counter() - start:.1f} s", flush=True)
    return text
