"""Exceptions of drake_cable_arm.

Bad input is a ``ConfigError`` (a ValueError): the command line prints it as one line and exits
2 before anything runs. Any other exception escaping a command is a bug, and the command line
prints its traceback (exit 1).
"""

import re

# The field a message starts with: ``plant.motor.Ks[0] = ...``, ``--duration = ...``,
# optionally after the file it is in (``scenario file 'x.yaml': ...``).
_FIELD = re.compile(
    r"^(?:[\w ]*file '[^']*': )?(--[\w-]+|[A-Za-z_][\w-]*(?:\.[\w-]+|\[\d+\])*)"
    r"(?= (?:=|is|has|must|and|in|:)\b| =)"
)


class ConfigError(ValueError):
    """A value, size, name, path or file that the configuration refuses.

    Attributes:
        path: the field by its YAML path (``plant.motor.Ks[0]``), or the option
            (``--duration``), where the message names one; else None.
        file: the file it came from, where known; else None.
    """

    def __init__(self, message: str, path: str | None = None, file: str | None = None):
        super().__init__(message)
        if path is None:
            match = _FIELD.match(message)
            path = match.group(1) if match else None
        self.path = path
        self.file = file


class SimulationDiverged(RuntimeError):
    """The closed loop left the region where its results mean anything (the message says when
    and which joint)."""


class IntegratorFailed(SimulationDiverged):
    """The numerical integration of the plant failed (its state became non-finite or grew
    without bound): the simulator settings, not the controller, are at fault (the message
    says when, with which settings, and what to change)."""


class OutputError(OSError):
    """A run's outputs could not be written (disk full, permissions); the message, one line,
    names the file, and the files that were there are unchanged."""
