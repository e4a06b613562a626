"""``drake-cable-arm campaign``: a Monte Carlo or grid study over a scenario, resumable."""

from ..errors import ConfigError
from .arguments import add_figure_options


def add_parser(sub, name, common):
    from ..studies.campaign.spec import BUILTIN

    p = sub.add_parser(
        name, help="Monte Carlo / grid study: rows in Parquet, summary, figures", **common
    )
    p.add_argument("spec", help=f"campaign: {', '.join(BUILTIN)}, or a .yaml file")
    p.add_argument("--out", required=True, help="output folder (re-run the same SPEC to resume)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the number of CPUs)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        help="run on the Dask cluster at this address (tcp://HOST:PORT)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    add_figure_options(p)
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
    from ..files import writable_dir
    from ..studies.campaign import load_campaign, run_campaign
    from .arguments import scheduler_of

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers} is not allowed: must be >= 1")
    campaign = load_campaign(args.spec)
    out = writable_dir(args.out, "--out")
    run_campaign(
        campaign,
        out,
        workers=args.workers,
        scheduler=scheduler_of(args),
        figures=not args.no_figures,
        figure_format=args.figure_format,
        dpi=args.dpi,
        first_run_check=True,
    )
    return 0
