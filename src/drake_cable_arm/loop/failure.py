"""Why a run failed, decided by evidence: the failing stretch simulated again under a tight
integrator.

When a run fails (the controller sees an error beyond its divergence limit, the plant state
becomes non-finite or unbounded, or Drake's simulator raises), ``diagnose`` re-simulates the
stretch that failed with ``TIGHT_SIMULATOR`` (error-controlled RK5, accuracy 1e-9) from the
last state ``Checkpoints`` saved at least ``BACKOFF_S`` before the failure (or from the start)
until ``MARGIN_S`` after it, with the same noise, and compares:

- it fails there too: ``ClosedLoopUnstable``; the message names what the loop holds that is
  known to cost stability (a loop delay, a torque limit that engaged, sensor noise) without
  saying it is the cause, and never advises an integrator change;
- it runs cleanly: ``IntegratorFailed``, with how closely the tight run tracks and the settings
  to change.

A controller whose law raises or returns a non-finite or absurd control is caught at that
sample by the controller itself (``controllers.law_check``: a ControllerError); that needs no
re-simulation. The check costs only on failure: a run that does not fail only saves a
``Checkpoints`` state every ``CHECKPOINT_S`` (a copy of a few hundred numbers).
"""

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from ..errors import ClosedLoopUnstable, ControllerError, IntegratorFailed, SimulationDiverged
from ..files import stop_requested

TIGHT_SIMULATOR = SimulatorConfig(
    integration_scheme="runge_kutta5", max_step_size=1e-4, accuracy=1e-9, use_error_control=True
)
CHECKPOINT_S = 0.25  # a state is saved this often (simulated time) ...
BACKOFF_S = 0.5  # ... and the re-simulation starts at least this long before the failure ...
MARGIN_S = 0.5  # ... and runs this long past it (or to the end of the run)
# Plant states beyond these are no motion any arm makes: the run has failed.
ANGLE_BOUND = 1e4  # rad, q and theta
VELOCITY_BOUND = 1e3  # rad/s, v and theta_dot (~10,000 rpm)


@dataclass
class Failure:
    """A failure as observed, before its cause is known: when, which joint (1-based, or
    None), and what was seen, in words."""

    time: float
    joint: int | None
    what: str

    def error(self, setting=""):
        """The SimulationDiverged of this observation, cause not verified."""
        where = f" (joint {self.joint})" if self.joint else ""
        under = f" with simulator {setting}" if setting else ""
        return SimulationDiverged(
            f"simulation failed at t = {self.time:.4f} s{where}{under}: {self.what}",
            time=self.time,
            joint=self.joint,
            detail=self.what,
        )


def describe_simulator(config) -> str:
    """The integrator settings of a SimulatorConfig, in words."""
    how = (
        f"error control, accuracy {config.accuracy:g}, max step {config.max_step_size:g} s"
        if config.use_error_control
        else f"fixed step {config.max_step_size:g} s"
    )
    return f"{config.integration_scheme}, {how}"


def _short(config) -> str:
    """``RK2 at 0.25 ms`` / ``error-controlled RK5 at 1e-09``: a setting in a few words."""
    scheme = config.integration_scheme
    name = (
        "RK" + scheme[-1]
        if scheme.startswith("runge_kutta") and scheme[-1].isdigit()
        else scheme.replace("_", " ")
    )
    if config.use_error_control:
        return f"error-controlled {name} at accuracy {config.accuracy:g}"
    return f"{name} at {config.max_step_size * 1e3:g} ms"


