"""What the package knows of one controller (``ControllerSpec``): the data a plug-in provides."""

from dataclasses import dataclass

from .law import ControlLaw


@dataclass(frozen=True)
class ControllerSpec:
    """Everything the package knows of one controller: adding a controller means writing one
    of these (figures, tables, the CLI and the benchmark read it from here; see
    ``controllers.registry`` for how a plug-in is found).

    Attributes:
        law: the per-joint ControlLaw the shared TdeController runs.
        gains_type: its gains dataclass: every field has a default, per-joint fields are lists
            (one value means every joint), ``L`` the TDE delay in seconds, ``Mbar`` per joint;
            a ``validated(num_joints)`` method (or a ``LIMITS`` dict for ``validated_gains``).
        presets: named gain sets, {name: gains_type instance}.
        title: its name in figures and tables (as the paper names it).
        color: its matplotlib colour in every figure (None: the figures assign one).
        name: its name in file names and tables (None: ``law.name``).
        sliding_unit: the unit of its sliding variable s (figures and CSV headers): "rad/s"
            for s = e_d + ... (eqs. 10, 12), "rad" for s = e + ... (eq. 35).
    """

    law: ControlLaw
    gains_type: type
    presets: dict[str, object]
    title: str
    color: str | None = None
    name: str | None = None
    sliding_unit: str = "rad/s"

    @property
    def key(self) -> str:
        """The name its outputs are filed under: ``name`` or else the law's name."""
        return self.name or self.law.name
