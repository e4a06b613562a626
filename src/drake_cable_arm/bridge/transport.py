"""LCM for both nodes, through the ``lcm`` package's own binding, which queues every message
(pydrake's ``DrakeLcm`` keeps one unhandled message per subscription, the oldest, and drops the
rest): each cycle a node takes *all* pending messages, in arrival order, with their receipt
times, and acts on the newest valid one."""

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
        if url != "memq://":
            check_lcm_url(url, field)
        try:
            self.lcm = lcm.LCM(url)
        except (OSError, RuntimeError) as err:
            raise ConfigError(f"{field} = {url!r} cannot be opened: {err}") from None
        self.url = url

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
