"""The CMA-ES runs of a tune, generation by generation, each stopped by its criteria
(``convergence``), with optional restarts; what is stored is replayed, what is not is run.

Run r (0 .. restarts) starts from the start gains with ``sigma0``; restart_mode ``ipop`` gives
it popsize x 2^r and seed + r, ``seeds`` the same popsize and seed + r. Each run may use up to
``budget`` simulations: (budget - runs per candidate) // (popsize_r x runs per candidate)
generations. Generations are numbered across the runs (generation 0: the start), one
``evaluations.parquet`` part each.
"""

import time

from ...errors import ConfigError, IntegratorFailed
from .convergence import RunRecord, generation_row, stop_reason
from .objective import REFUSED_COST
from .optimizer import Optimizer
from .state import candidate_rows, uniform


def plan(problem):
    """[(restart, popsize, seed, generation ceiling)] of every run the SPEC allows."""
    spec = problem.spec
    per = spec.runs_per_candidate
    out = []
    for r in range(spec.restarts + 1):
        popsize = problem.popsize * (2**r if spec.restart_mode == "ipop" else 1)
        ceiling = (spec.budget - per) // (popsize * per)
        if ceiling >= 1:
            out.append((r, popsize, spec.seed + r, ceiling))
    return out


def ceiling_generations(problem):
    return sum(p[3] for p in plan(problem))


def _candidates_of(rows):
    """{candidate index: first row} of one generation's rows, in order."""
    out = {}
    for r in rows:
        out.setdefault(r["candidate"], r)
    return [out[k] for k in sorted(out)]


def search(problem, state, log, stored, total, columns):
    """Runs (or replays) every CMA-ES run of ``problem``: a generator that yields the tasks of
    each generation to run (``TuneStudy.ask``) and is sent back {key: row} of the rows done;
    returns (the RunRecords, the generations reached).

    Args:
        state: the TuneState; generations below ``stored`` are replayed from it.
        log: progress lines.
        total: the ceiling of generations over all runs, the start's included (for the log).
        columns: the columns of every part.
    """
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
                firsts = _candidates_of(rows)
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
                keys = {"restart": restart, "generation": generation}
                tasks = [
                    t
                    for k, c in enumerate(candidates)
                    if not c.refused
                    for t in problem.tasks(c.mapping, columns=dict(keys, candidate=k + 1))
                ]
                done = yield tasks
                results = iter(stop_on_integrator([done[task_key(t)] for t in tasks]))
                rows, values = [], []
                for k, c in enumerate(candidates):
                    runs = [] if c.refused else [next(results) for _ in problem.samples]
                    value = REFUSED_COST if c.refused else problem.objective(runs)
                    values.append(value)
                    rows += candidate_rows(
                        generation, k + 1, c, runs, value, not c.refused, restart
                    )
                optimizer.tell(candidates, values)
                state.save(generation, uniform(rows, columns))
                ran = len(tasks)
                feasible = [not c.refused for c in candidates]
            simulations += ran
            row = generation_row(record, generation, simulations, values, feasible, optimizer.sigma)
            for k, (v, ok) in enumerate(zip(values, feasible)):
                if ok and v < record.best:
                    record.best, record.best_key = v, (generation, k + 1)
                    record.best_x = candidates[k].x
            record.generations.append(row)
            record.stopped = stop_reason(record, optimizer, spec.stop)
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
