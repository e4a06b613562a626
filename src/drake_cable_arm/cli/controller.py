"""``drake-cable-arm controller``: one controller answering a driver's LCM statuses with torque
commands in real time (pair with ``hardware-sim``); latency figures printed and saved. Exit 0
when it ends, 3 when it stopped on an unsafe output or a diverged loop (its log kept)."""

from .arguments import add_duration


def add_parser(sub, name, common):
    from ..bridge import blend
    from .hardware_sim import add_bridge_options, bridge_parser

    p = bridge_parser(
        sub,
        name,
        common,
        "a controller answering LCM statuses in real time (pair with hardware-sim)",
        "Answers the newest lcmt_iiwa_status on {status} with one lcmt_iiwa_command on "
        "{command}, within the torque limit; follows a restarted driver, re-initialises "
        "bumplessly after a hold; SIGINT or SIGTERM stops it and saves its log and latency "
        "figures.",
    )
    p.add_argument("--controller", required=True, help="controller name")
    p.add_argument("--gains", default=None, help="gains (default: the scenario's)")
    p.add_argument(
        "--scenario",
        required=True,
        help="built-in name or a .yaml file: the reference, arm size and period",
    )
    add_bridge_options(p, "controller")
    for option, what, unit, default in (
        ("--rejoin-speed", "joint speed", "rad/s", "DEFAULT_SPEED"),
        ("--rejoin-accel", "joint acceleration", "rad/s^2", "DEFAULT_ACCEL"),
    ):
        p.add_argument(
            option,
            default=None,
            help=f"the rejoin after a hold stays within this {what}, {unit}: one value or one "
            f"per joint (default: {'the URDF velocity limit, else ' if 'speed' in what else ''}"
            f"{getattr(blend, default):g}, or 1.5 times the reference's own peak if higher)",
        )
    add_duration(p, "stop this many s after the first status (default: run until SIGINT)")
    return p


def run(args) -> int:
    from ..bridge.blend import rejoin_limits, urdf_velocity_limits
    from ..bridge.controller_node import ControllerNode
    from ..bridge.latency import format_summary
    from ..bridge.limits import describe_limit, parse_joint_values, per_joint
    from ..bridge.messages import check_lcm_url
    from ..bridge.runtime import ReferenceSampler, StopFlag, no_collector_pauses
    from ..errors import SimulationDiverged
    from ..loop.closed_loop import MakeController
    from ..scenario import load_scenario, resolve_run
    from .hardware_sim import SAFETY_STOP, open_bus, start_log, torque_limit_of

    check_lcm_url(args.lcm)
    run = resolve_run(load_scenario(args.scenario), args.controller, args.gains)
    for note in run.notes:
        print(f"note: {note}", flush=True)
    scenario, n, label = run.scenario, run.num_joints, run.gains_source
    tau_max, source = torque_limit_of(args, run, allow_none=False)
    controller = MakeController(run)
    options = (("--rejoin-speed", args.rejoin_speed), ("--rejoin-accel", args.rejoin_accel))
    speed, accel = (
        None if text is None else per_joint(parse_joint_values(text, field), n, field)
        for field, text in options
    )
    limits = urdf_velocity_limits(scenario.plant.urdf)
    sampler = ReferenceSampler(scenario.reference, n)
    rejoin = rejoin_limits(sampler, scenario.duration, n, limits, speed, accel)
    bus = open_bus(args)
    node = ControllerNode(
        scenario,
        controller,
        bus,
        n,
        tau_max,
        args.status_channel,
        args.command_channel,
        report=lambda s: print(s, flush=True),
        rejoin=rejoin,
    )
    node.on_first = lambda t: print(f"first status: t = {t:.3f} s", flush=True)
    print(
        f"controller {args.controller} {node.id} (gains {label}) on {args.lcm} "
        f"({args.status_channel} / {args.command_channel}); torque limit "
        f"{describe_limit(tau_max)} ({source}); {rejoin.describe()}: waiting for statuses",
        flush=True,
    )
    code = 0
    record = node.record
    stream = start_log(args, 0, "controller", record.columns(), node.log_events(), record.progress)
    with StopFlag() as flag, no_collector_pauses():
        try:
            node.run(args.duration, stop=lambda: flag.stop, on_cycle=stream.tick)
        except SimulationDiverged as err:  # the law's output unsafe, or the loop diverged
            print(f"controller stopped: {err}", flush=True)
            code = SAFETY_STOP
        finally:  # the log of what it saw is kept in every case
            summary = node.summary()
            summary.update(controller=args.controller, gains=label, scenario=scenario.name)
            if flag.stop:
                print(f"stopped by {flag.signal}")
            print(format_summary(summary, scenario.period))
            paths = stream.close(node.record.arrays(), summary)
            print(f"saved {paths[0]} and {paths[1]}", flush=True)
    return code
