"""The gain condition a tune may impose: (21)-(22) for the proposed controller, checked on every
candidate before it is simulated (``controllers.gain_condition``)."""

from ...controllers.gain_condition import check_gain_condition
from ...errors import ConfigError

# Controllers whose paper derives a gain condition, and the check that states it.
CONDITIONS = {"cnftsm_sta": check_gain_condition}


class GainFilter:
    """``holds(gains)``: every inequality of the condition holds for validated ``gains``."""

    def __init__(self, controller, gain_condition, where="gain_condition"):
        if controller not in CONDITIONS:
            raise ConfigError(
                f"{where}: controller {controller} has no gain condition (the paper "
                f"derives (21)-(22) for {', '.join(CONDITIONS)} only): remove it",
                path=where,
            )
        self.check = CONDITIONS[controller]
        self.delta1, self.delta2 = gain_condition.delta1, gain_condition.delta2

    def rows(self, gains):
        return self.check(gains, self.delta1, self.delta2)

    def holds(self, gains):
        return all(r.holds for r in self.rows(gains))
