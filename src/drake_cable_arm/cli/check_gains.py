"""``drake-cable-arm check-gains``: the gain condition (21)-(22), per joint."""

import math

from ..controllers import controller_spec, load_gains
from ..errors import ConfigError
from .arguments import positive


def add_parser(sub, name, common):
    p = sub.add_parser(
        name, help="the gain condition (21)-(22) per joint; exit 1 if any fails", **common
    )
    p.add_argument(
        "--controller",
        default="cnftsm_sta",
        help="controller (the condition is derived for cnftsm_sta)",
    )
    p.add_argument(
        "--gains",
        default="paper-simulation",
        help="a preset name or a .yaml gains file (default: paper-simulation)",
    )
    p.add_argument(
        "--joints",
        type=int,
        default=None,
        help="joints to check (default: the gains' per-joint lists, or 2 when "
        "every list has one value)",
    )
    p.add_argument("--delta1", type=positive, required=True, help="TDE-error bound delta1 > 0")
    p.add_argument("--delta2", type=positive, required=True, help="TDE-error bound delta2 > 0")
    return p


def run(args) -> int:
    from ..controllers.gain_condition import check_gain_condition

    spec = controller_spec(args.controller)
    if args.controller != "cnftsm_sta":
        raise ConfigError(
            f"--controller {args.controller}: the gain condition (21)-(22) is "
            "derived for the proposed controller cnftsm_sta only",
            path="--controller",
        )
    from ..controllers.gains import joint_count, validate

    gains = load_gains(args.controller, args.gains, where="--gains")
    n = args.joints if args.joints is not None else max(joint_count(gains), 2)
    if n < 1:
        raise ConfigError(f"--joints {n} is not allowed: must be >= 1", path="--joints")
    gains = validate(args.controller, gains, n)
    rows = check_gain_condition(gains, args.delta1, args.delta2)
    print(
        f"gain condition (21)-(22), {spec.title}, gains {args.gains}, "
        f"delta1 = {args.delta1:g}, delta2 = {args.delta2:g}"
    )
    for r in rows:
        verdict = "holds" if r.holds else "FAILS"
        rhs = "undefined" if not math.isfinite(r.rhs) else f"{r.rhs:.6g}"
        note = f"  ({r.note})" if r.note else ""
        print(f"  joint {r.joint}  {r.name}:  {r.lhs:.6g} > {rhs}  {verdict}{note}")
    ok = all(r.holds for r in rows)
    print("all inequalities hold" if ok else "some inequality fails")
    return 0 if ok else 1
