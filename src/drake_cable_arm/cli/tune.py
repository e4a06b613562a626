"""``drake-cable-arm tune``: CMA-ES gain tuning of one controller, or a study of several."""

from .arguments import add_engine_options, add_figure_options, engine_of, jobs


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
        "--budget",
        type=jobs,
        default=None,
        help="simulations per tune, replacing the SPEC's (e.g. a shorter study)",
    )
    add_engine_options(p)
    p.add_argument("--no-figures", action="store_true", help="skip each tune's figures/")
    add_figure_options(p, default_dpi=120)  # reporting.tune_figures.DPI (not imported for --help)
    return p


def run(args) -> int:
    from ..studies.tune import run_tune_file

    workers, scheduler = engine_of(args)
    run_tune_file(
        args.spec,
        args.out,
        workers=workers,
        scheduler=scheduler,
        budget=args.budget,
        first_run_check=True,
        figures=not args.no_figures,
        figure_format=args.figure_format,
        dpi=args.dpi,
    )
    return 0
