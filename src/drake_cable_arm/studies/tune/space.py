"""The search space (docs/tuning.md): normalised coordinates x in [0, 1], one per searched gain
field (shared by every joint) or one per field and joint, mapped to gains mappings. A range
[low, high] with 0 < low and high / low >= 10 is searched in log coordinates (value = low
(high / low)^x), any other linearly (value = low + x (high - low)).
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ...errors import ConfigError


@dataclass(frozen=True)
class Coordinate:
    """One searched number: gain ``field`` of ``joint`` (0-based; None: every joint)."""

    field: str
    joint: Optional[int]
    low: float
    high: float
    log: bool

    @property
    def name(self):
        return self.field if self.joint is None else f"{self.field}[{self.joint}]"

    def value(self, x):
        if self.log:
            return float(self.low * (self.high / self.low) ** x)
        return float(self.low + x * (self.high - self.low))

    def position(self, value):
        """x of ``value`` (outside [0, 1] when the value is outside the range)."""
        if not self.log:
            return (value - self.low) / (self.high - self.low)
        return (
            math.log(value / self.low) / math.log(self.high / self.low) if value > 0 else -math.inf
        )


class SearchSpace:
    """Coordinates of ``search`` ({field: [low, high] or [[low, high], ...] per joint}) over
    the gains mapping ``start`` ({field: list per joint, or a float})."""

    def __init__(self, search, start, num_joints, where="search"):
        self.num_joints = n = num_joints
        # Per-joint fields as one value per joint, so every mapping has the same entries.
        self.start = {k: _per_joint(v, n) if _is_list(v) else v for k, v in start.items()}
        self.coords = []
        for name, ranges in search.items():
            path = f"{where}.{name}"
            if name not in self.start:
                fields = ", ".join(k for k in self.start if k != "L")
                raise ConfigError(f"{path} is not a gain field: use {fields}", path=path)
            if name == "L":
                raise ConfigError(
                    f"{path}: the TDE delay L is a whole number of sample periods, "
                    "not searched; set it in the start gains",
                    path=path,
                )
            if not (
                isinstance(ranges, list) and ranges and all(isinstance(r, list) for r in ranges)
            ):
                self.coords.append(_coordinate(path, name, None, ranges))
            elif len(ranges) != n:
                raise ConfigError(
                    f"{path} has {len(ranges)} ranges but the arm has {n} joints: give one "
                    "[low, high] for all joints or one per joint",
                    path=path,
                )
            else:
                self.coords += [
                    _coordinate(f"{path}[{j}]", name, j, r) for j, r in enumerate(ranges)
                ]

    @property
    def dimension(self):
        return len(self.coords)

    def names(self):
        return [c.name for c in self.coords]

    def inside(self, x):
        return bool(np.all(np.asarray(x) >= 0.0) and np.all(np.asarray(x) <= 1.0))

    def mapping(self, x):
        """The gains mapping at x: ``start`` with every searched value replaced."""
        out = {k: (list(v) if isinstance(v, list) else v) for k, v in self.start.items()}
        for c, xi in zip(self.coords, x):
            values = _per_joint(out[c.field], self.num_joints)
            if c.joint is None:
                values = [c.value(float(xi))] * self.num_joints
            else:
                values[c.joint] = c.value(float(xi))
            out[c.field] = values
        return out

    def position(self, mapping):
        """x of a gains mapping, clipped into [0, 1] (a shared coordinate takes the mean over
        joints of each joint's x)."""
        x = []
        for c in self.coords:
            values = _per_joint(mapping[c.field], self.num_joints)
            joints = range(self.num_joints) if c.joint is None else [c.joint]
            x.append(float(np.mean([np.clip(c.position(values[j]), 0.0, 1.0) for j in joints])))
        return np.array(x)


def _is_list(value):
    return isinstance(value, (list, tuple, np.ndarray))


def _per_joint(value, n):
    values = list(value) if _is_list(value) else [value]
    return [float(v) for v in (values * n if len(values) == 1 else values)]


def _coordinate(path, name, joint, r):
    numbers = isinstance(r, list) and len(r) == 2
    if not (numbers and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)):
        raise ConfigError(
            f"{path} = {r!r} must be [low, high] (numbers) or one such pair per joint", path=path
        )
    low, high = float(r[0]), float(r[1])
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ConfigError(
            f"{path} = [{low:g}, {high:g}] is not a range: low must be below high", path=path
        )
    return Coordinate(name, joint, low, high, low > 0 and high / low >= 10.0)
