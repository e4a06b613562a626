"""``drake-cable-arm hardware-sim``: the scenario's arm as a real-time LCM driver (status out at
every sample, torque commands in, a watchdog); its log is saved when it ends."""

from ..errors import ConfigError
from .arguments import positive


def add_bridge_options(p, log_name):
    """--lcm and --out, as both sides of the bridge take them."""
    from ..bridge.messages import DEFAULT_LCM_URL

    p.add_argument("--lcm", default=DEFAULT_LCM_URL, help=f"LCM URL (default {DEFAULT_LCM_URL})")
    p.add_argument(
        "--out",
        default="results/bridge",
        help=f"output folder for {log_name}.npz and .json (default results/bridge)",
    )


def add_parser(sub, name, common):
    from ..bridge.messages import COMMAND_CHANNEL, STATUS_CHANNEL
    from ..bridge.watchdog import SAFE_BEHAVIOURS

    p = sub.add_parser(
        name,
        help="the simulated arm as a real-time LCM driver (pair with `controller`)",
        description=f"Publishes lcmt_iiwa_status on {STATUS_CHANNEL} every sample and applies "
        f"the newest lcmt_iiwa_command from {COMMAND_CHANNEL}; SIGINT or SIGTERM "
        "stops it and saves the log.",
        **common,
    )
    p.add_argument("--scenario", required=True, help="built-in name or a .yaml file")
    add_bridge_options(p, "hardware_sim")
    p.add_argument(
        "--duration", type=positive, default=None, help="run time in s (default: the scenario's)"
    )
    p.add_argument(
        "--watchdog-ms",
        type=positive,
        default=5.0,
        help="command age in ms beyond which the safe behaviour applies (default 5)",
    )
    p.add_argument(
        "--safe",
        choices=SAFE_BEHAVIOURS,
        default="zero",
        help="safe behaviour: zero torque, or a damping hold -b theta_dot (default zero)",
    )
    p.add_argument(
        "--damping", type=positive, default=1.0, help="b of the damping hold, N m s/rad (default 1)"
    )
    p.add_argument(
        "--wait-ms",
        type=float,
        default=0.0,
        help="wait up to this long at a sample for the answer to the previous "
        "status (default 0: strict real time; > 0 keeps one sample of delay "
        "on a loaded machine, falling behind real time)",
    )
    return p


def run(args) -> int:
    from ..bridge.hardware_sim import HardwareSim
    from ..bridge.messages import check_lcm_url, open_lcm
    from ..bridge.runtime import StopFlag, save_log
    from ..bridge.watchdog import WatchdogConfig
    from ..files import writable_dir
    from ..scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if not args.watchdog_ms * 1e-3 >= scenario.period:
        raise ConfigError(
            f"--watchdog-ms {args.watchdog_ms:g} is not allowed: at least one controller "
            f"period, {scenario.period * 1e3:g} ms (the scenario's period)",
            "--watchdog-ms",
        )
    watchdog = WatchdogConfig(args.watchdog_ms * 1e-3, args.safe, args.damping)
    watchdog.validate(scenario.period)
    if not args.wait_ms >= 0:
        raise ConfigError(f"--wait-ms = {args.wait_ms:g} is outside the allowed range [0, inf)")
    check_lcm_url(args.lcm)
    writable_dir(args.out, "--out")
    lcm = open_lcm(args.lcm)
    sim = HardwareSim(scenario, lcm, watchdog)
    duration = args.duration if args.duration is not None else scenario.duration
    limits = (
        "none" if sim.tau_max is None else "[" + ", ".join(f"{x:g}" for x in sim.tau_max) + "] N m"
    )
    print(
        f"hardware-sim {scenario.name}: {1 / scenario.period:g} Hz on {args.lcm} for "
        f"{duration:g} s; watchdog {args.watchdog_ms:g} ms -> {args.safe}; torque limits "
        f"{limits}"
        + (
            f"; the scenario's delay_samples = {scenario.delay_samples} is not "
            "added (the bridge's own delay stands in)"
            if scenario.delay_samples
            else ""
        ),
        flush=True,
    )
    with StopFlag() as flag:
        logs = sim.run(
            duration,
            stop=lambda: flag.stop,
            report=lambda s: print(s, flush=True),
            wait=args.wait_ms * 1e-3,
        )
    summary = sim.summary(logs)
    if flag.stop:
        print(f"stopped by {flag.signal} at t = {logs['t'][-1] if logs['t'].size else 0:.3f} s")
    paths = save_log(args.out, "hardware_sim", logs, summary)
    print(
        f"{summary['statuses']} statuses sent, {summary['commands_received']} commands "
        f"received, {summary['rejected']} malformed ignored, {summary['stale']} stale; "
        f"{summary['samples_on_watchdog']} samples on the watchdog, "
        f"{summary['samples_with_late_command']} with a command older than one period, "
        f"{summary['late_samples']} samples begun late, {summary['waited_samples']} waited "
        f"for (real-time rate {summary['realtime_rate'] or 0:.2f}); saved {paths[0]}"
    )
    return 0
