"""``drake-cable-arm tune``: CMA-ES gain tuning of one controller, or a study of several."""

from .arguments import jobs


def add_parser(sub, name, common):
    p = sub.add_parser(
        name,
        help="tune a controller's gains with CMA-ES (resumable); "
        "or a study such as fair-comparison",
        **common,
    )
    p.add_argument(
        "spec",
        metavar="SPEC",
        help="a tune or study YAML file, or a built-in study: fair-comparison",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output folder; re-running the same SPEC into it continues the tune",
    )
    p.add_argument(
        "--workers", type=jobs, default=None, help="worker processes (default: one per CPU)"
    )
    p.add_argument(
        "--budget",
        type=jobs,
        default=None,
        help="simulations per tune, replacing the SPEC's (e.g. a shorter study)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the Dask cluster at tcp://HOST:PORT instead of local processes",
    )
    p.add_argument(
        "--scheduler-timeout",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help="with --scheduler: how long to wait for the scheduler's answer, for its first "
        "worker, and for a worker after all were lost (default 30)",
    )
    return p


def run(args) -> int:
    from ..studies.tune import run_tune_file
    from .arguments import scheduler_of

    run_tune_file(
        args.spec, args.out, workers=args.workers, scheduler=scheduler_of(args), budget=args.budget
    )
    return 0
