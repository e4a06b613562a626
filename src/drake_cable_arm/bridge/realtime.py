"""``--realtime``: what a bridge process asks of Linux to keep its 1 kHz deadline, and what it
was granted: SCHED_FIFO priority (``os.sched_setscheduler``), all memory locked
(``mlockall(MCL_CURRENT | MCL_FUTURE)`` through ctypes: no page fault in the loop) and one CPU
(``os.sched_setaffinity``). Each request that the system refuses (no CAP_SYS_NICE, a memlock
limit, a single CPU) is reported as refused, with the reason, and the process runs on.

The scheduler and the CPU are asked for every thread of the process (``/proc/self/task``), not
only the calling one (which is all that ``sched_setscheduler(0)`` changes on Linux): the LCM
library's UDP multicast provider receives in a thread of its own, started when the bus opens
(before this request), which copies each datagram into a queue and wakes the node's thread
through a pipe. Left at normal priority on any CPU, that thread was the loop's bottleneck:
every message waited behind the machine's other jobs before the real-time thread saw it
(status transit p99 3-11 ms with the node itself at SCHED_FIFO). Threads started later
inherit both."""

import contextlib
import ctypes
import ctypes.util
import os
import threading

FIFO_PRIORITY = 50  # of 1..99: above every normal process, below the kernel's threads
MCL_CURRENT, MCL_FUTURE = 1, 2


def _mlockall():
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()))


def _threads():
    """The ids of this process's threads (the calling one first)."""
    try:
        others = sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:
        others = []
    main = threading.get_native_id()
    return [main] + [t for t in others if t != main]


def request_realtime(which=-1, priority=FIFO_PRIORITY):
    """Asks for the three; returns {request: what was granted, or 'refused: why'}.

    Args:
        which: the CPU to pin to, as an index into the CPUs this process may use
            (``hardware-sim`` takes the last, ``controller`` the first: two CPUs, two nodes).
        priority: the SCHED_FIFO priority.
    """
    granted, threads = {}, _threads()
    count = f"{len(threads)} thread{'s' if len(threads) > 1 else ''}"
    try:
        for tid in threads:
            with contextlib.suppress(ProcessLookupError):  # a thread that ended meanwhile
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        granted["scheduler"] = (
            f"SCHED_FIFO priority {os.sched_getparam(0).sched_priority} ({count})"
        )
    except (OSError, AttributeError) as err:
        granted["scheduler"] = f"refused: {err}"
    try:
        _mlockall()
        granted["memory"] = "locked (mlockall current and future)"
    except OSError as err:
        granted["memory"] = f"refused: {err}"
    try:
        allowed = sorted(os.sched_getaffinity(0))
        target = allowed[which]
        for tid in threads:
            with contextlib.suppress(ProcessLookupError):
                os.sched_setaffinity(tid, {target})
        granted["cpu"] = f"pinned to CPU {sorted(os.sched_getaffinity(0))} of {allowed} ({count})"
    except (OSError, AttributeError) as err:
        granted["cpu"] = f"refused: {err}"
    return granted


def describe(granted):
    """One line of ``request_realtime``'s answer."""
    return "realtime: " + "; ".join(f"{k} {v}" for k, v in granted.items())
