"""The ``drake-cable-arm`` command (also ``python -m drake_cable_arm``)."""

import argparse
import math
import sys

from .controllers import CONTROLLERS, controller_spec, resolve_gains
from .scenario import BUILTIN


def _catalogue():
    lines = ["controllers and their gain presets:"]
    for name, spec in CONTROLLERS.items():
        lines.append(f"  {name:<11} {spec.title}; presets: {', '.join(spec.presets)}")
    lines.append(f"scenarios: {', '.join(BUILTIN)}, or a YAML file of your own")
    return "\n".join(lines)


def _positive(text):
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"{text} is not allowed: must be > 0")
    return x


def _parser():
    epilog = _catalogue()
    fmt = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(
        prog="drake-cable-arm", formatter_class=fmt, epilog=epilog,
        description="Cable-driven arm with TDE sliding-mode controllers in Drake: reproduce "
                    "the paper's study, run one scenario, check the gain condition.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("reproduce", formatter_class=fmt, epilog=epilog,
                       help="all scenarios x all controllers, then tables and figures")
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--jobs", type=int, default=None,
                   help="parallel processes (default: the number of CPUs)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")

    p = sub.add_parser("simulate", formatter_class=fmt, epilog=epilog,
                       help="one controller on one scenario; metrics printed, log saved")
    p.add_argument("--scenario", required=True, help="built-in name or a .yaml file")
    p.add_argument("--controller", required=True, help=f"one of {', '.join(CONTROLLERS)}")
    p.add_argument("--gains", default=None, help="gain preset (default: the scenario's)")
    p.add_argument("--duration", type=_positive, default=None,
                   help="simulated time in s (default: the scenario's)")
    p.add_argument("--out", default="results", help="output folder (default: results)")

    p = sub.add_parser("check-gains", formatter_class=fmt, epilog=epilog,
                       help="the gain condition (21)-(22) per joint; exit 1 if any fails")
    p.add_argument("--controller", default="cnftsm_sta",
                   help="controller (the condition is derived for cnftsm_sta)")
    p.add_argument("--gains", default="paper-simulation", help="gain preset")
    p.add_argument("--delta1", type=_positive, required=True, help="TDE-error bound delta1 > 0")
    p.add_argument("--delta2", type=_positive, required=True, help="TDE-error bound delta2 > 0")
    return parser


def _simulate(args):
    from .metrics import clip_windows, compute_metrics, metrics_rows, rows_to_markdown
    from .scenario import load_scenario
    from .simulate import run_scenario

    scenario = load_scenario(args.scenario)
    controller_spec(args.controller)
    gains = args.gains if args.gains is not None else scenario.gains
    resolve_gains(args.controller, gains)
    duration = args.duration if args.duration is not None else scenario.duration
    print(f"simulating {scenario.name} / {args.controller} (gains {gains}) for {duration:g} s",
          flush=True)
    result = run_scenario(scenario, args.controller, gains, duration, out_dir=args.out,
                          out_field="--out")
    m = compute_metrics(args.controller, result.logs, scenario.metrics,
                        clip_windows(scenario.metrics.windows, duration))
    print(rows_to_markdown(metrics_rows(scenario.name, [m], scenario.metrics)))
    print(f"built in {result.build_time:.2f} s, simulated in {result.wall_time:.2f} s "
          f"({duration / result.wall_time:.1f}x real time); saved {result.paths[0]} and "
          f"{result.paths[1]}")
    return 0


def _check_gains(args):
    from .controllers.gain_condition import check_gain_condition

    spec = controller_spec(args.controller)
    if args.controller != "cnftsm_sta":
        raise ValueError(f"--controller {args.controller}: the gain condition (21)-(22) is "
                         "derived for the proposed controller cnftsm_sta only")
    gains = resolve_gains(args.controller, args.gains).validated(2)
    rows = check_gain_condition(gains, args.delta1, args.delta2)
    print(f"gain condition (21)-(22), {spec.title}, preset {args.gains}, "
          f"delta1 = {args.delta1:g}, delta2 = {args.delta2:g}")
    for r in rows:
        verdict = "holds" if r.holds else "FAILS"
        rhs = "undefined" if not math.isfinite(r.rhs) else f"{r.rhs:.6g}"
        note = f"  ({r.note})" if r.note else ""
        print(f"  joint {r.joint}  {r.name}:  {r.lhs:.6g} > {rhs}  {verdict}{note}")
    ok = all(r.holds for r in rows)
    print("all inequalities hold" if ok else "some inequality fails")
    return 0 if ok else 1


def main(argv=None):
    args = _parser().parse_args(argv)
    from .simulate import SimulationDiverged, writable_dir
    try:
        if args.command == "reproduce":
            from .reproduce import reproduce
            if args.jobs is not None and args.jobs < 1:
                raise ValueError(f"--jobs {args.jobs} is not allowed: must be >= 1")
            text = reproduce(writable_dir(args.out, "--out"), jobs=args.jobs,
                             figures=not args.no_figures)
            print()
            print(text)
            return 0
        if args.command == "simulate":
            return _simulate(args)
        return _check_gains(args)
    except (ValueError, SimulationDiverged) as err:
        print(f"drake-cable-arm: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
