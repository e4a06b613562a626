"""The bridge's wire format: Drake's shipped iiwa LCM types on one channel pair, and the LCM URL.

A driver publishes ``lcmt_iiwa_status`` on ``CABLE_ARM_STATUS`` at every sample t_k = k h; a
controller answers each with one ``lcmt_iiwa_command`` on ``CABLE_ARM_COMMAND`` (the iiwa
driver's own convention, as drake/examples/hardware_sim and the manipulation station use it):

=============================== ============================================================
lcmt_iiwa_status field          meaning here
=============================== ============================================================
utime                           t_k in microseconds of the driver's clock (k h)
num_joints                      n
joint_position_measured         q_k as the sensors read it (the scenario's encoder model)
joint_velocity_estimated        the velocity estimate at t_k (backward difference, or true)
joint_torque_commanded          tau_m applied on [t_k-1, t_k) (after limits and watchdog)
joint_torque_measured           the cable torque tau_s at the link at t_k
joint_position_commanded,       zeros (no position servo: a torque-driven arm)
joint_position_ipo,
joint_torque_external
=============================== ============================================================

=============================== ============================================================
lcmt_iiwa_command field         meaning here
=============================== ============================================================
utime                           the ``utime`` of the status this command answers
num_joints, joint_position      0 and empty (torque only)
num_torques, joint_torque       n and tau_m in N m
=============================== ============================================================

Decoding checks everything a receiver relies on (LCM fingerprint, sizes, finiteness) and
raises ``MessageError``; the nodes count such messages and ignore them.
"""

import ipaddress
import re
import struct
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status

from ..errors import ConfigError

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
STATUS_CHANNEL = "CABLE_ARM_STATUS"
COMMAND_CHANNEL = "CABLE_ARM_COMMAND"

_URL = re.compile(r"^udpm://(?P<group>[^:/?]+):(?P<port>[^?/]+)(\?(?P<options>.*))?$")
_OPTIONS = {"ttl": (0, 255), "recv_buf_size": (1, 2**31 - 1)}
URL_FORM = "udpm://GROUP:PORT[?ttl=N] (GROUP an IPv4 multicast address, 224.0.0.0/4)"


class MessageError(ValueError):
    """A received message that cannot be used (foreign type, wrong size, non-finite)."""


def check_lcm_url(url, field="--lcm"):
    """Returns ``url`` when it is a UDP multicast LCM URL this bridge can open; ValueError
    naming ``field``, the value and what is allowed otherwise. (The LCM C library only prints
    its complaint and hands back a dead instance, so the URL is checked before it is opened.)
    """
    match = _URL.match(str(url))
    if match is None:
        raise ConfigError(f"{field} = {url!r} is not allowed: give {URL_FORM}")
    try:
        group = ipaddress.IPv4Address(match["group"])
    except ValueError:
        group = None
    if group is None or not group.is_multicast:
        raise ConfigError(
            f"{field} = {url!r}: group {match['group']!r} is not an IPv4 "
            "multicast address (224.0.0.0 to 239.255.255.255)"
        )
    port = match["port"]
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ConfigError(
            f"{field} = {url!r}: port {port!r} is outside the allowed range [1, 65535]"
        )
    for option in filter(None, (match["options"] or "").split("&")):
        key, _, value = option.partition("=")
        if key not in _OPTIONS:
            raise ConfigError(
                f"{field} = {url!r}: option {key!r} is unknown: choose one of {', '.join(_OPTIONS)}"
            )
        low, high = _OPTIONS[key]
        if not value.isdigit() or not low <= int(value) <= high:
            raise ConfigError(
                f"{field} = {url!r}: {key} = {value!r} is outside the allowed range [{low}, {high}]"
            )
    return str(url)


def open_lcm(url=DEFAULT_LCM_URL, field="--lcm"):
    """A pydrake ``DrakeLcm`` on ``url`` (checked first; a failure to open is a ValueError)."""
    from pydrake.lcm import DrakeLcm

    check_lcm_url(url, field)
    try:
        return DrakeLcm(url)
    except RuntimeError as err:
        raise ConfigError(
            f"{field} = {url!r} cannot be opened: {str(err).splitlines()[0]}"
        ) from None


@dataclass
class Status:
    """One decoded status: t in s, and per-joint arrays (see the module table)."""

    utime: int
    q: np.ndarray
    v: np.ndarray
    tau_applied: np.ndarray
    tau_s: np.ndarray

    @property
    def t(self):
        return self.utime * 1e-6


@dataclass
class Command:
    """One decoded command: the status time it answers and tau_m."""

    utime: int
    tau: np.ndarray


def utime_of(t):
    """t in s as the integer microseconds LCM carries."""
    return round(t * 1e6)


def encode_status(utime, q, v, tau_applied, tau_s):
    """The bytes of one lcmt_iiwa_status (see the module table)."""
    msg = lcmt_iiwa_status()
    n = len(q)
    msg.utime, msg.num_joints = int(utime), n
    msg.joint_position_measured = [float(x) for x in q]
    msg.joint_velocity_estimated = [float(x) for x in v]
    msg.joint_torque_commanded = [float(x) for x in tau_applied]
    msg.joint_torque_measured = [float(x) for x in tau_s]
    zeros = [0.0] * n
    msg.joint_position_commanded = msg.joint_position_ipo = msg.joint_torque_external = zeros
    return msg.encode()


def encode_command(utime, tau):
    """The bytes of one torque-only lcmt_iiwa_command answering the status at ``utime``."""
    msg = lcmt_iiwa_command()
    msg.utime, msg.num_joints, msg.joint_position = int(utime), 0, []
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
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise MessageError(f"{name} is not finite: {arr.tolist()}")
    return arr


def decode_status(data, num_joints):
    """A Status from bytes; MessageError unless it is an lcmt_iiwa_status of ``num_joints``
    finite joints with a non-negative time."""
    msg = _decode(lcmt_iiwa_status, data)
    if msg.num_joints != num_joints:
        raise MessageError(f"status num_joints = {msg.num_joints}, expected {num_joints}")
    if msg.utime < 0:
        raise MessageError(f"status utime = {msg.utime} is negative")
    n = num_joints
    return Status(
        msg.utime,
        _finite("joint_position_measured", msg.joint_position_measured, n),
        _finite("joint_velocity_estimated", msg.joint_velocity_estimated, n),
        _finite("joint_torque_commanded", msg.joint_torque_commanded, n),
        _finite("joint_torque_measured", msg.joint_torque_measured, n),
    )


def decode_command(data, num_joints):
    """A Command from bytes; MessageError unless it is an lcmt_iiwa_command with
    ``num_joints`` finite torques."""
    msg = _decode(lcmt_iiwa_command, data)
    if msg.num_torques != num_joints:
        raise MessageError(f"command num_torques = {msg.num_torques}, expected {num_joints}")
    tau = _finite("joint_torque", msg.joint_torque, num_joints)
    if msg.utime < 0:
        raise MessageError(f"command utime = {msg.utime} is negative")
    return Command(msg.utime, tau)
