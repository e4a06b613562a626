"""The bridge's wire format: Drake's shipped iiwa LCM types on one channel pair, and the LCM URL.

A driver publishes ``lcmt_iiwa_status`` on ``CABLE_ARM_STATUS`` at every sample; a controller
answers the newest with one ``lcmt_iiwa_command`` on ``CABLE_ARM_COMMAND``. docs/hardware.md
holds the field tables and every deviation from Drake's documented iiwa conventions; in short:

* status ``utime`` is the run's trajectory clock t_k (0 until the first command); the torque
  fields carry the motor torque tau_m applied and the cable torque tau_s at the link, signed
  +tau (Drake's iiwa driver reports its own sign convention); ``joint_position_ipo`` carries
  the header [run id, driver state, 0 ...] instead of interpolated positions;
* command ``joint_torque`` is the full motor torque (not gravity-compensated as in Drake's iiwa
  torque mode) and ``joint_position`` the header [run id answered, controller id] instead of
  positions (``num_joints`` = 2 whatever the arm).

Decoding checks everything a receiver relies on (LCM fingerprint, sizes, header, finiteness)
and raises ``MessageError``; the nodes count such messages and refuse them.
"""

import ipaddress
import math
import random
import re
import struct
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status

from ..errors import ConfigError

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
STATUS_CHANNEL = "CABLE_ARM_STATUS"
COMMAND_CHANNEL = "CABLE_ARM_COMMAND"

# The driver's state over the interval that ends at a status (its joint_position_ipo[1]).
RUNNING, WAITING, HELD, STOPPED = 0, 1, 2, 3
STATE_NAMES = {RUNNING: "running", WAITING: "waiting", HELD: "held", STOPPED: "stopped"}
MAX_ID = 2**31 - 1  # run and controller ids are whole numbers in [1, MAX_ID], exact as doubles

_URL = re.compile(r"^udpm://(?P<group>[^:/?]+):(?P<port>[^?/]+)(\?(?P<options>.*))?$")
_OPTIONS = {"ttl": (0, 255), "recv_buf_size": (1, 2**31 - 1)}
URL_FORM = "udpm://GROUP:PORT[?ttl=N] (GROUP an IPv4 multicast address, 224.0.0.0/4)"


class MessageError(ValueError):
    """A received message that cannot be used (foreign type, wrong size, bad header)."""


def new_id():
    """A random run or controller id in [1, MAX_ID]."""
    return random.SystemRandom().randint(1, MAX_ID)


def check_lcm_url(url, field="--lcm"):
    """Returns ``url`` when it is a UDP multicast LCM URL this bridge can open; ConfigError
    naming ``field``, the value and what is allowed otherwise. (The LCM C library only prints
    its complaint and hands back a dead instance, so the URL is checked before it is opened.)
    """
    match = _URL.match(str(url))
    if match is None:
        raise ConfigError(f"{field} = {url!r} is not allowed: give {URL_FORM}", path=field)
    try:
        group = ipaddress.IPv4Address(match["group"])
    except ValueError:
        group = None
    if group is None or not group.is_multicast:
        raise ConfigError(
            f"{field} = {url!r}: group {match['group']!r} is not an IPv4 "
            "multicast address (224.0.0.0 to 239.255.255.255)",
            path=field,
        )
    port = match["port"]
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ConfigError(
            f"{field} = {url!r}: port {port!r} is outside the allowed range [1, 65535]", path=field
        )
    for option in filter(None, (match["options"] or "").split("&")):
        key, _, value = option.partition("=")
        if key not in _OPTIONS:
            raise ConfigError(
                f"{field} = {url!r}: option {key!r} is unknown: "
                f"choose one of {', '.join(_OPTIONS)}",
                path=field,
            )
        low, high = _OPTIONS[key]
        if not value.isdigit() or not low <= int(value) <= high:
            raise ConfigError(
                f"{field} = {url!r}: {key} = {value!r} is outside the allowed range "
                f"[{low}, {high}]",
                path=field,
            )
    return str(url)


@dataclass
class Status:
    """One decoded status: the run's time t_k (``utime``, us), per-joint arrays, and the
    header: ``run`` (the driver run's id) and ``state`` (over [t_k-1, t_k): RUNNING on the
    controller's commands, WAITING for the first one, HELD by the safe behaviour, STOPPED)."""

    utime: int
    q: np.ndarray
    v: np.ndarray
    tau_applied: np.ndarray
    tau_s: np.ndarray
    run: int = 1
    state: int = RUNNING

    @property
    def t(self):
        return self.utime * 1e-6


