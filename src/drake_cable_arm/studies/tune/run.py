"""A tune from its SPEC: check everything, evaluate the start, run CMA-ES generation by
generation (each generation's runs in parallel), keep the best, then compare start and best on
held-out samples and on the unmodified scenario.

Budget: a ceiling of ``budget`` simulations per CMA-ES run, the start's included; a candidate
costs one run per robust sample (one run when ``robust.samples`` is 0), a refused candidate
none. A run stops on convergence (``convergence``: pycma's criteria, the plateau rule) or at
(budget - runs per candidate) // (popsize x runs per candidate) generations (``search``).
"""

import os
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...controllers import controller_spec, load_gains
from ...controllers.gains import validate
from ...errors import ConfigError
from ...files import atomic_write
from ...scenario import load_scenario
from ..campaign import make_sample
from ..campaign.spec import make_campaign
from ..driver import run_study
from ..evaluate import RunTask, scenario_text
from ..identity import input_digests, input_files
from .condition import GainFilter
from .objective import candidate_objective, metric_summary
from .optimizer import Candidate, Optimizer
from .outcome import check_outcome, check_search_can_move
from .search import ceiling_generations, search, stop_on_integrator, task_key
from .space import SearchSpace
from .state import EVALUATIONS, TuneState, candidate_rows, uniform


@dataclass
class Problem:
    """A TuneSpec checked and resolved: scenarios, samples, search space, filter."""

    spec: object
    scenario: object  # the tuned scenario (``set`` applied)
    unmodified: object  # the scenario as named, nothing set
    samples: list  # [(sample index, scenario YAML text)]
    held_out: list  # the same for the held-out samples
    space: SearchSpace
    start: dict  # the start gains mapping
    condition: Optional[GainFilter]
    popsize: int
    generations: int
    num_joints: int
    run: object = None  # the RunSpec of the start on the tuned scenario

    def gains(self, mapping):
        """The validated gains object of ``mapping`` (ValueError if a limit is broken)."""
        controller = self.spec.controller
        return validate(controller, load_gains(controller, mapping), self.num_joints)

    def refusal(self, mapping, x=None):
        """Why ``mapping`` may not run ("" if it may)."""
        if x is not None and not self.space.inside(x):
            return "outside the search range"
        try:
            gains = self.gains(mapping)
        except ValueError as err:
            return str(err)
        if self.condition is not None and not self.condition.holds(gains):
            return "gain condition fails"
        return ""

    def candidate(self, x):
        x = np.asarray(x, dtype=float)
        mapping = self.space.mapping(np.clip(x, 0.0, 1.0))
        return Candidate(x, mapping, self.refusal(mapping, x))

    def tasks(self, mapping, columns=None):
        controller = self.spec.controller
        return [RunTask(text, controller, mapping, i, columns) for i, text in self.samples]

    def objective(self, rows):
        weight = self.spec.robust.worst_weight if self.spec.robust.samples else 0.0
        return candidate_objective(rows, self.spec.objective, weight)


def prepare(spec) -> Problem:
    """Every check of a TuneSpec, before anything runs; ValueError naming file and key."""
    where = spec.source + ": " if spec.source else ""
    try:
        controller_spec(spec.controller)
        unmodified = load_scenario(spec.scenario)
        start = load_gains(spec.controller, spec.start, where="start")
    except ValueError as err:
        raise _within(err, spec) from None
    # The samples are a campaign's: the same draws (common random numbers) for every candidate.
    tuning = _campaign(spec, spec.seed, max(1, spec.robust.samples))
    scenario = tuning.scenario
    from ...scenario.run_spec import resolve_run

    try:
        run = resolve_run(scenario, spec.controller, start, gains_field="start")
    except ValueError as err:
        raise _within(err, spec, "start: ") from None
    num_joints = run.num_joints
    start = run.gains_mapping()  # validated: one value per joint
    try:
        space = SearchSpace(spec.search, start, num_joints)
        condition = None
        if spec.gain_condition is not None:
            condition = GainFilter(spec.controller, spec.gain_condition)
    except ConfigError as err:
        raise _within(err, spec) from None
    samples = _samples(tuning, num_joints, spec)
    held_out = []
    if spec.held_out:
        held_out = _samples(
            _campaign(spec, spec.held_out.seed, spec.held_out.samples), num_joints, spec
        )
    popsize = spec.popsize or Optimizer.default_popsize(space.dimension)
    per = spec.runs_per_candidate
    generations = (spec.budget - per) // (popsize * per)
    problem = Problem(
        spec,
        scenario,
        unmodified,
        samples,
        held_out,
        space,
        space.start,
        condition,
        popsize,
        generations,
        num_joints,
        run,
    )
    check_search_can_move(problem, where)
    if generations < 1:
        raise ConfigError(
            f"{where}budget = {spec.budget} is too small: the start and one "
            f"generation of {popsize} candidates x {per} runs need "
            f"{per + popsize * per}",
            path="budget",
            file=spec.source or None,
        )
    return problem


