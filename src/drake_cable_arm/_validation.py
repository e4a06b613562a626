"""Shared input checks: every bad value is refused with its field name, value and allowed range."""

import math

import numpy as np

from .errors import ConfigError

# The sizes that allocate, bounded once here so that a file is refused at load (``validate``)
# rather than by a MemoryError when the run is built: samples of delay a loop or a TDE holds
# (100 s at the 1 kHz controller rate), and the TDE's delay L in seconds.
MAX_DELAY_SAMPLES = 100_000
MAX_TDE_DELAY_S = 10.0


def joint_vector(name, value, num_joints, *, low=None, high=None, low_open=True, high_open=True):
    """Returns ``value`` as a float array of length ``num_joints``.

    A scalar is broadcast to every joint. Raises ValueError naming ``name`` when the length
    differs from ``num_joints``, an entry is not finite, or an entry lies outside
    (low, high) (with the ends open or closed as requested).
    """
    arr = np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)
    if arr.size == 1 and num_joints != 1:
        arr = np.full(num_joints, arr[0])
    if arr.size != num_joints:
        raise ConfigError(
            f"{name} has {arr.size} values {arr.tolist()} but the arm has {num_joints} "
            f"joints: give one value per joint or a single scalar",
            path=name,
        )
    for i, x in enumerate(arr):
        check_scalar(f"{name}[{i}]", x, low=low, high=high, low_open=low_open, high_open=high_open)
    return arr


def check_scalar(name, value, *, low=None, high=None, low_open=True, high_open=True):
    """Raises ValueError unless ``value`` is a finite number inside the stated range."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} = {value!r} is not a number", path=name) from None
    if not math.isfinite(x):
        raise ConfigError(f"{name} = {x} is not finite", path=name)
    ok_low = low is None or (x > low if low_open else x >= low)
    ok_high = high is None or (x < high if high_open else x <= high)
    if not (ok_low and ok_high):
        raise ConfigError(
            f"{name} = {x:g} is outside the allowed range "
            f"{describe_range(low, high, low_open, high_open)}",
            path=name,
        )
    return x


def describe_range(low, high, low_open=True, high_open=True):
    left = "-inf" if low is None else f"{low:g}"
    right = "inf" if high is None else f"{high:g}"
    lb = "(" if (low is None or low_open) else "["
    rb = ")" if (high is None or high_open) else "]"
    return f"{lb}{left}, {right}{rb}"
