"""The CMA-ES runs of a tune (docs/tuning.md, "The search", "When a tune stops"):
pycma driven ask/tell, each run stopped by its criteria, what is stored replayed, what is not
run.

pycma draws its samples from a generator of its own (``Optimizer.random``, seeded from the
run's seed) and anything else from NumPy's global one, whose state is kept with the optimiser
and swapped in only while asking and telling: the optimiser is a function of (seed, the
objectives told), so a resume rebuilds it by asking again and telling the stored objectives
(``replay``); nothing of it is saved or unpickled, and it is the same bits whether it ran
through or was resumed, whatever else uses NumPy meanwhile.
"""

import math
import time
from dataclasses import dataclass, field

import cma
import numpy as np

from ...errors import ConfigError, IntegratorFailed
from .objective import REFUSED_COST
from .state import candidate_rows, uniform


@dataclass
class Candidate:
    x: np.ndarray
    mapping: dict  # the gains mapping
    refused: str = ""  # why it is not simulated ("" when it runs)


class Optimizer:
    """CMA-ES from x0 with step ``sigma0`` (both normalised) and ``popsize`` candidates."""

    def __init__(self, x0, sigma0, popsize, seed):
        self.random = np.random.RandomState(int(seed))
        opts = {"seed": int(seed) + 1, "randn": self.random.randn, "popsize": int(popsize)}
        opts.update(verbose=-9, verb_disp=0, verb_log=0, verb_filenameprefix="", CMA_mirrors=0)
        self.rng = np.random.get_state()  # restored as it is by ``_swapped``
        x0 = np.asarray(x0, dtype=float)
        self.es = self._swapped(lambda: cma.CMAEvolutionStrategy(x0, float(sigma0), opts))

    def _swapped(self, step):
        """``step()`` with NumPy's global state the optimiser's (kept for the next step)."""
        saved = np.random.get_state()
        np.random.set_state(self.rng)
        try:
            out = step()
            self.rng = np.random.get_state()
        finally:
            np.random.set_state(saved)
        return out

    @staticmethod
    def default_popsize(dimension):
        return int(4 + 3 * np.log(dimension))

    @property
    def sigma(self):
        """The overall step size (normalised coordinates)."""
        return float(self.es.sigma)

    def ask(self, make, max_tries):
        """``popsize`` Candidates; ``make(x) -> Candidate`` says whether x is refused (then it
        is redrawn, up to ``max_tries`` times, and else kept refused)."""

        def draw():
            out = []
            while len(out) < self.es.popsize:
                for _ in range(max_tries):
                    candidate = make(self.es.ask(1)[0])
                    if not candidate.refused:
                        break
                out.append(candidate)
            return out

        return self._swapped(draw)

    def tell(self, candidates, objectives):
        self._swapped(lambda: self.es.tell([c.x for c in candidates], list(objectives)))

    def replay(self, make, max_tries, xs, objectives, where):
        """Asks again and tells the stored ``objectives``: the asked points must be ``xs``,
        bit for bit (ValueError naming ``where`` otherwise); returns the Candidates."""
        candidates = self.ask(make, max_tries)
        asked, stored = np.array([c.x for c in candidates]), np.asarray(xs, dtype=float)
        if asked.shape != stored.shape or not np.array_equal(asked, stored):
            raise ConfigError(
                f"{where} does not replay: its candidates are not the ones the SPEC's seed "
                "draws (the folder was changed, or written by another version): empty it",
                path=None,
                file=where,
            )
        self.tell(candidates, objectives)
        return candidates


@dataclass
class RunRecord:
    """One CMA-ES run of a tune: its settings, its generations (rows of ``convergence.csv``:
    restart, generation, restart_generation, simulations, best, median, sigma, popsize), why
    it stopped."""

    restart: int
    popsize: int
    seed: int
    ceiling: int  # generations the budget allows
    generations: list = field(default_factory=list)
    stopped: str = ""
    best: float = math.inf
    best_key: tuple = None  # (generation, candidate) of its best feasible candidate
    best_x: np.ndarray = None

    def add(self, generation, simulations, values, feasible, candidates, optimizer, stop):
        """Records one generation (``values`` its candidates' objectives, of which the
        ``feasible`` ones may be the best) and why the run stops after it ("": go on)."""
        for k, (v, ok) in enumerate(zip(values, feasible)):
            if ok and v < self.best:
                self.best, self.best_key, self.best_x = v, (generation, k + 1), candidates[k].x
        previous = self.generations[-1]["best"] if self.generations else math.inf
        eligible = [v for v, ok in zip(values, feasible) if ok]
        row = dict(restart=self.restart, generation=generation)
        row.update(restart_generation=len(self.generations) + 1, simulations=simulations)
        row.update(best=min([previous] + eligible), median=float(np.median(values)))
        self.generations.append(dict(row, sigma=optimizer.sigma, popsize=self.popsize))
        reasons = {str(k): v for k, v in optimizer.es.stop().items()}  # pycma's criteria met
        bests = [g["best"] for g in self.generations]
        self.stopped = (
            "pycma " + ", ".join(f"{k} ({_short(v)})" for k, v in sorted(reasons.items()))
            if reasons
            else plateau(bests, stop.plateau_generations, stop.plateau_tolerance)
            or (
                f"budget (the ceiling of {self.ceiling} generations was reached)"
                if len(self.generations) >= self.ceiling
                else ""
            )
        )