def _within(err, spec, prefix="", field=""):
    """``err`` (a ConfigError, or a plug-in's plain ValueError) as a refusal of the tune file
    ``spec.source``: the file and ``prefix`` before the message, ``field`` before the message
    and the path; its own file (a scenario's, a gains file's) kept where it has one."""
    where = f"{spec.source}: {prefix}" if spec.source else prefix
    if not isinstance(err, ConfigError):
        err = ConfigError(str(err), path=None)
    return err.within(where, field=field, file=err.file or spec.source or None)


def _campaign(spec, seed, samples):
    """The campaign whose samples a tune runs: the SPEC's scenario, set and robust.vary."""
    try:
        return make_campaign(
            spec.scenario,
            set=spec.set,
            controllers=[spec.controller],
            samples=samples,
            seed=seed,
            vary=spec.robust.vary,
            folder=os.path.dirname(spec.source) if spec.source else ".",
        )
    except ConfigError as err:
        robust = "robust." if (err.path or "").startswith("vary") else ""
        raise _within(err, spec, field=robust) from None


def _samples(campaign, num_joints, spec):
    """[(sample index, scenario YAML text)] of every sample (without vary: the scenario)."""
    out = []
    for i in range(campaign.num_samples):
        try:
            sample = make_sample(campaign, i, num_joints)
        except ValueError as err:
            field = getattr(err, "path", None) or ""  # the sample's field: vary.<path>
            path = "robust." + field if field.startswith("vary") else "robust.vary"
            raise ConfigError(
                f"{spec.source}: robust.vary: {err}" if spec.source else f"robust.vary: {err}",
                path=path,
                file=getattr(err, "file", None) or spec.source or None,
            ) from None
        out.append((i, scenario_text(sample.scenario)))
    return out


@dataclass
class TuneResult:
    problem: Problem
    rows: list  # every run of the tune (evaluations.parquet)
    history: list  # per generation: (generation, [objectives])
    start_objective: float
    best_objective: float
    best: dict  # best gains mapping
    comparison: list = field(default_factory=list)  # rows of start/tuned re-evaluated
    traces: dict = field(default_factory=dict)  # {"start"|"tuned": (t, e_deg)}
    wall_time: float = 0.0
    records: list = field(default_factory=list)  # convergence.RunRecord of each CMA-ES run
    best_key: tuple = (0, 0)  # (generation, candidate) of the best gains


def identify(spec, problem):
    """Sets ``spec.inputs``, the SHA-256 of every file the tune reads (its scenario chain,
    URDF and gains files, the plug-in module, a start gains file): part of its digest."""
    spec.inputs = input_digests(
        input_files(spec.scenario, problem.scenario, [spec.controller], [spec.start])
    )


class TuneStudy:
    """A tune as a ``driver.Study``: the start, then CMA-ES generation by generation (each a
    round of tasks), every generation stored whole as its own part (``state``), replayed from
    the parts on a resume."""

    kind = "tune"
    table = EVALUATIONS
    keys = ("restart", "generation", "candidate", "sample")
    infer = False
    total = None  # a generation's line instead of one per run

    def __init__(self, spec, problem):
        self.spec, self.problem = spec, problem
        self.name = f"tune {spec.controller}"
        self.rounds, self.outcome, self.log = None, None, print

    def identity(self):
        return self.spec.digest(), "", self.spec.inputs

    def first_runs(self):
        return [self.problem.run]

    def opened(self, store, done, log):
        spec, problem = self.spec, self.problem
        self.log, self.state = log, TuneState(store)
        self.stored = self.state.stored()
        log(
            f"tune {spec.controller}: {problem.space.dimension} coordinates, popsize "
            f"{problem.popsize}, at most {problem.generations} generations x {problem.popsize} "
            f"candidates x {spec.runs_per_candidate} runs (+ the start), budget {spec.budget}"
            + (f", {spec.restarts} {spec.restart_mode} restarts" if spec.restarts else "")
            + (f"; resuming at generation {self.stored}" if self.stored else ""),
            flush=True,
        )

    def ask(self, done, workers):
        try:
            if self.rounds is None:
                self.rounds = self._rounds()
                return next(self.rounds)
            return self.rounds.send(done)
        except StopIteration as end:
            self.outcome = end.value
            return None

    def _rounds(self):
        problem, state, log = self.problem, self.state, self.log
        total = ceiling_generations(problem) + 1
        if self.stored == 0:
            x0 = problem.space.position(problem.start)
            start = Candidate(x0, problem.start, "")
            keys = {"restart": 0, "generation": 0, "candidate": 0}
            tasks = problem.tasks(problem.start, columns=keys)
            done = yield tasks
            runs = stop_on_integrator([done[task_key(t)] for t in tasks])
            value = problem.objective(runs)
            ok = problem.refusal(problem.start) == ""
            state.save(0, uniform(candidate_rows(0, 0, start, runs, value, ok, 0)))
            log(
                f"[1/{total}] start: objective {value:.6g}"
                + ("" if ok else f" ({problem.refusal(problem.start)}: not eligible as best)"),
                flush=True,
            )
        columns = list(state.generation_rows(0)[0])  # the start's run: every column a row has
        return (yield from search(problem, state, log, max(self.stored, 1), total, columns))

    def progress(self, row):
        return ""  # a line per generation (``search``)

    def write_part(self, store, rows):
        """Nothing: a generation is stored whole, as its part, once its objectives are known
        (``search``); an interrupted one is run again."""

    def report(self, rows, out_dir, session):
        problem = self.problem
        records, reached = self.outcome
        rows = self.state.rows(reached)
        check_outcome(problem, rows)
        result = _result(problem, rows)
        result.records = records
        result.comparison, result.traces = compare(problem, result, session, out_dir, session.log)
        result.wall_time = session.wall
        return result


