"""SIGINT and SIGTERM before and after a command runs: one line, exit 130 / 143.

The ``drake-cable-arm`` program spends its first second or two importing pydrake, NumPy and
pyarrow; Python's default SIGINT handler would raise ``KeyboardInterrupt`` inside one of those
imports (a traceback, or ``ImportError: initialization failed`` from an extension module), and
SIGTERM would kill it without a word. So the program's very first import installs
``_handler`` for both, which writes one line and ends the process at once (``os._exit``: an
import cut half-way has nothing to clean up, and nothing has been written yet). While a
command runs, ``studies.execution.interrupt_signals`` replaces it (a stop that cleans up and
says what was finished); after the command returned, it is back, and a signal then (in the
interpreter's teardown) says the output is complete.

Installed only in the program itself (the console script or ``python -m drake_cable_arm``),
never when the package is imported as a library, and never over a handler someone else set
(a SIGINT ignored by the shell stays ignored).
"""

import os
import signal
import sys
import threading

_PHASE = {"now": "starting"}
_WHAT = {
    "starting": "while starting: nothing was run",
    "finished": "after the command finished: what it wrote is complete",
}


def _handler(signum, frame):
    name = signal.Signals(signum).name
    line = f"drake-cable-arm: interrupted by {name} ({_WHAT[_PHASE['now']]})\n"
    try:
        os.write(2, line.encode())
    except OSError:
        pass
    os._exit(128 + signum)


def finished():
    """The command has returned: a signal from now on says its output is complete."""
    _PHASE["now"] = "finished"


def is_program() -> bool:
    """True when this interpreter runs the ``drake-cable-arm`` program."""
    argv0 = sys.argv[0] if sys.argv else ""
    base = os.path.basename(argv0)
    if base == "__main__.py":
        return os.path.basename(os.path.dirname(os.path.abspath(argv0))) == "drake_cable_arm"
    return base == "drake-cable-arm"


def install():
    """``_handler`` for SIGINT and SIGTERM where Python's defaults are still in place (main
    thread only)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for signum, default in (
        (signal.SIGINT, signal.default_int_handler),
        (signal.SIGTERM, signal.SIG_DFL),
    ):
        if signal.getsignal(signum) is default:
            signal.signal(signum, _handler)


if is_program():
    install()
