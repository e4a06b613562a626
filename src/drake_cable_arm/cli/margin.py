"""``drake-cable-arm margin``: each controller's stability boundary of one scenario parameter,
by bisection on the campaign engine; resumable, parallel."""

from .arguments import add_study_arguments, run_study


def add_parser(sub, name, common):
    from ..studies.margin.builtin import NAMES as BUILTIN

    p = sub.add_parser(
        name,
        help="stability boundary of one parameter per controller (bisection): margins.csv",
        **common,
    )
    add_study_arguments(p, f"margin study: {', '.join(BUILTIN)}, or a .yaml file", "figure")
    return p


def run(args) -> int:
    from ..studies.margin import load_margin, run_margin

    return run_study(args, load_margin, run_margin)
