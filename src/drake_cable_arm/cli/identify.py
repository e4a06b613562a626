"""``drake-cable-arm identify``: the arm's parameters from a log of it (docs/identify.md)."""

from .arguments import add_figure_options, jobs, positive


def add_parser(sub, name, common):
    from ..identify import DEFAULT_HOLDOUT, DEFAULT_SEGMENT_S, DEFAULT_VALIDATION_SEGMENT_S
    from ..identify.parameters import FITTABLE

    p = sub.add_parser(
        name,
        help="fit scenario fields to a log of the arm: identified.yaml, parameters.csv, "
        "validation.csv, a figure, summary.md",
        **common,
    )
    p.add_argument(
        "--log",
        required=True,
        help="a log of simulate, hardware-sim or controller (.npz), or a .csv with columns t, "
        "q_1..q_n (rad), tau_m_1..tau_m_n (N m), optionally theta_1..theta_n (rad)",
    )
    p.add_argument("--scenario", required=True, help="the starting model: built-in name or .yaml")
    p.add_argument(
        "--fit",
        required=True,
        metavar="PATH[,PATH...]",
        help=f"scenario fields to fit (per-joint lists per joint): {', '.join(FITTABLE)}",
    )
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument(
        "--workers", type=jobs, default=1, help="worker processes for the segments (default 1)"
    )
    for option, what, default in (
        ("--segment", "shooting", DEFAULT_SEGMENT_S),
        ("--validation-segment", "held-out", DEFAULT_VALIDATION_SEGMENT_S),
    ):
        text = f"length of one {what} segment (default {default:g} s)"
        p.add_argument(option, type=positive, default=default, metavar="SECONDS", help=text)
    p.add_argument(
        "--holdout",
        type=float,
        default=DEFAULT_HOLDOUT,
        metavar="FRACTION",
        help=f"the final part of the log held out for validation (default {DEFAULT_HOLDOUT:g})",
    )
    p.add_argument("--no-figures", action="store_true", help="skip validation.png")
    add_figure_options(p)
    return p


def run(args) -> int:
    from ..identify import run_identify

    out = run_identify(
        args.log,
        args.scenario,
        args.fit,
        args.out,
        workers=args.workers,
        segment_s=args.segment,
        holdout=args.holdout,
        validation_segment_s=args.validation_segment,
        figures=not args.no_figures,
        figure_format=args.figure_format,
        dpi=args.dpi,
    )
    fit = out["fit"]
    for k, p in enumerate(fit.parameters):
        if fit.identifiable(k):
            low, high = fit.interval(k)
            print(
                f"{p.label}: {p.start:.6g} -> {fit.estimate[k]:.6g} "
                f"[{low:.6g}, {high:.6g}] {p.unit}"
            )
        else:
            print(f"{p.label}: not identifiable from this log ({fit.reason(k)})")
    pred = out["predictions"]
    for i in range(len(pred["start"].rmse)):
        s, d = (float(pred[m].rmse[i]) * 57.29577951308232 for m in ("start", "identified"))
        print(f"held-out RMSE joint {i + 1}: start {s:.4g} deg, identified {d:.4g} deg")
    print(f"fitted in {out['timings']['fit']:.1f} s; saved {', '.join(out['paths'])}")
    return 0