@dataclass
class Command:
    """One decoded command: the run and status time it answers, tau_m, and who sent it.
    ``finite`` is False for a command whose torques are not all finite (never applied)."""

    utime: int
    tau: np.ndarray
    run: int = 1
    controller: int = 1
    finite: bool = True


def utime_of(t):
    """t in s as the integer microseconds LCM carries."""
    return round(t * 1e6)


def encode_status(utime, q, v, tau_applied, tau_s, run=1, state=RUNNING):
    """The bytes of one lcmt_iiwa_status (see the module docstring); needs 2 joints or more
    (the header takes two entries of joint_position_ipo)."""
    msg = lcmt_iiwa_status()
    n = len(q)
    if n < 2:
        raise ConfigError(f"the bridge needs an arm of 2 joints or more, not {n}", path=None)
    msg.utime, msg.num_joints = int(utime), n
    msg.joint_position_measured = [float(x) for x in q]
    msg.joint_velocity_estimated = [float(x) for x in v]
    msg.joint_torque_commanded = [float(x) for x in tau_applied]
    msg.joint_torque_measured = [float(x) for x in tau_s]
    msg.joint_position_commanded = msg.joint_torque_external = [0.0] * n
    msg.joint_position_ipo = [float(run), float(state)] + [0.0] * (n - 2)
    return msg.encode()


def encode_command(utime, tau, run=1, controller=1):
    """The bytes of one torque-only lcmt_iiwa_command answering the status of run ``run`` at
    ``utime``, sent by controller ``controller``."""
    msg = lcmt_iiwa_command()
    msg.utime, msg.num_joints = int(utime), 2
    msg.joint_position = [float(run), float(controller)]
    msg.num_torques = len(tau)
    msg.joint_torque = [float(x) for x in tau]
    return msg.encode()


def _decode(lcm_type, data):
    try:
        return lcm_type.decode(data)
    except (ValueError, struct.error, IndexError, TypeError) as err:  # what lcm-gen's raise
        raise MessageError(f"not a {lcm_type.__name__} ({len(data)} bytes): {err}") from None


def _finite(name, values, n):
    if len(values) != n:
        raise MessageError(f"{name} has {len(values)} values, expected {n}")
    if not all(map(math.isfinite, values)):  # plain floats: faster than numpy for a few
        raise MessageError(f"{name} is not finite: {list(values)}")
    return np.array(values, dtype=float)


def _identity(name, x):
    if not (np.isfinite(x) and x == int(x) and 1 <= x <= MAX_ID):
        raise MessageError(f"{name} = {float(x):g} is not an id in [1, {MAX_ID}]")
    return int(x)


def decode_status(data, num_joints):
    """A Status from bytes; MessageError unless it is an lcmt_iiwa_status of ``num_joints``
    finite joints with a non-negative time and a valid header."""
    msg = _decode(lcmt_iiwa_status, data)
    if msg.num_joints != num_joints:
        raise MessageError(f"status num_joints = {msg.num_joints}, expected {num_joints}")
    if msg.utime < 0:
        raise MessageError(f"status utime = {msg.utime} is negative")
    n = num_joints
    header = _finite("joint_position_ipo", msg.joint_position_ipo, n)
    state = header[1]
    if state not in STATE_NAMES:
        raise MessageError(f"status state = {float(state):g} is unknown")
    return Status(
        msg.utime,
        _finite("joint_position_measured", msg.joint_position_measured, n),
        _finite("joint_velocity_estimated", msg.joint_velocity_estimated, n),
        _finite("joint_torque_commanded", msg.joint_torque_commanded, n),
        _finite("joint_torque_measured", msg.joint_torque_measured, n),
        _identity("status run id", header[0]),
        int(state),
    )


def decode_command(data, num_joints):
    """A Command from bytes; MessageError unless it is an lcmt_iiwa_command with a valid header
    and ``num_joints`` torques. Non-finite torques decode with ``finite = False`` (and the
    torques as NaN) so that the driver can count them and apply its safe behaviour."""
    msg = _decode(lcmt_iiwa_command, data)
    if msg.num_torques != num_joints:
        raise MessageError(f"command num_torques = {msg.num_torques}, expected {num_joints}")
    if msg.num_joints != 2:
        raise MessageError(f"command num_joints = {msg.num_joints}, expected 2 (the header)")
    if msg.utime < 0:
        raise MessageError(f"command utime = {msg.utime} is negative")
    run = _identity("command run id", msg.joint_position[0])
    controller = _identity("command controller id", msg.joint_position[1])
    tau = np.array(msg.joint_torque, dtype=float)
    finite = all(map(math.isfinite, msg.joint_torque))
    return Command(
        msg.utime, tau if finite else np.full(num_joints, np.nan), run, controller, finite
    )
