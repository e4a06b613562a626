"""``drake-cable-arm controller``: one controller answering a driver's LCM statuses with torque
commands in real time (pair with ``hardware-sim``); latency figures printed and saved."""

from .arguments import positive


def add_parser(sub, name, common):
    from ..bridge.controller_node import DESIGNS
    from ..bridge.messages import COMMAND_CHANNEL, STATUS_CHANNEL
    from .hardware_sim import add_bridge_options

    p = sub.add_parser(
        name,
        help="a controller answering LCM statuses in real time (pair with hardware-sim)",
        description=f"Answers every lcmt_iiwa_status on {STATUS_CHANNEL} with one "
        f"lcmt_iiwa_command on {COMMAND_CHANNEL}; SIGINT or SIGTERM stops it and "
        "saves its log and latency figures.",
        **common,
    )
    p.add_argument("--controller", required=True, help="controller name")
    p.add_argument("--gains", default=None, help="gains (default: the scenario's)")
    p.add_argument(
        "--scenario",
        required=True,
        help="built-in name or a .yaml file: the reference, arm size and period",
    )
    add_bridge_options(p, "controller")
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="stop this many s after the first status (default: run until SIGINT)",
    )
    p.add_argument(
        "--design",
        choices=DESIGNS,
        default="direct",
        help="direct: our own loop, answers on arrival (default); diagram: Drake's "
        "LCM systems in a realtime Simulator",
    )
    return p


def run(args) -> int:
    from ..bridge.controller_node import DiagramControllerNode, DirectControllerNode
    from ..bridge.latency import format_summary
    from ..bridge.messages import check_lcm_url, open_lcm
    from ..bridge.runtime import StopFlag, save_log
    from ..controllers import TdeController, controller_spec
    from ..files import writable_dir
    from ..scenario import load_scenario, resolve_run

    check_lcm_url(args.lcm)
    run = resolve_run(load_scenario(args.scenario), args.controller, args.gains)
    for note in run.notes:
        print(f"note: {note}", flush=True)
    scenario, n, label = run.scenario, run.num_joints, run.gains_source
    spec = controller_spec(args.controller)
    controller = TdeController(spec.law, run.gains, n, period=scenario.period)
    writable_dir(args.out, "--out")
    lcm = open_lcm(args.lcm)
    node_type = DirectControllerNode if args.design == "direct" else DiagramControllerNode
    node = node_type(scenario, controller, lcm, n)
    node.on_first = lambda t: print(f"first status: t = {t:.3f} s", flush=True)
    print(
        f"controller {args.controller} (gains {label}, design {args.design}) on {args.lcm}: "
        f"waiting for statuses",
        flush=True,
    )
    with StopFlag() as flag:
        try:
            node.run(args.duration, stop=lambda: flag.stop)
        finally:  # a diverged run still leaves the log of what it saw
            summary = node.record.latency.summary()
            summary.update(
                controller=args.controller, gains=label, design=args.design, scenario=scenario.name
            )
            if flag.stop:
                print(f"stopped by {flag.signal}")
            print(format_summary(summary, scenario.period))
            paths = save_log(args.out, "controller", node.record.arrays(), summary)
            print(f"saved {paths[0]} and {paths[1]}", flush=True)
    return 0
