"""``drake-cable-arm reproduce``: a study of scenarios x controllers (by default the paper's),
its tables and figures. Interrupted (SIGINT, SIGTERM), it says what was saved; running it
again completes it."""

import argparse

from .arguments import add_duration, add_figure_options, controller_list, jobs


def replicates(text: str) -> int:
    """``studies.replicates.check_replicates`` of a whole number (argparse type)."""
    from ..studies.replicates import MAX_REPLICATES, check_replicates

    try:
        return check_replicates(int(text))
    except ValueError:  # not a whole number, or out of range (ConfigError)
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed: a whole number in the range [1, {MAX_REPLICATES}]"
        ) from None


def add_parser(sub, name, common):
    p = sub.add_parser(
        name,
        help="scenarios x controllers (default: the paper's study), then tables and figures",
        **common,
    )
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument(
        "--scenario",
        nargs="+",
        action="extend",
        default=None,
        metavar="SCENARIO",
        help="built-in names or .yaml files (default: the paper's three scenarios)",
    )
    p.add_argument(
        "--controllers",
        type=controller_list,
        default=None,
        metavar="A,B,...",
        help="comma-separated names or plug-in references (package.module:NAME, "
        "file.py:NAME; default: the built-ins and installed plug-ins)",
    )
    add_duration(p, "simulated time of every run in s (default: each scenario's)")
    p.add_argument(
        "--jobs", type=jobs, default=None, help="parallel processes (default: the number of CPUs)"
    )
    p.add_argument(
        "--replicates",
        type=replicates,
        default=1,
        metavar="N",
        help="runs per scenario and controller with sensor-noise seeds seed, seed + 1, ...: "
        "each metric as median [95 %% bootstrap interval] in <scenario>/replicates.md "
        "(default 1: the single run; a scenario without noise runs once)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument(
        "--csv",
        action="store_true",
        help="also write each run's log as a .csv (units in its header) beside its .npz",
    )
    add_figure_options(p)
    return p


def run(args) -> int:
    from ..controllers import registered
    from ..scenario import PAPER_SCENARIOS
    from ..studies.reproduce import reproduce

    scenarios = args.scenario or PAPER_SCENARIOS
    controllers = args.controllers or list(registered())
    # reproduce() resolves every run once, before --out is made (exit 2 on bad input).
    text = reproduce(
        args.out,
        jobs=args.jobs,
        duration=args.duration,
        figures=not args.no_figures,
        scenarios=scenarios,
        controllers=controllers,
        figure_format=args.figure_format,
        dpi=args.dpi,
        csv=args.csv,
        first_run_check=True,
        replicates=args.replicates,
    )
    print()
    print(text)
    return 0
