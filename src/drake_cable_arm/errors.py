"""Exceptions of drake_cable_arm."""


class SimulationDiverged(RuntimeError):
    """The closed loop left the region where its results mean anything (the message says when
    and which joint)."""