def state_failure(loop, context) -> Failure | None:
    """The Failure of a plant state in ``context`` that is non-finite or beyond
    ANGLE_BOUND / VELOCITY_BOUND, else None."""
    n = loop.arm.num_joints
    x = loop.arm.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
    four = x.size == 4 * n
    bound = (
        np.repeat([ANGLE_BOUND, VELOCITY_BOUND, ANGLE_BOUND, VELOCITY_BOUND], n)
        if four
        else ANGLE_BOUND
    )
    bad = ~np.isfinite(x) | (np.abs(np.nan_to_num(x, nan=np.inf)) > bound)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    name = ("q", "v", "theta", "theta_dot")[i // n] if four else "x"
    joint = i % n + 1 if four else None
    label = f"{name}_{joint}" if four else f"x[{i}]"
    if np.isfinite(x[i]):
        limit = bound[i] if four else ANGLE_BOUND
        unit = "rad/s" if name in ("v", "theta_dot") else "rad"
        what = f"the plant state is unbounded: {label} = {x[i]:.3g} {unit} (beyond {limit:g})"
    else:
        what = f"the plant state is not finite: {label} is {x[i]}"
    return Failure(context.get_time(), joint, what)


def observe(loop, context, err=None) -> Failure:
    """The Failure behind ``err`` (a SimulationDiverged from the controller, a RuntimeError
    from Drake, or None: the run ended with a bad state)."""
    found = state_failure(loop, context)
    if found is not None:
        return found
    if isinstance(err, SimulationDiverged):
        t = err.time if math.isfinite(err.time) else context.get_time()
        return Failure(t, err.joint, err.detail or str(err))
    message = str(err).splitlines()[0] if err is not None else "the run failed"
    return Failure(context.get_time(), None, f"the simulator raised: {message}")


class Checkpoints:
    """The loop's state (time, state, parameters) every CHECKPOINT_S, the last few kept, so
    that a failure can be re-simulated from shortly before it."""

    def __init__(self, loop, keep=4):
        self._free = [loop.diagram.CreateDefaultContext() for _ in range(keep)]
        self._saved = []  # oldest first

    def save(self, context):
        slot = self._free.pop() if self._free else self._saved.pop(0)
        slot.SetTimeStateAndParametersFrom(context)
        self._saved.append(slot)

    def before(self, t):
        """The latest saved context at least BACKOFF_S before ``t``, else None."""
        for slot in reversed(self._saved):
            if slot.get_time() <= t - BACKOFF_S + 1e-12:
                return slot
        return None


# A run whose integrator takes more than this many steps per controller period (an error-
# controlled one, or a fixed step this much finer than the period) is watched step by step.
WATCHED_STEPS_PER_PERIOD = 8
# A watched run stops when the plant's state, its entries' magnitudes summed, passes this (far
# beyond ANGLE_BOUND and VELOCITY_BOUND, which decide a failure as before, and far below where
# its derivatives overflow).
OVERFLOW_GUARD = 1e9


def watch(simulator, loop, config):
    """Makes a run of ``simulator`` (about to advance ``loop`` under ``config``) stoppable and
    bounded between its controller samples, where only C++ runs.

    The controller (Python) runs once a period, and a pending SIGINT/SIGTERM is handled there;
    an integrator that takes many steps per period (error control, or a fixed step below
    period / WATCHED_STEPS_PER_PERIOD) gets a monitor, a Python call after every step, so a
    pending stop is handled within one step, and the plant state is checked there against
    OVERFLOW_GUARD (a SimulationDiverged before it overflows: an error-controlled step on
    non-finite derivatives would shrink for ever). Derivatives that are not finite at the
    start are refused at once, for the same reason."""
    watched = config.use_error_control or (
        config.max_step_size * WATCHED_STEPS_PER_PERIOD < loop.period
    )
    if not watched:
        return
    context = simulator.get_context()
    derivatives = loop.diagram.EvalTimeDerivatives(context).CopyToVector()
    if not np.isfinite(derivatives).all():
        i = int(np.argmax(~np.isfinite(derivatives)))
        raise Failure(
            context.get_time(),
            None,
            f"the plant's time derivatives are not finite (entry {i} is {derivatives[i]}): "
            "its parameters are beyond what double precision holds",
        ).error()

    # Called after every step (tens of thousands in a tight re-simulation), so it does the
    # least: the arm's context looked up once (the simulator's context is its root for the
    # run), the state summed in plain floats (a sum of |x| passes the guard when any entry
    # passes a share of it, and a NaN or inf makes it fail too), one status object.
    state = loop.arm.GetMyContextFromRoot(context).get_continuous_state_vector()
    nothing = EventStatus.DidNothing()

    def monitor(root):
        if not sum(map(abs, state.CopyToVector().tolist())) <= OVERFLOW_GUARD:  # also nan
            found = state_failure(loop, root)
            if found is not None:
                raise found.error()
        return nothing

    simulator.set_monitor(monitor)


def advance(simulator, end, checkpoints, period):
    """``simulator.AdvanceTo(end)``, saving a checkpoint every CHECKPOINT_S (whole samples)."""
    if checkpoints is None:
        simulator.AdvanceTo(end)
        return
    chunk = max(1, int(round(CHECKPOINT_S / period))) * period
    k = int(math.floor(simulator.get_context().get_time() / chunk + 1e-9))
    while True:
        k += 1
        t = k * chunk
        if t >= end - 0.25 * period:
            simulator.AdvanceTo(end)
            return
        simulator.AdvanceTo(t)
        checkpoints.save(simulator.get_context())


def is_tight(config) -> bool:
    """True when ``config`` is already as tight as TIGHT_SIMULATOR."""
    return (
        config.use_error_control
        and config.integration_scheme == TIGHT_SIMULATOR.integration_scheme
        and config.accuracy <= TIGHT_SIMULATOR.accuracy
    )


def resimulate(loop, seed, start, until):
    """Runs ``loop`` under TIGHT_SIMULATOR from ``start`` (a saved context, None: the initial
    state with ``seed``) to ``until``; returns (Failure or None, its context). A
    ControllerError propagates; a Drake error with a bounded state is re-raised."""
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(TIGHT_SIMULATOR, simulator)  # (it resets the time: set state after)
    context = simulator.get_mutable_context()
    context.SetTimeStateAndParametersFrom(
        start if start is not None else loop.CreateDefaultContext(seed)
    )
    try:
        simulator.Initialize()
        watch(simulator, loop, TIGHT_SIMULATOR)
        simulator.AdvanceTo(until)
    except ControllerError:
        raise
    except SimulationDiverged as err:
        if stop_requested():
            raise
        return observe(loop, context, err), context
    except RuntimeError:
        if stop_requested():  # a signal's exception, turned into another by pybind11
            raise
        found = state_failure(loop, context)
        if found is None:
            raise
        return found, context
    return state_failure(loop, context), context


def tracking(loop, context):
    """(largest |q_r - q| in degrees over the logs in ``context``, its joint, its time)."""
    n = loop.arm.num_joints
    ref = loop.loggers["reference"].FindLog(context)
    q = loop.loggers["q"].FindLog(context)
    rows = min(ref.num_samples(), q.num_samples())
    if rows == 0:
        return math.nan, None, math.nan
    e = np.degrees(np.abs(ref.data()[:n, :rows] - q.data()[:, :rows]))
    i, k = np.unravel_index(int(np.argmax(e)), e.shape)
    return float(e[i, k]), int(i) + 1, float(q.sample_times()[k])


def stability_costs(loop, context) -> list[str]:
    """What the loop holds that is known to cost stability: its delay, a torque limit that
    engaged before the failure (from the logs in ``context``), sensor noise."""
    found = []
    actuation = loop.actuation
    if actuation is not None and actuation.delay_samples > 0:
        d = actuation.delay_samples
        found.append(f"loop delay {d} sample{'s' if d > 1 else ''} ({d * loop.period * 1e3:g} ms)")
    if actuation is not None and actuation.tau_max is not None and "tau_m" in loop.loggers:
        log = loop.loggers["tau_m"].FindLog(context)
        if log.num_samples():
            over = np.abs(log.data()) > actuation.tau_max[:, None]
            if over.any():
                j, k = np.argwhere(over)[np.argmin(np.argwhere(over)[:, 1])]
                found.append(
                    f"torque limit engaged (joint {j + 1}, {actuation.tau_max[j]:g} N m, "
                    f"first at t = {log.sample_times()[k]:.3f} s)"
                )
    sensor = getattr(loop, "sensor_config", None)
    noise = [] if sensor is None else list(sensor.noise_std_deg)
    if any(x > 0 for x in noise):
        shown = noise[:1] if len(set(noise)) == 1 else noise  # one value: every joint's
        found.append(f"sensor noise (std {', '.join(f'{x:g}' for x in shown)} deg)")
    return found


def diagnose(loop, context, failure, simulator_config, seed, checkpoints, end):
    """The verified cause of ``failure`` (observed in ``context`` under
    ``simulator_config``): a ClosedLoopUnstable or IntegratorFailed (a ControllerError if the
    tight run meets one). See the module docstring."""
    where = f" (joint {failure.joint})" if failure.joint else ""
    setting = _short(simulator_config)
    costs = stability_costs(loop, context)
    holds = (
        "present in the loop and known to cost stability: " + "; ".join(costs)
        if costs
        else "the loop holds no delay, no engaged torque limit and no sensor noise"
    )
    advice = "no integrator setting changes this: look at the gains, the controller or the loop"
    kwargs = dict(time=failure.time, joint=failure.joint)
    if is_tight(simulator_config):
        return ClosedLoopUnstable(
            f"closed loop unstable at t = {failure.time:.4f} s{where}: {failure.what} under "
            f"the run's own {setting}; {holds}; {advice}",
            detail=f"{failure.what} under {setting}",
            **kwargs,
        )
    start = checkpoints.before(failure.time) if checkpoints is not None else None
    t0 = start.get_time() if start is not None else 0.0
    until = min(failure.time + MARGIN_S, end)
    clock = time.perf_counter()
    tight_failure, tight = resimulate(loop, seed, start, until)
    wall = time.perf_counter() - clock
    tight_setting = _short(TIGHT_SIMULATOR)
    stretch = f"re-simulated from t = {t0:.2f} s in {wall:.1f} s"
    if tight_failure is not None:
        same = (
            "the same way"
            if tight_failure.joint == failure.joint and abs(tight_failure.time - failure.time) < 0.1
            else "too"
        )
        return ClosedLoopUnstable(
            f"closed loop unstable at t = {failure.time:.4f} s{where}: it diverges {same} "
            f"under {tight_setting} (t = {tight_failure.time:.4f} s: {tight_failure.what}; "
            f"{stretch}) as under {setting} ({failure.what}); {holds}; {advice}",
            detail=f"{tight_setting}: {tight_failure.what} at t = {tight_failure.time:.4f} s",
            **kwargs,
        )
    dev, joint, at = tracking(loop, tight)
    step = simulator_config.max_step_size
    return IntegratorFailed(
        f"integrator failed at t = {failure.time:.4f} s{where}: {setting} diverges "
        f"({failure.what}) where {tight_setting} tracks within {dev:.3g} deg through "
        f"t = {until:.4f} s (largest |q_r - q|, joint {joint} at t = {at:.3f} s; {stretch}); "
        f"this is the numerical integration, not the controller: set "
        f"simulator.use_error_control: true or a smaller simulator.max_step_size (e.g. "
        f"{step / 10:g}), and compare with simulate --check-integrator",
        detail=f"{tight_setting} tracks within {dev:.3g} deg",
        **kwargs,
    )
