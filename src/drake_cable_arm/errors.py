"""Exceptions of drake_cable_arm.

Bad input is a ``ConfigError`` (a ValueError): the command line prints it as one line and exits
2 before anything runs. Any other exception escaping a command is a bug, and the command line
prints its traceback (exit 1).

A failed run raises a SimulationDiverged whose class names its verified cause (see
``loop.failure``): ClosedLoopUnstable, IntegratorFailed or ControllerError. Each carries what
the message says as attributes: ``time`` (s), ``joint`` (1-based, or None), ``cause`` (one of
``FAILURE_CAUSES``) and ``detail`` (the evidence, in words).
"""

import math

# The verified causes of a failed run, as campaign and tune rows name them (``failure``).
FAILURE_CAUSES = ("closed_loop", "integrator", "controller_error")


class ConfigError(ValueError):
    """A value, size, name, path or file that the configuration refuses.

    Attributes:
        path: the field by its YAML path (``plant.motor.Ks[0]``, in ``file`` where that is
            set), or the option (``--duration``), that the refusal is about; None where it is
            about no field (a whole file, an arm, a run). Every raise in the package passes it
            (``path=None`` where no field is concerned); it stays optional for plug-ins, and
            is never read out of the message.
        file: the file it came from, where known; else None.
    """

    def __init__(self, message: str, path: str | None = None, file: str | None = None):
        super().__init__(message)
        self.path = path
        self.file = file

    def within(self, prefix: str = "", *, field: str = "", file: str | None = None):
        """This refusal as seen from what holds it: ``prefix`` before the message (the file it
        came from: ``"scenario file 'x.yaml': "``), ``field`` before both the message and the
        path (a study's ``"vary."``), and ``file`` (kept where not given). Raise it ``from
        None``."""
        path = field + self.path if self.path is not None else None
        return type(self)(
            f"{prefix}{field}{self}", path=path, file=self.file if file is None else file
        )

    def renamed(self, path: str):
        """This refusal about the same field named ``path`` where it is read (a controller's
        ``Mbar[0]`` as ``gains.sm_sta.Mbar[0]``): the message opens with its own ``path``
        (``check_scalar``'s and ``joint_vector``'s do), which ``path`` replaces."""
        message = str(self)
        if self.path and message.startswith(self.path):
            message = message[len(self.path) :]
        else:
            message = f": {message}"
        return type(self)(f"{path}{message}", path=path, file=self.file)

    def __reduce__(self):  # path and file survive pickling (process pools)
        return _rebuild_config, (type(self), str(self), self.path, self.file)


def _rebuild_config(cls, message, path, file):
    return cls(message, path=path, file=file)


class SimulationDiverged(RuntimeError):
    """The closed loop left the region where its results mean anything (the message says when
    and which joint). Raised as such only before its cause is verified; a run raises one of
    its subclasses.

    Attributes:
        time: when, s (NaN: unknown). joint: which joint, 1-based (None: unknown).
        cause: "" here, else one of FAILURE_CAUSES. detail: the evidence, in words.
    """

    cause = ""

    def __init__(self, message, *, time=math.nan, joint=None, detail=""):
        super().__init__(message)
        self.time = float(time)
        self.joint = joint
        self.detail = detail

    def __reduce__(self):  # keyword attributes survive pickling (process pools)
        return _rebuild, (type(self), str(self), self.time, self.joint, self.detail)


def _rebuild(cls, message, time, joint, detail):
    return cls(message, time=time, joint=joint, detail=detail)


class ClosedLoopUnstable(SimulationDiverged):
    """The closed loop itself is unstable: it diverges the same way under a tight,
    error-controlled integrator (the message gives that evidence and what the loop holds that
    is known to cost stability); no integrator setting fixes it."""

    cause = "closed_loop"


class IntegratorFailed(SimulationDiverged):
    """The numerical integration of the plant failed: a tight, error-controlled integrator
    runs the same stretch cleanly, so the simulator settings, not the controller, are at
    fault (the message says when, with which settings, and what to change)."""

    cause = "integrator"


class ControllerError(SimulationDiverged):
    """A controller's law raised, or returned something that is not a finite control of
    sensible size (or not ``(u, s, integrals)``), at one sample: the message names the
    controller, the time, the joint and the inputs it was given.

    Attributes (beyond SimulationDiverged's): controller: its name; inputs: {name: value}
    of what the law was given at that sample.
    """

    cause = "controller_error"

    def __init__(self, message, *, controller="", inputs=None, **kwargs):
        super().__init__(message, **kwargs)
        self.controller = controller
        self.inputs = dict(inputs or {})

    def __reduce__(self):
        return _rebuild_controller, (
            str(self),
            self.time,
            self.joint,
            self.detail,
            self.controller,
            self.inputs,
        )


def _rebuild_controller(message, time, joint, detail, controller, inputs):
    return ControllerError(
        message, time=time, joint=joint, detail=detail, controller=controller, inputs=inputs
    )


class OutputError(OSError):
    """A run's outputs could not be written (disk full, permissions); the message, one line,
    names the file, and the files that were there are unchanged."""


class RunStopped(RuntimeError):
    """A job that could not go on (a worker process killed, every Dask worker lost) or a study
    that found no answer it can stand by (a tune with no feasible candidate). The message, one
    line, says what happened and what was kept; the command line exits 3."""
