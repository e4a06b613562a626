"""The ``drake-cable-arm`` command (also ``python -m drake_cable_arm``).

Each subcommand is a module of this package with ``add_parser(subparsers, parent)`` and
``run(args) -> exit code``; ``COMMANDS`` lists them in the order ``--help`` shows them.
"""

import argparse
import re
import sys
import warnings
from collections.abc import Sequence

from .. import _startup
from ..controllers import registered
from ..errors import ConfigError, OutputError, RunStopped, SimulationDiverged
from ..plugins import DEPRECATED_PREFIX
from ..scenario import BUILTIN
from . import (
    campaign,
    check_gains,
    controller,
    hardware_sim,
    identify,
    margin,
    reproduce,
    simulate,
    validate,
)
from . import tune as tune_command

COMMANDS = {
    "reproduce": reproduce,
    "simulate": simulate,
    "validate": validate,
    "check-gains": check_gains,
    "campaign": campaign,
    "margin": margin,
    "identify": identify,
    "controller": controller,
    "hardware-sim": hardware_sim,
    "tune": tune_command,
}


def catalogue() -> str:
    """The controllers, their presets and the built-in scenarios, for every --help."""
    lines = ["controllers and their gain presets:"]
    try:
        specs = registered()
    except ValueError as err:  # a broken installed plug-in: say so, list the rest
        from ..controllers import CONTROLLERS

        specs = CONTROLLERS
        lines.append(f"  ({err})")
    for name, spec in specs.items():
        lines.append(f"  {name:<11} {spec.title}; presets: {', '.join(spec.presets)}")
    lines.append("  or a plug-in: package.module:NAME or path/to/file.py:NAME (a ControllerSpec)")
    lines.append(
        "gains: a preset name or a .yaml file of gain fields (over the dataclass "
        "defaults, or the file's 'preset')"
    )
    lines.append(f"scenarios: {', '.join(BUILTIN)}, or a YAML file of your own")
    return "\n".join(lines)


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit 2 (argparse would print the usage first)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see --help)\n")


class _Version(argparse.Action):
    """``--version``: the installed version, read only when asked for."""

    def __call__(self, parser, namespace, values, option_string=None):
        from .. import __version__

        print(f"{parser.prog} {__version__}")  # on stdout, as argparse's version action
        parser.exit()


def parser() -> argparse.ArgumentParser:
    epilog = catalogue()
    fmt = argparse.RawDescriptionHelpFormatter
    top = OneLineParser(
        prog="drake-cable-arm",
        formatter_class=fmt,
        epilog=epilog,
        description="Cable-driven arm with TDE sliding-mode controllers in Drake: reproduce "
        "the paper's study, run one scenario, check the gain condition.",
    )
    top.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    sub = top.add_subparsers(dest="command", required=True)
    for name, module in COMMANDS.items():
        module.add_parser(sub, name, dict(formatter_class=fmt, epilog=epilog))
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line ``argv`` (default: sys.argv[1:]); returns the exit code: 0 done,
    1 a check failed, 2 bad input (a ConfigError) or a failed run (one line on stderr), 3 a
    job stopped (a worker lost) or a study with no answer (a RunStopped: one line; what
    finished is kept), 130 / 143 interrupted by SIGINT / SIGTERM (one line saying what was
    finished). Any other exception is a bug: it propagates with its traceback (exit 1 from
    the console script).

    A plug-in that imports a deprecated path of this package gets its DeprecationWarning on
    stderr (Python's default filters would hide it; ``-W`` options still decide)."""
    with warnings.catch_warnings():
        if not sys.warnoptions:
            warnings.filterwarnings(
                "default", message=re.escape(DEPRECATED_PREFIX), category=DeprecationWarning
            )
        return _main(argv)


def _main(argv):
    from ..studies.execution import Interrupted, interrupt_signals

    try:
        args = parser().parse_args(argv)
    except SystemExit as done:  # --help, --version, or bad arguments (one line printed)
        return 0 if done.code is None else done.code if isinstance(done.code, int) else 2
    caught = None
    try:
        with interrupt_signals() as caught:
            return COMMANDS[args.command].run(args)
    except BaseException as err:  # noqa: BLE001 - sorted below, the rest re-raised
        if caught is not None and caught.signum and not isinstance(err, Interrupted):
            err = caught.interrupted()  # a signal that pybind11 turned into another error
        if isinstance(err, Interrupted):
            print(
                f"drake-cable-arm: interrupted by {err.signame}"
                f"{': ' + err.report if err.report else ''}",
                file=sys.stderr,
            )
            return err.exit_code
        if isinstance(err, (ConfigError, SimulationDiverged, OutputError, RunStopped)):
            word, code = ("stopped", 3) if isinstance(err, RunStopped) else ("error", 2)
            print(f"drake-cable-arm: {word}: {' '.join(str(err).split())}", file=sys.stderr)
            return code
        if isinstance(err, KeyboardInterrupt):
            print("drake-cable-arm: interrupted by SIGINT", file=sys.stderr)
            return 130
        raise
    finally:
        _startup.finished()  # a signal from now on: one line, exit 130 / 143


if __name__ == "__main__":
    sys.exit(main())