def tune(
    spec, out_dir, workers=None, scheduler=None, log=print, problem=None, first_run_check=False
) -> TuneResult:
    """Runs (or continues) the tune ``spec`` into ``out_dir``; returns the TuneResult."""
    problem = problem or prepare(spec)
    if not spec.inputs:
        identify(spec, problem)
    return run_study(
        TuneStudy(spec, problem),
        out_dir,
        workers=workers,
        scheduler=scheduler,
        log=log,
        first_run_check=first_run_check,
    )


def _result(problem, rows):
    by_candidate = {}
    for r in rows:
        by_candidate.setdefault((r["generation"], r["candidate"]), r)
    history = {}
    for (g, _), r in sorted(by_candidate.items()):
        history.setdefault(g, []).append(r["objective"])
    start = by_candidate[(0, 0)]
    eligible = [r for r in by_candidate.values() if r["feasible"]] or [start]
    best = min(eligible, key=lambda r: (r["objective"], r["generation"], r["candidate"]))
    mapping = {}
    for k, v in problem.start.items():
        if isinstance(v, list):
            mapping[k] = [float(best[f"gains.{k}[{j}]"]) for j in range(len(v))]
        else:
            mapping[k] = float(best[f"gains.{k}"])
    return TuneResult(
        problem,
        rows,
        sorted(history.items()),
        start["objective"],
        best["objective"],
        mapping,
        best_key=(best["generation"], best["candidate"]),
    )


def compare(problem, result, runner, out_dir, log):
    """Start and tuned gains re-run on the held-out samples and on the unmodified scenario
    (``compare_unmodified``) or else the tuned one without samples (``nominal``); rows in
    ``DIR/comparison.parquet``, error traces from the last."""
    path = os.path.join(out_dir, "comparison.parquet")
    reference = "unmodified" if problem.spec.compare_unmodified else "nominal"
    text = scenario_text(problem.unmodified if reference == "unmodified" else problem.scenario)
    which = {"start": problem.start, "tuned": result.best}
    tasks, labels = [], []
    for name, mapping in which.items():
        for i, sample_text in problem.held_out:
            tasks.append(RunTask(sample_text, problem.spec.controller, mapping, i))
            labels.append((name, "held_out"))
        tasks.append(RunTask(text, problem.spec.controller, mapping, 0, None, True))
        labels.append((name, reference))
    log(
        f"comparing start and tuned: {len(tasks)} runs ({len(problem.held_out)} held-out "
        f"samples and the {reference} scenario each)",
        flush=True,
    )
    rows = runner.map(tasks)
    traces = {}
    table = []
    for (name, where), row in zip(labels, rows):
        if "t" in row:
            traces[name] = (row.pop("t"), row.pop("e_deg"))
        table.append({"gains": name, "set": where, **row})
    atomic_write(
        path, lambda f: pq.write_table(pa.Table.from_pylist(uniform(table)), f), binary=True
    )
    return table, traces


def comparison_summary(problem, comparison):
    """{(gains, set): {"objective": ..., metrics...}} of the comparison rows."""
    out = {}
    for gains in ("start", "tuned"):
        for where in ("held_out", "unmodified", "nominal"):
            rows = [r for r in comparison if r["gains"] == gains and r["set"] == where]
            if rows:
                weight = problem.spec.robust.worst_weight if where == "held_out" else 0.0
                out[(gains, where)] = {
                    "objective": candidate_objective(rows, problem.spec.objective, weight),
                    **metric_summary(rows),
                }
    return out
