"""LCM for both nodes, through the ``lcm`` package's own binding, which queues every message
(pydrake's ``DrakeLcm`` keeps one unhandled message per subscription, the oldest, and drops the
rest): each cycle a node takes *all* pending messages, in arrival order, with their receipt
times, and acts on the newest valid one.

Opening a bus checks what the LCM C library would only print (on stderr, handing back a dead
instance): no route to the multicast group (``connect: Network is unreachable``), and the
port held by another program (``bind: Address already in use``) are one ConfigError each,
naming the URL, with what the library said and what to do.
"""

import contextlib
import os
import socket
import sys
import tempfile
import time

import lcm

from ..errors import ConfigError
from .messages import DEFAULT_LCM_URL, check_lcm_url

QUEUE_CAPACITY = 10000  # messages held per channel between two cycles (LCM's default is 30)


class LcmBus:
    """An LCM instance whose subscriptions collect (receipt time, bytes) pairs.

    Args:
        url: an LCM URL: udpm (checked, see ``messages.check_lcm_url``) or ``memq://`` (the
            in-process provider, for tests).
        field: the option name that errors name.
    """

    def __init__(self, url=DEFAULT_LCM_URL, field="--lcm"):
        self.url = url
        if url == "memq://":
            self.lcm = lcm.LCM(url)
            return
        group, port = _group_and_port(check_lcm_url(url, field))
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                probe.connect((group, port))  # sends nothing: asks the kernel for a route
        except OSError as err:
            raise ConfigError(
                f"{field} = {url!r}: no route to the multicast group {group} ({err.strerror}): "
                "LCM needs one, e.g. `sudo ip route add 224.0.0.0/4 dev lo` (loopback)",
                path=field,
            ) from None
        with _c_stderr() as said:
            try:
                self.lcm = lcm.LCM(url)
                fileno = self.lcm.fileno()  # binds the receiving socket now, not at subscribe
            except (OSError, RuntimeError) as err:
                self.lcm, fileno, failure = None, -1, str(err)
        if fileno < 0:
            library = "; ".join(line.strip() for line in said.text.splitlines() if line.strip())
            reason = library or (failure if self.lcm is None else "no receiving socket")
            hint = (
                f"port {port} is in use by another program: choose another port"
                if "in use" in reason
                else "cannot be opened"
            )
            raise ConfigError(f"{field} = {url!r}: {hint} ({reason})", path=field)

    def subscribe(self, channel):
        """An Inbox collecting ``channel`` from now on (each subscriber has its own)."""
        inbox = Inbox(channel)
        sub = self.lcm.subscribe(channel, inbox.add)
        sub.set_queue_capacity(QUEUE_CAPACITY)
        return inbox

    def publish(self, channel, data):
        self.lcm.publish(channel, data)

    def poll(self, timeout=0.0):
        """Handles every pending message; when none is pending, waits up to ``timeout`` s for
        one first. Returns the number handled."""
        count = 0
        try:
            if timeout > 0 and self.lcm.handle_timeout(max(int(timeout * 1e3), 1)) > 0:
                count += 1
            while self.lcm.handle_timeout(0) > 0:
                count += 1
        except OSError:  # the wait was interrupted by a signal (SIGINT, SIGTERM): stop asks
            pass
        return count


def _group_and_port(url):
    address = url.split("://", 1)[1].split("?", 1)[0]
    group, port = address.rsplit(":", 1)
    return group, int(port)


class _Said:
    text = ""


@contextlib.contextmanager
def _c_stderr():
    """Collects what C code writes on file descriptor 2 meanwhile (``said.text``), so that the
    LCM library's complaints become part of one error line instead of lines of their own."""
    said = _Said()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            captured.seek(0)
            said.text = captured.read().decode(errors="replace")


class Inbox:
    """The messages of one subscription: (receipt time, bytes), in arrival order."""

    def __init__(self, channel):
        self.channel, self._items = channel, []

    def add(self, _channel, data):
        self._items.append((time.perf_counter(), data))

    def take(self):
        """The pairs collected since the last take."""
        out, self._items = self._items, []
        return out
