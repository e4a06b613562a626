"""Exceptions of drake_cable_arm."""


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


class ConfigError(ValueError):
    """Bad input: a value of a file or of the command line that is not allowed. The message,
    one line, names it by ``path`` (its YAML path, e.g. ``plant.motor.Ks[1]``, or the option,
    e.g. ``--workers``), its value and what is allowed; the command line exits 2."""

    def __init__(self, message, path=""):
        super().__init__(message)
        self.path = path


class RunStopped(RuntimeError):
    """A job that could not go on (a worker process killed, every Dask worker lost) or a study
    that found no answer it can stand by (a tune with no feasible candidate). The message, one
    line, says what happened and what was kept; the command line exits 3."""
