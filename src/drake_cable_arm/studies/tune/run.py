"""A tune from its SPEC (docs/tuning.md): check everything, evaluate the start, run CMA-ES
generation by generation (``search``; each generation's runs in parallel, every run a ``Task``
whose RunSpec is resolved here, in the parent), keep the best, then compare start and best on
held-out samples and on the unmodified scenario. A search that cannot move is refused before it
runs; a tune that ends without a feasible candidate stops with one line (``RunStopped``, exit 3)
instead of writing a ``best_gains.yaml`` that fails its own condition.
"""

import os
from collections import Counter
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...controllers import controller_spec, load_gains
from ...controllers.gain_condition import check_gain_condition
from ...controllers.gains import validate
from ...errors import ConfigError, RunStopped
from ...files import atomic_write
from ...scenario import load_scenario, resolve_run
from ..campaign import make_sample
from ..campaign.spec import make_campaign
from ..evaluate import Task
from ..identity import input_digests, input_files
from .objective import candidate_objective, metric_summary
from .search import Candidate, Optimizer, evaluate, plan, search
from .space import SearchSpace
from .state import EVALUATIONS, TuneState, uniform

# Controllers whose paper derives a gain condition, and the check that states it.
CONDITIONS = {"cnftsm_sta": check_gain_condition}
PROBES = (0.0, 0.25, 0.5, 0.75, 1.0)  # positions tried along each searched coordinate


class GainFilter:
    """The gain condition a tune may impose, (21)-(22) for the proposed controller: ``holds``
    when every inequality holds for validated ``gains`` (``controllers.gain_condition``)."""

    def __init__(self, controller, gain_condition, where="gain_condition"):
        if controller not in CONDITIONS:
            raise ConfigError(
                f"{where}: controller {controller} has no gain condition (the paper "
                f"derives (21)-(22) for {', '.join(CONDITIONS)} only): remove it",
                path=where,
            )
        self.check = CONDITIONS[controller]
        self.delta1, self.delta2 = gain_condition.delta1, gain_condition.delta2

    def rows(self, gains):
        return self.check(gains, self.delta1, self.delta2)

    def holds(self, gains):
        return all(r.holds for r in self.rows(gains))


@dataclass
class Problem:
    """A TuneSpec checked and resolved: scenarios, samples, search space, filter."""

    spec: object
    scenario: object  # the tuned scenario (``set`` applied)
    unmodified: object  # the scenario as named, nothing set
    samples: list  # [(sample index, its Scenario)]
    held_out: list  # the same for the held-out samples
    space: SearchSpace  # its ``start``: the start gains mapping
    condition: Optional[GainFilter]
    popsize: int
    run: object  # the RunSpec of the start on the tuned scenario

    @property
    def generations(self):
        """The generations of the first CMA-ES run (``search.plan``: of run r)."""
        per = self.spec.runs_per_candidate
        return (self.spec.budget - per) // (self.popsize * per)

    @property
    def start(self):
        return self.space.start

    @property
    def num_joints(self):
        return self.space.num_joints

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

    def task(self, scenario, mapping, sample=0, columns=None, keep_error=False):
        """The Task of gains ``mapping`` on ``scenario``, its RunSpec resolved here."""
        run = resolve_run(scenario, self.spec.controller, mapping, gains_field="gains")
        return Task(run, sample, columns, keep_error)

    def tasks(self, mapping, columns=None):
        return [self.task(scenario, mapping, i, columns) for i, scenario in self.samples]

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
    try:
        run = resolve_run(tuning.scenario, spec.controller, start, gains_field="start")
    except ValueError as err:
        raise _within(err, spec, "start: ") from None
    n = run.num_joints
    try:
        space = SearchSpace(spec.search, run.gains_mapping(), n)  # validated: one per joint
        condition = None
        if spec.gain_condition is not None:
            condition = GainFilter(spec.controller, spec.gain_condition)
    except ConfigError as err:
        raise _within(err, spec) from None
    samples, held_out = _samples(tuning, n, spec), []
    if spec.held_out:
        held_out = _samples(_campaign(spec, spec.held_out.seed, spec.held_out.samples), n, spec)
    popsize = spec.popsize or Optimizer.default_popsize(space.dimension)
    problem = Problem(
        spec, tuning.scenario, unmodified, samples, held_out, space, condition, popsize, run
    )
    check_search_can_move(problem, where)
    per = spec.runs_per_candidate
    if problem.generations < 1:
        raise ConfigError(
            f"{where}budget = {spec.budget} is too small: the start and one "
            f"generation of {popsize} candidates x {per} runs need "
            f"{per + popsize * per}",
            path="budget",
            file=spec.source or None,
        )
    # The identity: the SHA-256 of every file the tune reads (its scenario chain, URDF and
    # gains files, the plug-in module, a start gains file), part of its digest.
    files = input_files(spec.scenario, problem.scenario, [spec.controller], [spec.start])
    spec.inputs = input_digests(files)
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
    """[(sample index, its Scenario)] of every sample (without vary: the scenario)."""
    try:
        return [
            (i, make_sample(campaign, i, num_joints).scenario) for i in range(campaign.num_samples)
        ]
    except ValueError as err:
        field = getattr(err, "path", None) or ""  # the sample's field: vary.<path>
        raise ConfigError(
            f"{spec.source}: robust.vary: {err}" if spec.source else f"robust.vary: {err}",
            path="robust." + field if field.startswith("vary") else "robust.vary",
            file=getattr(err, "file", None) or spec.source or None,
        ) from None


