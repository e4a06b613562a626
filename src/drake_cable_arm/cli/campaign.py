"""``drake-cable-arm campaign``: a Monte Carlo or grid study over a scenario, resumable."""

from .arguments import add_study_arguments, run_study


def add_parser(sub, name, common):
    from ..studies.campaign.builtin import NAMES as BUILTIN

    p = sub.add_parser(
        name, help="Monte Carlo / grid study: rows in Parquet, summary, figures", **common
    )
    add_study_arguments(p, f"campaign: {', '.join(BUILTIN)}, or a .yaml file")
    return p


def run(args) -> int:
    from ..studies.campaign import load_campaign, run_campaign

    return run_study(args, load_campaign, run_campaign)
