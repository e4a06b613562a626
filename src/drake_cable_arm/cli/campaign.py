"""``drake-cable-arm campaign``: a Monte Carlo or grid study over a scenario, resumable."""

from .arguments import add_engine_options, add_figure_options, engine_of


def add_parser(sub, name, common):
    from ..studies.campaign.spec import BUILTIN

    p = sub.add_parser(
        name, help="Monte Carlo / grid study: rows in Parquet, summary, figures", **common
    )
    p.add_argument("spec", help=f"campaign: {', '.join(BUILTIN)}, or a .yaml file")
    p.add_argument("--out", required=True, help="output folder (re-run the same SPEC to resume)")
    add_engine_options(p)
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    add_figure_options(p)
    return p


def run(args) -> int:
    from ..files import writable_dir
    from ..studies.campaign import load_campaign, run_campaign

    workers, scheduler = engine_of(args)
    campaign = load_campaign(args.spec)
    out = writable_dir(args.out, "--out")
    run_campaign(
        campaign,
        out,
        workers=workers,
        scheduler=scheduler,
        figures=not args.no_figures,
        figure_format=args.figure_format,
        dpi=args.dpi,
        first_run_check=True,
    )
    return 0
