"""``drake-cable-arm margin``: each controller's stability boundary of one scenario parameter,
by bisection on the campaign engine; resumable, parallel."""

from .arguments import add_engine_options, add_figure_options, engine_of


def add_parser(sub, name, common):
    from ..studies.margin.spec import BUILTIN

    p = sub.add_parser(
        name,
        help="stability boundary of one parameter per controller (bisection): margins.csv",
        **common,
    )
    p.add_argument("spec", help=f"margin study: {', '.join(BUILTIN)}, or a .yaml file")
    p.add_argument("--out", required=True, help="output folder (re-run the same SPEC to resume)")
    add_engine_options(p)
    p.add_argument("--no-figures", action="store_true", help="skip the figure")
    add_figure_options(p)
    return p


def run(args) -> int:
    from ..files import writable_dir
    from ..studies.margin import load_margin, run_margin

    workers, scheduler = engine_of(args)
    spec = load_margin(args.spec)
    run_margin(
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
