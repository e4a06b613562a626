"""Gain tuning: CMA-ES over a controller's gains on a scenario (optionally robust over campaign
samples, under the gain condition), resumable, with a report; and studies of several tunes
(docs/tuning.md).

    from drake_cable_arm.studies.tune import run_tune_file
    run_tune_file("fair-comparison", "out/fair", workers=2)

Modules: spec (tune files), space (normalised coordinates), search (pycma ask/tell and replay,
the CMA-ES runs, restarts and when each stops), objective, state (on disk: data only, never a
pickle), run (prepare, tune, compare: a kind of study on the one driver, ``studies.driver``),
report (one tune's outputs), study (a study's paired comparison).
"""

import hashlib
import os
import time
from types import SimpleNamespace

from ...controllers import controller_name
from ...errors import ConfigError
from ...files import inside
from .spec import StudySpec, TuneSpec, load_tune_file

__all__ = ["StudySpec", "TuneSpec", "load_tune_file", "run_tune_file"]


def run_tune_file(
    spec_ref,
    out_dir,
    workers=None,
    scheduler=None,
    log=print,
    budget=None,
    first_run_check=False,
    figures=True,
    figure_format="png",
    dpi=None,
):
    """Runs the tune or study ``spec_ref`` (a built-in name or a YAML file) into ``out_dir``:
    every tune checked before anything runs; a study puts each tune in ``out_dir/<controller>``
    and its table in ``out_dir/comparison.md``. ``budget`` replaces every tune's budget (a
    different SPEC for the stored hash). ``first_run_check``: check the integrator on each
    tuned scenario first when its arm or simulator block is new (``loop.first_run``).
    ``figures``: draw each tune's figures/ (False: skipped, as by ``--no-figures``), in
    ``figure_format`` (png, svg or pdf; a png at ``dpi``, None: ``tune_figures.DPI``). Returns the
    TuneResults."""
    from ...reporting.study_pages import write_tune_page
    from ..driver import claimed, make_store, run_study
    from .report import write_outputs
    from .run import TuneStudy, prepare
    from .state import EVALUATIONS
    from .study import write_study

    start = time.perf_counter()
    if figures:
        from ...reporting.figure_style import check_format
        from ...reporting.tune_figures import DPI

        dpi = DPI if dpi is None else dpi
        check_format(figure_format, dpi)
    spec = load_tune_file(spec_ref)
    study = isinstance(spec, StudySpec)
    tunes = spec.tunes if study else [spec]
    if budget is not None:
        from .spec import MAX_BUDGET

        if budget > MAX_BUDGET:
            raise ConfigError(
                f"--budget {budget} is not allowed: at most {MAX_BUDGET} simulations",
                path="--budget",
            )
        for t in tunes:
            t.budget = t.raw["budget"] = budget
    problems = [prepare(t) for t in tunes]  # each with its identity: every input's content
    # A study's tune folder is named by the controller's name (a plain file name), never by
    # its reference, which may be a path.
    folders = [inside(out_dir, controller_name(t.controller)) if study else out_dir for t in tunes]
    for t, problem, folder in zip(tunes, problems, folders):  # another tune, or this one
        make_store(TuneStudy(t, problem), folder).check()  # edited: refused now
    if first_run_check:
        from ...loop.first_run import first_run_check as check

        for problem in problems:
            check(problem.run, log=log)

    def run_tunes():
        results = []
        for t, problem, folder in zip(tunes, problems, folders):
            run = {"workers": workers, "scheduler": scheduler, "log": log}
            results.append(result := run_study(TuneStudy(t, problem), folder, **run))
            write_outputs(result, folder, figures, figure_format, dpi)
            write_tune_page(folder, f"tune {t.controller} on {problem.scenario.name}")
            log(
                f"{t.controller}: objective {result.start_objective:.6g} (start) -> "
                f"{result.best_objective:.6g} (tuned) in {result.wall_time:.0f} s; "
                f"wrote {os.path.join(folder, 'best_gains.yaml')}",
                flush=True,
            )
        return results

    if not study:  # the driver probes the scheduler and locks the tune's folder
        return run_tunes()
    # The study's own store (each tune's folder in it is the driver's): the hash of its tunes'
    # digests and every tune's inputs.
    digest = hashlib.sha256("".join(t.digest() for t in tunes).encode()).hexdigest()
    inputs = {p: d for t in tunes for p, d in t.inputs.items()}
    name, identity = f"study {spec.name}", lambda: (digest, "", inputs)
    own = SimpleNamespace(kind="tune", name=name, table=EVALUATIONS, keys=(), identity=identity)
    with claimed(own, out_dir, scheduler):
        results = run_tunes()
        text = write_study(spec, results, out_dir, time.perf_counter() - start)
        write_tune_page(out_dir, f"tune study {spec.name}")
        log(text, flush=True)
    return results
