"""Can the integrator setting of a scenario be trusted? Its run against a tight one.

``check_integrator`` runs (the first seconds of) a scenario's loop a second time with
``TIGHT_SIMULATOR`` (error-controlled RK5, accuracy 1e-9) and reports the largest deviation
of q between the two, in degrees; above ``WARN_DEG`` the setting is not accurate enough for
this scenario. Both runs see the same noise (the same seed): only the integration differs.
"""

from dataclasses import dataclass

import numpy as np

from ..scenario.run_spec import RunSpec
from .closed_loop import MakeClosedLoop
from .failure import TIGHT_SIMULATOR, describe_simulator
from .simulate import run_loop

WARN_DEG = 1e-3


@dataclass
class IntegratorCheck:
    """The result of ``check_integrator``.

    Attributes:
        duration: the simulated time compared, s.
        setting: the scenario's simulator settings, in words; tight: the reference's.
        max_dev_deg: max over t and joints of |q - q_tight|, degrees.
        joint: where it is (1-based), and time: when, s.
        tight_wall_s: the tight run's wall time, s.
    """

    duration: float
    setting: str
    tight: str
    max_dev_deg: float
    joint: int
    time: float
    tight_wall_s: float

    @property
    def trusted(self) -> bool:
        return self.max_dev_deg <= WARN_DEG

    def report(self) -> str:
        """One line, then a warning line when the setting is not trusted."""
        line = (
            f"integrator check over the first {self.duration:g} s: largest |q - q_tight| "
            f"= {self.max_dev_deg:.3g} deg (joint {self.joint}, t = {self.time:.3f} s); "
            f"simulator {self.setting} against {self.tight} "
            f"({self.tight_wall_s:.1f} s)"
        )
        if self.trusted:
            return line
        return line + (
            f"\nwarning: the deviation exceeds {WARN_DEG:g} deg: this integrator "
            "setting is not accurate for this scenario; set a smaller "
            "simulator.max_step_size or simulator.use_error_control: true"
        )


def check_integrator(
    run: RunSpec, duration: float = 2.0, logs: dict | None = None
) -> IntegratorCheck:
    """Compares q of the resolved ``run`` over [0, duration] (cut to the run's duration)
    under its simulator settings against TIGHT_SIMULATOR.

    Args:
        run: the RunSpec (``scenario.resolve_run``).
        duration: the stretch compared, s.
        logs: aligned logs of the run with its own settings already made (at least
            ``duration`` long), to be reused instead of running it again.
    """
    scenario = run.scenario
    duration = min(duration, run.duration)
    loop = MakeClosedLoop(run)
    rows = int(round(duration / scenario.period)) + 1
    if logs is None or logs["q"].shape[0] < rows:
        logs, _ = run_loop(loop, duration, scenario.simulator, scenario.seed)
    tight, wall = run_loop(loop, duration, TIGHT_SIMULATOR, scenario.seed, diagnose=False)
    dev = np.degrees(np.abs(logs["q"][:rows] - tight["q"][:rows]))
    k, i = np.unravel_index(int(np.argmax(dev)), dev.shape)
    return IntegratorCheck(
        duration,
        describe_simulator(scenario.simulator),
        describe_simulator(TIGHT_SIMULATOR),
        float(dev[k, i]),
        int(i) + 1,
        float(tight["t"][k]),
        wall,
    )
