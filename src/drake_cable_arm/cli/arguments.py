"""Argument types shared by the subcommands."""

import argparse
import math


def number(text: str) -> float:
    """``float(text)``, or the argparse error that it is not a number."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _above_zero(text: str) -> float:
    """A number > 0, inf allowed (a caller says the upper end)."""
    x = number(text)
    if not x > 0:  # also nan
        raise argparse.ArgumentTypeError(f"{text} is not allowed: must be > 0")
    return x


def positive(text: str) -> float:
    """A finite number > 0 (argparse type)."""
    x = _above_zero(text)
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text} is not allowed: must be a finite number > 0")
    return x


def number_in(high, unit=""):
    """An argparse type: a number in (0, high] (its message says that range, with ``unit``)."""

    def parse(text):
        x = number(text)
        if not (math.isfinite(x) and 0 < x <= high):
            raise argparse.ArgumentTypeError(
                f"{text} is not allowed: give a number in (0, {high:g}]{' ' + unit if unit else ''}"
            )
        return x

    parse.__name__ = "number"
    return parse


def dpi(text: str) -> float:
    """A resolution in dots per inch, 50 to 1200 (argparse type)."""
    x = positive(text)
    if not 50 <= x <= 1200:
        raise argparse.ArgumentTypeError(f"{text} is not allowed: must be in [50, 1200]")
    return x


def add_figure_options(parser, default_dpi=300):
    """``--figure-format`` and ``--dpi``, for every command that draws figures (``tune``'s
    line figures are at 120 dpi by default)."""
    parser.add_argument(
        "--figure-format",
        choices=("png", "svg", "pdf"),
        default="png",
        help="figure file format (default: png; svg and pdf are vector)",
    )
    parser.add_argument(
        "--dpi",
        type=dpi,
        default=default_dpi,
        help=f"resolution of png figures (default: {default_dpi})",
    )


def controller_list(text: str) -> list:
    """Comma-separated controller names or references (argparse type): a,b,file.py:NAME."""
    items = [item.strip() for item in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"{text!r} has an empty controller name")
    return items


def duration(text: str) -> float:
    """A simulated time in s, > 0 and at most scenario.schema.MAX_DURATION (argparse type)."""
    from ..scenario.schema import MAX_DURATION

    x = _above_zero(text)
    if x > MAX_DURATION:
        raise argparse.ArgumentTypeError(
            f"{text}{' s' if math.isfinite(x) else ''} is not allowed: at most "
            f"{MAX_DURATION:g} s (seconds in (0, {MAX_DURATION:g}], "
            f"{MAX_DURATION / 3600:.3g} h of simulated time; the logs hold every sample in memory)"
        )
    return x


def add_duration(parser, help):
    """``--duration`` (``duration``, default None: the scenario's), with its ``help``."""
    parser.add_argument("--duration", type=duration, default=None, help=help)


def jobs(text: str) -> int:
    """A whole number of processes >= 1 (argparse type)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text} is not allowed: must be >= 1")
    return n


def add_engine_options(parser):
    """``--workers``, ``--scheduler`` and ``--scheduler-timeout``, for every command that runs
    many simulations (campaign, tune, margin); ``engine_of`` reads them back."""
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: one per CPU)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the Dask cluster at tcp://HOST:PORT instead of local processes",
    )
    parser.add_argument(
        "--scheduler-timeout",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help="with --scheduler: how long to wait for the scheduler's answer, for its first "
        "worker, and for a worker after all were lost (default 30)",
    )


def add_study_arguments(parser, spec_help, figures="figures"):
    """SPEC, ``--out`` (re-run to resume), the engine options, ``--no-figures`` and the figure
    options: the command line of a resumable many-run study (campaign, margin);
    ``run_study`` reads them back."""
    parser.add_argument("spec", help=spec_help)
    parser.add_argument(
        "--out", required=True, help="output folder (re-run the same SPEC to resume)"
    )
    add_engine_options(parser)
    parser.add_argument("--no-figures", action="store_true", help=f"skip the {figures}")
    add_figure_options(parser)


def run_study(args, load, run_study_spec) -> int:
    """The ``run`` of a resumable many-run study command (campaign, margin):
    ``run_study_spec(load(SPEC), --out, **options)`` with ``add_study_arguments``'s options
    (the engine's checked first, ConfigError as ``engine_of``; a new arm's integrator is
    checked first); 0 when it ends."""
    from ..files import writable_dir

    workers, scheduler = engine_of(args)
    spec = load(args.spec)
    run_study_spec(
        spec,
        writable_dir(args.out, "--out"),
        workers=workers,
        scheduler=scheduler,
        figures=not args.no_figures,
        figure_format=args.figure_format,
        dpi=args.dpi,
        first_run_check=True,
    )
    return 0


def engine_of(args):
    """(workers, scheduler) of ``add_engine_options``: the worker count (None: one per CPU)
    and the Dask scheduler at ``--scheduler`` with its ``--scheduler-timeout`` (None: local
    processes), probed; ConfigError naming the option for a worker count below 1 or a
    timeout that is not a positive number of seconds."""
    from ..errors import ConfigError

    if args.workers is not None and args.workers < 1:
        raise ConfigError(
            f"--workers {args.workers} is not allowed: must be >= 1", path="--workers"
        )
    timeout = getattr(args, "scheduler_timeout", 30.0)
    if not (isinstance(timeout, (int, float)) and 0 < timeout <= 3600):
        raise ConfigError(
            f"--scheduler-timeout {timeout!r} is not allowed: give seconds in (0, 3600]",
            path="--scheduler-timeout",
        )
    if args.scheduler is None:
        return args.workers, None
    from ..studies.execution_dask import Scheduler

    scheduler = Scheduler(args.scheduler, float(timeout))  # the address's form, at once
    scheduler.probe()  # something must listen there: checked before a study claims its folder
    return args.workers, scheduler
