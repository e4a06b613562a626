"""``--realtime``: what a bridge process asks of Linux to keep its 1 kHz deadline, and what it
was granted: SCHED_FIFO priority (``os.sched_setscheduler``), all memory locked
(``mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT)`` through ctypes: no page of the process is
ever paged out, so the loop takes no major fault) and one CPU (``os.sched_setaffinity``).
``MCL_ONFAULT`` locks memory mapped later as it is first touched, instead of populating (zeroing
and locking) each new mapping whole when it is made: the nodes' logs grow by about 1 MB/s, and
each new 1 MiB arena of Python's allocator, populated at once, stalled the loop for 0.3-1.5 ms
about every 1.2 s (in 10 s at SCHED_FIFO: 7-9 appends over 300 us with MCL_FUTURE alone, 0-1
with MCL_ONFAULT). A kernel without it (before Linux 4.4) gets ``MCL_CURRENT | MCL_FUTURE``.
It also holds the CPUs' idle exit latency at 0 us while the process lives (the kernel's PM QoS
interface: ``/dev/cpu_dma_latency`` written 0 and kept open, as ``cyclictest`` does): an idle CPU
then polls instead of halting, so a message or a deadline wakes the node without the exit from a
halted state, which in a virtual machine is a return of the vCPU through the host's scheduler.
On this 2-core VM, idle, 6 s of the bridged loop with both nodes ``--realtime``: status transit
p99 181 -> 84 us, 99.4 -> 99.8 % of commands no older than one period (an idle machine's
halted vCPUs had made the loop worse idle than under a busy loop per CPU, 80.5 % against
99.5 % in one 10 s run). Each request that the system refuses (no CAP_SYS_NICE, a memlock
limit, a single CPU, no write access to ``/dev/cpu_dma_latency``) is reported as refused, with
the reason, and the process runs on.

The scheduler and the CPU are asked for every thread of the process (``/proc/self/task``), not
only the calling one (which is all that ``sched_setscheduler(0)`` changes on Linux): the LCM
library's UDP multicast provider receives in a thread of its own, started when the bus opens
(before this request), which copies each datagram into a queue and wakes the node's thread
through a pipe. Left at normal priority on any CPU, that thread was the loop's bottleneck:
every message waited behind the machine's other jobs before the real-time thread saw it
(status transit p99 3-11 ms with the node itself at SCHED_FIFO). Threads started later
inherit both.

Without ``--realtime`` (or where SCHED_FIFO is refused) each node still asks, unprivileged, for
a short time slice for its threads (``request_short_slice``: ``sched_setattr`` with
``sched_runtime`` = 0.1 ms, the EEVDF scheduler's per-task slice since Linux 6.12; the default
is about 1.4 ms here): the share of the CPU is unchanged, but a node woken by a message or by
its deadline gets an earlier virtual deadline than a job running out a long slice, so it
preempts that job instead of waiting for the slice's end (0.5 ms sleeps on this machine at load
8.7: 19-34 of 3000 woke more than 1 ms late with it, 41-53 without)."""

import contextlib
import ctypes
import ctypes.util
import errno
import os
import struct
import threading

FIFO_PRIORITY = 50  # of 1..99: above every normal process, below the kernel's threads
MCL_CURRENT, MCL_FUTURE, MCL_ONFAULT = 1, 2, 4
PM_QOS = "/dev/cpu_dma_latency"
_held = []  # the PM QoS file, open for the life of the process (closing it ends the request)


def _hold_idle_latency(path=PM_QOS):
    """Holds the CPUs' idle exit latency at 0 us for as long as this process lives."""
    if not _held:
        fd = os.open(path, os.O_WRONLY | os.O_CLOEXEC)
        try:
            os.write(fd, struct.pack("i", 0))
        except OSError:
            os.close(fd)
            raise
        _held.append(fd)
    return f"latency held at 0 us ({path})"


def _mlockall():
    """Locks current and future memory, the future on first touch where the kernel can; returns
    the words for what was locked."""
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0:
        return "locked (mlockall current and future, on fault)"
    if ctypes.get_errno() == errno.EINVAL and libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
        return "locked (mlockall current and future)"
    raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()))


def _threads():
    """The ids of this process's threads (the calling one first)."""
    try:
        others = sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:
        others = []
    main = threading.get_native_id()
    return [main] + [t for t in others if t != main]


SHORT_SLICE = 100_000  # ns: the shortest slice Linux allows a normal task
_SCHED_ATTR_CALLS = {"x86_64": (314, 315), "aarch64": (274, 275)}  # sched_setattr, getattr
_SCHED_ATTR = struct.Struct("IIQiIQQQII")  # struct sched_attr, SCHED_ATTR_SIZE_VER1 (56 bytes)


def request_short_slice(slice_ns=SHORT_SLICE):
    """Asks for a ``slice_ns`` time slice for every thread of this process that runs at
    SCHED_OTHER, its nice value kept; returns what was granted or 'refused: why' (an older
    kernel: EINVAL or no such syscall)."""
    numbers = _SCHED_ATTR_CALLS.get(os.uname().machine)
    if numbers is None:
        return f"refused: no sched_setattr number known for {os.uname().machine}"
    number, get_number = numbers
    libc = ctypes.CDLL(None, use_errno=True)
    threads, count = _threads(), 0
    for tid in threads:
        try:
            if os.sched_getscheduler(tid) != os.SCHED_OTHER:
                continue
            nice = os.getpriority(os.PRIO_PROCESS, tid)
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
        attr = ctypes.create_string_buffer(
            _SCHED_ATTR.pack(_SCHED_ATTR.size, os.SCHED_OTHER, 0, nice, 0, slice_ns, 0, 0, 0, 0)
        )
        if libc.syscall(number, tid, attr, 0) != 0:
            return f"refused: {os.strerror(ctypes.get_errno())}"
        count, last = count + 1, tid
    if count == 0:
        return "time slice: not asked (no thread at SCHED_OTHER)"
    back = ctypes.create_string_buffer(_SCHED_ATTR.size)
    libc.syscall(get_number, last, back, _SCHED_ATTR.size, 0)
    if _SCHED_ATTR.unpack(back.raw)[5] != slice_ns:  # accepted, and ignored (Linux < 6.12)
        return "refused: this kernel keeps no time slice for a normal task (Linux < 6.12)"
    return f"time slice {slice_ns * 1e-6:g} ms ({count} of {len(threads)} threads)"


def request_realtime(which=-1, priority=FIFO_PRIORITY):
    """Asks for the four (scheduler, memory, cpu, idle); returns {request: what was granted,
    or 'refused: why'}.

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
        granted["memory"] = _mlockall()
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
    try:
        granted["idle"] = _hold_idle_latency()
    except OSError as err:
        granted["idle"] = f"refused: {err}"
    return granted


def describe(granted):
    """One line of ``request_realtime``'s answer."""
    return "realtime: " + "; ".join(f"{k} {v}" for k, v in granted.items())