def check_search_can_move(problem, where=""):
    """ConfigError naming ``search.<field>`` when no value of its range is within the gain's
    limits (every candidate would be refused and "tuned" would be the start)."""
    space = problem.space
    x0 = np.clip(space.position(problem.start), 0.0, 1.0)
    for k, coordinate in enumerate(space.coords):
        reasons = []
        for p in PROBES:
            x = x0.copy()
            x[k] = p
            try:
                problem.gains(space.mapping(x))
                break  # one allowed value: the search can move along it
            except ValueError as err:
                reasons.append(str(err))
        else:
            raise ConfigError(
                f"{where}search.{coordinate.name} = [{coordinate.low:g}, {coordinate.high:g}]: "
                f"no value of the range is allowed ({reasons[0][:120]}), so every candidate "
                "would be refused and the search cannot move: give a range within the limits",
                path=f"search.{coordinate.name}",
            )


def check_outcome(problem, rows):
    """RunStopped when no evaluated candidate is feasible (the start included), or when every
    candidate besides the start was refused: there is no tuned answer to stand by."""
    by_candidate = _by_candidate(rows)
    start = by_candidate.get((0, 0))
    others = [r for key, r in by_candidate.items() if key != (0, 0)]
    if any(r["feasible"] for r in others):
        return
    reasons = Counter(str(r["refused"] or "not feasible")[:80] for r in others)
    summary = "; ".join(f"{n} x {reason}" for reason, n in reasons.most_common(2))
    name = problem.spec.controller
    if start is None or not start["feasible"]:
        why = problem.refusal(problem.start) or "not feasible"
        raise RunStopped(
            f"tune {name}: no candidate is feasible, the start neither ({why[:80]}); "
            f"{len(others)} candidates refused ({summary}): no best_gains.yaml is written; "
            "loosen gain_condition or move the search ranges"
        )
    raise RunStopped(
        f"tune {name}: the search could not move: all {len(others)} candidates were refused "
        f"({summary}); the start is the only feasible gains, so no tuned gains are written"
    )


def _by_candidate(rows):
    """{(generation, candidate): its first row}."""
    out = {}
    for r in rows:
        out.setdefault((r["generation"], r["candidate"]), r)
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
    records: list = field(default_factory=list)  # search.RunRecord of each CMA-ES run
    best_key: tuple = (0, 0)  # (generation, candidate) of the best gains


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
        total = sum(p[3] for p in plan(problem)) + 1
        if self.stored == 0:
            start = Candidate(problem.space.position(problem.start), problem.start, "")
            why = problem.refusal(problem.start)
            (value,), _ = yield from evaluate(problem, state, 0, 0, [start], feasible=not why)
            log(
                f"[1/{total}] start: objective {value:.6g}"
                + (f" ({why}: not eligible as best)" if why else ""),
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
        records, reached = self.outcome
        rows = self.state.rows(reached)
        check_outcome(self.problem, rows)
        result = _result(self.problem, rows)
        result.records = records
        result.comparison, result.traces = compare(
            self.problem, result, session, out_dir, session.log
        )
        result.wall_time = session.wall
        return result


def _result(problem, rows):
    by_candidate = _by_candidate(rows)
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
    key, history = (best["generation"], best["candidate"]), sorted(history.items())
    start, best_value = start["objective"], best["objective"]
    return TuneResult(problem, rows, history, start, best_value, mapping, best_key=key)


def compare(problem, result, runner, out_dir, log):
    """Start and tuned gains re-run on the held-out samples and on the unmodified scenario
    (``compare_unmodified``) or else the tuned one without samples (``nominal``); rows in
    ``DIR/comparison.parquet``, error traces from the last."""
    reference = "unmodified" if problem.spec.compare_unmodified else "nominal"
    scenario = problem.unmodified if reference == "unmodified" else problem.scenario
    tasks, labels = [], []
    for name, mapping in (("start", problem.start), ("tuned", result.best)):
        for i, sample in problem.held_out:
            tasks.append(problem.task(sample, mapping, i))
            labels.append((name, "held_out"))
        tasks.append(problem.task(scenario, mapping, 0, None, True))
        labels.append((name, reference))
    log(
        f"comparing start and tuned: {len(tasks)} runs ({len(problem.held_out)} held-out "
        f"samples and the {reference} scenario each)",
        flush=True,
    )
    traces, table = {}, []
    for (name, where), row in zip(labels, runner.map(tasks)):
        if "t" in row:
            traces[name] = (row.pop("t"), row.pop("e_deg"))
        table.append({"gains": name, "set": where, **row})
    data = pa.Table.from_pylist(uniform(table))
    path = os.path.join(out_dir, "comparison.parquet")
    atomic_write(path, lambda f: pq.write_table(data, f), binary=True)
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
