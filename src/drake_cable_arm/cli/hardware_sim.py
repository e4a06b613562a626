"""``drake-cable-arm hardware-sim``: the scenario's arm as a real-time LCM driver (status out at
every sample, torque commands in, a watchdog, a torque limit, its own state checked); its log
is saved when it ends. Exit 0 when the run ends, 3 after a safety stop (its log kept)."""

import argparse
import re

from .arguments import add_duration, number, number_in, positive

DEFAULT_OUT = "bridge-logs"
SAFETY_STOP = 3  # the exit code of a run that stopped safely on a fault
STATION_CONTROLLER = "cnftsm_sta"  # whose RunSpec resolves the driver's station (gains unused)


def bounded_ms(high):
    """An argparse type: a number of ms in [0, high]."""

    def parse(text):
        x = number(text)
        if not 0 <= x <= high:  # also refuses nan and inf
            raise argparse.ArgumentTypeError(f"{text} is outside the allowed range [0, {high:g}]")
        return x

    return parse


def channel(text):
    """An LCM channel name (argparse type): letters, digits and _ . -, at most 63."""
    if not re.fullmatch(r"[A-Za-z0-9_.\-]{1,63}", text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed: 1 to 63 letters, digits, '_', '.' or '-'"
        )
    return text


def bridge_parser(sub, name, common, help, description):
    """The parser of one side of the bridge: ``description`` formatted with the channels
    (``{status}``, ``{command}``), docs/hardware.md named after it."""
    from ..bridge.messages import COMMAND_CHANNEL, STATUS_CHANNEL

    text = description.format(status=STATUS_CHANNEL, command=COMMAND_CHANNEL)
    return sub.add_parser(name, help=help, description=text + " See docs/hardware.md.", **common)


def add_bridge_options(p, log_name):
    """--lcm, --out, the channel pair, --torque-limit and --realtime, as both sides take them."""
    from ..bridge.limits import DEFAULT_TAU_MAX
    from ..bridge.messages import COMMAND_CHANNEL, DEFAULT_LCM_URL, STATUS_CHANNEL

    p.add_argument("--lcm", default=DEFAULT_LCM_URL, help=f"LCM URL (default {DEFAULT_LCM_URL})")
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        help=f"output folder for {log_name}.npz and .json (default {DEFAULT_OUT})",
    )
    p.add_argument("--status-channel", type=channel, default=STATUS_CHANNEL)
    p.add_argument("--command-channel", type=channel, default=COMMAND_CHANNEL)
    p.add_argument(
        "--torque-limit",
        default=None,
        help="motor torque limit, N m: one value or one per joint (default: the scenario's "
        f"plant.tau_max, else {DEFAULT_TAU_MAX:g})",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="ask for SCHED_FIFO priority, locked memory and one CPU (reports what it got)",
    )


def torque_limit_of(args, run, **options):
    """(tau_max, its source in words) of ``--torque-limit`` over the run's scenario
    (``bridge.limits.torque_limit`` with ``options``)."""
    from ..bridge.limits import parse_torque_limit, torque_limit

    option = None if args.torque_limit is None else parse_torque_limit(args.torque_limit)
    return torque_limit(run.scenario, run.num_joints, option, **options)


def open_bus(args):
    """The LcmBus of ``--lcm``, then the ``--out`` folder made: a port in use or no multicast
    route is refused before --out is made."""
    from ..bridge.transport import LcmBus
    from ..files import writable_dir

    bus = LcmBus(args.lcm)
    writable_dir(args.out, "--out")
    return bus


def start_log(args, cpu, log_name, rows, events, progress):
    """With ``--realtime``, real-time priority (on ``cpu``, as ``request_realtime`` takes it)
    and what was granted printed; the short time slice asked for the threads left at normal
    priority (``request_short_slice``), its outcome printed; then the LogStream of
    ``log_name`` under ``--out``, its path printed."""
    from ..bridge.log_stream import LogStream
    from ..bridge.realtime import describe, request_realtime, request_short_slice

    if args.realtime:
        print(describe(request_realtime(cpu)), flush=True)
    print(f"scheduling: {request_short_slice()}", flush=True)  # the threads still normal
    stream = LogStream(args.out, log_name, rows, events, progress)
    print(f"streaming the log to {stream.path}", flush=True)
    return stream