def plateau(bests, generations, tolerance):
    """The plateau rule on ``bests`` (the run's best objective after each generation): a
    reason (text) when the best improved by less than ``tolerance`` x |best| over the last
    ``generations`` generations, else ""."""
    if generations <= 0 or len(bests) <= generations:
        return ""
    before, now = bests[-1 - generations], bests[-1]
    if not (math.isfinite(before) and math.isfinite(now)) or before - now > tolerance * abs(before):
        return ""
    share = (before - now) / abs(before) if before else 0.0
    return (
        f"plateau (the best improved by {100 * share:.2g} % over the last {generations} "
        f"generations, less than {100 * tolerance:g} %)"
    )


def _short(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def plan(problem):
    """[(restart, popsize, seed, generation ceiling)] of every run the SPEC allows: run r has
    popsize x 2^r (``ipop``) or popsize (``seeds``) and seed + r, and up to (budget - runs per
    candidate) // (popsize_r x runs per candidate) generations."""
    spec, per = problem.spec, problem.spec.runs_per_candidate
    out = []
    for r in range(spec.restarts + 1):
        popsize = problem.popsize * (2**r if spec.restart_mode == "ipop" else 1)
        ceiling = (spec.budget - per) // (popsize * per)
        if ceiling >= 1:
            out.append((r, popsize, spec.seed + r, ceiling))
    return out


def search(problem, state, log, stored, total, columns):
    """Runs (or replays: generations below ``stored``, from the TuneState ``state``) every
    CMA-ES run of ``problem``: a generator that yields the tasks of each generation to run
    (``TuneStudy.ask``) and is sent back {key: row} of the rows done; returns (the RunRecords,
    the generations reached). ``total``: the ceiling of generations, the start's included (for
    the log); ``columns``: the columns of every part."""
    spec = problem.spec
    x0 = problem.space.position(problem.start)
    records, generation, simulations = [], 1, spec.runs_per_candidate
    for restart, popsize, seed, ceiling in plan(problem):
        optimizer = Optimizer(x0, spec.sigma0, popsize, seed)
        record = RunRecord(restart, popsize, seed, ceiling)
        while not record.stopped:
            t0 = time.perf_counter()
            if generation < stored:
                rows = state.generation_rows(generation)
                firsts = {r["candidate"]: r for r in reversed(rows)}  # each one's first row
                firsts = [firsts[k] for k in sorted(firsts)]
                if any(r.get("restart", 0) != restart for r in firsts):
                    raise ConfigError(
                        f"{state.part(generation)} belongs to another CMA-ES run: the folder "
                        "was changed: empty it",
                        path=None,
                        file=state.part(generation),
                    )
                xs = [[r[f"x{k}"] for k in range(problem.space.dimension)] for r in firsts]
                values = [r["objective"] for r in firsts]
                candidates = optimizer.replay(
                    problem.candidate, spec.max_tries, xs, values, state.part(generation)
                )
                ran = sum(1 for r in rows if r["sample"] >= 0)
                feasible = [bool(r["feasible"]) for r in firsts]
            else:
                candidates = optimizer.ask(problem.candidate, spec.max_tries)
                values, ran = yield from evaluate(
                    problem, state, restart, generation, candidates, columns
                )
                optimizer.tell(candidates, values)
                feasible = [not c.refused for c in candidates]
            simulations += ran
            record.add(generation, simulations, values, feasible, candidates, optimizer, spec.stop)
            if generation >= stored:
                log(
                    f"[{generation + 1}/{total}] generation {generation}"
                    + (f" (run {restart}, popsize {popsize})" if spec.restarts else "")
                    + f": best {min(values):.6g}, {ran} runs, "
                    f"{sum(1 for c in candidates if c.refused)} refused, "
                    f"{time.perf_counter() - t0:.1f} s"
                    + (f"; stopped: {record.stopped}" if record.stopped else ""),
                    flush=True,
                )
            generation += 1
        records.append(record)
    return records, generation


def evaluate(problem, state, restart, generation, candidates, columns=None, feasible=None):
    """Runs one generation's ``candidates`` (from 1; the start alone: 0) as ``search`` does,
    stores its part and returns (the objectives, the runs made)."""
    first, keys = int(generation > 0), {"restart": restart, "generation": generation}
    tasks = [
        t
        for k, c in enumerate(candidates, first)
        if not c.refused
        for t in problem.tasks(c.mapping, dict(keys, candidate=k))
    ]
    done = yield tasks
    results = iter(stop_on_integrator([done[task_key(t)] for t in tasks]))
    rows, values = [], []
    for k, c in enumerate(candidates, first):
        runs = [] if c.refused else [next(results) for _ in problem.samples]
        values.append(REFUSED_COST if c.refused else problem.objective(runs))
        ok = not c.refused if feasible is None else feasible
        rows += candidate_rows(generation, k, c, runs, values[-1], ok, restart)
    state.save(generation, uniform(rows, columns))
    return values, len(tasks)


def task_key(task):
    """A tune task's key in its store: (restart, generation, candidate, sample)."""
    c = task.columns
    return c["restart"], c["generation"], c["candidate"], task.sample


def stop_on_integrator(rows):
    """``rows``, unless a run failed by the integrator: no gains fix that, so the tune stops
    with its message (an IntegratorFailed) rather than score it as a bad candidate."""
    for r in rows:
        if r.get("failure") == "integrator":
            raise IntegratorFailed(
                f"tune stopped: a run failed by the integrator, not by its gains (sample "
                f"{r['sample']}, {r['controller']}): {r['failure_error']}",
                time=r["diverged_at"],
            )
    return rows