def add_parser(sub, name, common):
    from ..bridge.watchdog import SAFE_BEHAVIOURS

    p = bridge_parser(
        sub,
        name,
        common,
        "the simulated arm as a real-time LCM driver (pair with `controller`)",
        "Publishes lcmt_iiwa_status on {status} every sample and applies the newest "
        "lcmt_iiwa_command from {command}, within the torque limit; waits with the brakes on "
        "for the first command; SIGINT or SIGTERM stops it and saves the log. Exit 3: a safety "
        "stop.",
    )
    p.add_argument("--scenario", required=True, help="built-in name or a .yaml file")
    add_bridge_options(p, "hardware_sim")
    add_duration(p, "run time in s from the first command (default: the scenario's)")
    p.add_argument(
        "--watchdog-ms",
        type=number_in(1000.0, "ms"),
        default=5.0,
        help="command age in ms beyond which the safe behaviour applies (default 5, at most 1000)",
    )
    p.add_argument(
        "--safe",
        choices=SAFE_BEHAVIOURS,
        default="hold",
        help="safe behaviour: hold (a brake at the motor angle, the default), zero torque, or "
        "a damping hold -b theta_dot",
    )
    p.add_argument(
        "--damping", type=positive, default=1.0, help="b of the damping hold, N m s/rad (default 1)"
    )
    p.add_argument(
        "--wait-ms",
        type=bounded_ms(1000.0),
        default=0.0,
        help="wait up to this long at a sample for the answer to the previous status (default "
        "0: strict real time; > 0 keeps one sample of delay on a loaded machine, falling behind "
        "real time; at most 1000)",
    )
    return p


def run(args) -> int:
    from ..bridge.hardware_sim import HardwareSim
    from ..bridge.limits import describe_limit
    from ..bridge.messages import check_lcm_url
    from ..bridge.runtime import StopFlag, no_collector_pauses
    from ..bridge.watchdog import WatchdogConfig
    from ..errors import ConfigError
    from ..scenario import load_scenario, resolve_run

    check_lcm_url(args.lcm)
    # The station is the run's without its controller: resolved as every run is (per-joint
    # lists broadcast, the joint count read once), with any controller's default gains, which
    # the driver never uses (so a scenario's gains for a plug-in cannot stop it).
    run = resolve_run(load_scenario(args.scenario), STATION_CONTROLLER, {}, args.duration)
    scenario = run.scenario
    if not args.watchdog_ms * 1e-3 >= scenario.period:
        raise ConfigError(
            f"--watchdog-ms {args.watchdog_ms:g} is not allowed: at least one controller "
            f"period, {scenario.period * 1e3:g} ms (the scenario's period)",
            path="--watchdog-ms",
        )
    watchdog = WatchdogConfig(args.watchdog_ms * 1e-3, args.safe, args.damping)
    watchdog.validate(scenario.period)
    tau_max, source = torque_limit_of(args, run)
    bus = open_bus(args)
    sim = HardwareSim(
        run,
        bus,
        watchdog,
        tau_max,
        args.status_channel,
        args.command_channel,
        report=lambda s: print(s, flush=True),
    )
    duration = run.duration
    print(
        f"hardware-sim {scenario.name}: {1 / scenario.period:g} Hz on {args.lcm} "
        f"({args.status_channel} / {args.command_channel}) for {duration:g} s; watchdog "
        f"{args.watchdog_ms:g} ms -> {args.safe}; torque limit {describe_limit(tau_max)} "
        f"({source})"
        + (
            f"; the scenario's delay_samples = {scenario.delay_samples} is not "
            "added (the bridge's own delay stands in)"
            if scenario.delay_samples
            else ""
        ),
        flush=True,
    )
    stream = start_log(args, -1, "hardware_sim", sim.rows, sim.log_events(), sim.progress)
    with StopFlag() as flag, no_collector_pauses():
        logs = sim.run(
            duration, stop=lambda: flag.stop, wait=args.wait_ms * 1e-3, on_sample=stream.tick
        )
    summary = sim.summary(logs)
    if flag.stop:
        print(f"stopped by {flag.signal} at t = {logs['t'][-1] if logs['t'].size else 0:.3f} s")
    paths = stream.close(logs, summary)
    c = summary
    print(
        f"{c['statuses']} statuses sent ({c['waiting']} waiting), {c['received']} commands "
        f"received; refused: {c['rejected']} malformed or early, {c['non_finite']} non-finite, "
        f"{c['foreign_run']} of another run, {c['controllers']['refused']} of a second "
        f"controller; {c['stale']} stale, {c['superseded']} superseded; {c['clamped_samples']} "
        f"samples clamped, {c['samples_on_watchdog']} on the watchdog, "
        f"{c['samples_with_late_command']} with a command older than one period, "
        f"{c['late_samples']} begun late, {c['waited_samples']} waited for (real-time rate "
        f"{c['realtime_rate'] or 0:.2f}); saved {paths[0]}",
        flush=True,
    )
    return SAFETY_STOP if sim.stopped is not None else 0
