"""Running one closed loop with Drake's Simulator, aligning its logs, and saving them.

Log alignment: the VectorLogSinks publish every controller period h. A publish event at t_k
sees the state *before* the discrete update at t_k, so the controller signals it records
(tau_m, s, H_hat) are those computed at t_k-1, while q, theta and the reference are the values
at t_k. ``aligned_logs`` shifts the controller signals back by one sample so that row k holds
everything at t_k (the loop is run one period past the end to record the last row). The same
holds for ``tau_applied``, the torque that reached the plant over [t_k, t_k+1) (tau_m itself
when the loop has no delay and no torque limit).

A run whose plant state becomes non-finite or unbounded (an angle beyond ``ANGLE_BOUND`` rad or
a velocity beyond ``VELOCITY_BOUND`` rad/s, motion no arm makes) is reported as
IntegratorFailed, naming the simulator settings and what to change, rather than as a
controller that diverged.
"""

import dataclasses
import hashlib
import json
import math
import numbers
import os
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Context

from ..controllers import controller_name, find_spec, gains_to_mapping
from ..controllers.gains import describe_source, scenario_gains_source
from ..errors import IntegratorFailed, SimulationDiverged
from ..files import check_outputs
from ..scenario.schema import MAX_DURATION, MetricsConfig, Scenario
from .closed_loop import ClosedLoop, build_scenario_loop
from .run_files import run_file_names, write_run_files
from .signals import PLANT_SIDE, add_lumped_dynamics, controller_mbar

# The arrays of every saved run, N x n (units: loop.signals.SIGNAL_UNITS).
SIGNALS = (
    "q_ref", "q", "q_meas", "v", "v_hat", "qdd", "theta",
    "tau_m", "tau_applied", "s", "H_hat", "H_true",
)  # fmt: skip
# Plant states beyond these are no motion a controller produced (the controller stops a run
# at |e| > 2 pi, checked every sample): the integrator has failed.
ANGLE_BOUND = 1e4  # rad, q and theta
VELOCITY_BOUND = 1e3  # rad/s, v and theta_dot (~10,000 rpm)


def aligned_logs(loop: ClosedLoop, context: Context, num_samples: int) -> dict[str, np.ndarray]:
    """Arrays of ``num_samples`` rows at t_k = k h: t (N,), q_ref, q, theta, tau_m,
    tau_applied, s, H_hat, the ``loop.signals`` (q_meas, v_hat, v, qdd at t_k; H_true)."""
    n = loop.arm.num_joints
    logs = {name: sink.FindLog(context) for name, sink in loop.loggers.items()}
    times = logs["q"].sample_times()
    if times.size < num_samples + 1:
        raise RuntimeError(f"expected {num_samples + 1} log samples, found {times.size}")
    out = {"t": times[:num_samples].copy()}
    out["q_ref"] = logs["reference"].data()[:n, :num_samples].T.copy()
    out["q_ref_d"] = logs["reference"].data()[n : 2 * n, :num_samples].T.copy()
    for name in ("q", "theta", *PLANT_SIDE):
        if name in logs:
            out[name] = logs[name].data()[:, :num_samples].T.copy()
    for name in ("tau_m", "tau_applied", "s", "H_hat"):
        if name in logs:
            out[name] = logs[name].data()[:, 1 : num_samples + 1].T.copy()
    if "tau_applied" not in out and "tau_m" in out:
        out["tau_applied"] = out["tau_m"].copy()
    return add_lumped_dynamics(out, controller_mbar(loop.controller, n))


def describe_simulator(config) -> str:
    """The integrator settings of a SimulatorConfig, in words."""
    how = (
        f"error control, accuracy {config.accuracy:g}, max step {config.max_step_size:g} s"
        if config.use_error_control
        else f"fixed step {config.max_step_size:g} s"
    )
    return f"{config.integration_scheme}, {how}"


def integrator_failure(loop, context, simulator_config):
    """An IntegratorFailed describing the plant state in ``context`` when it is non-finite
    or beyond ANGLE_BOUND / VELOCITY_BOUND, else None."""
    n = loop.arm.num_joints
    x = loop.arm.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
    names = ("q", "v", "theta", "theta_dot") if x.size == 4 * n else ("x",)
    bound = (
        np.repeat([ANGLE_BOUND, VELOCITY_BOUND, ANGLE_BOUND, VELOCITY_BOUND], n)
        if x.size == 4 * n
        else ANGLE_BOUND
    )
    bad = ~np.isfinite(x) | (np.abs(np.nan_to_num(x, nan=np.inf)) > bound)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    name = names[i // n] if len(names) == 4 else "x"
    value = (
        f"{name}_{i % n + 1} = {x[i]:.3g}" if np.isfinite(x[i]) else f"{name}_{i % n + 1} is {x[i]}"
    )
    step = simulator_config.max_step_size
    return IntegratorFailed(
        f"the integrator failed at t = {context.get_time():.4f} s: the plant state is no "
        f"longer finite or bounded ({value}) with simulator {describe_simulator(simulator_config)}"
        f"; this is the numerical integration, not the controller: set a smaller "
        f"simulator.max_step_size (e.g. {step / 10:g}) or simulator.use_error_control: true, "
        f"and compare with simulate --check-integrator"
    )


def run_loop(
    loop: ClosedLoop, duration: float, simulator_config: SimulatorConfig, seed: int = 0
) -> tuple[dict[str, np.ndarray], float]:
    """Simulates ``loop`` over [0, duration] and returns (aligned logs, wall time in s).
    ``seed`` seeds every random draw (sensor noise): the same seed gives the same bits.

    Raises IntegratorFailed when the plant state becomes non-finite or unbounded, else
    SimulationDiverged with the time and the joint when the controller sees an error beyond
    its divergence limit or the simulation fails.

    ValueError naming ``duration`` unless it is a number of s in [period, MAX_DURATION];
    TypeError unless ``loop`` is a ClosedLoop.
    """
    if not hasattr(loop, "diagram") or not hasattr(loop, "period"):
        raise TypeError(f"loop = {loop!r} must be a ClosedLoop (from BuildClosedLoop)")
    h = loop.period
    duration = check_duration("duration", duration, h)
    num_samples = int(round(duration / h)) + 1  # t_0 ... t_N, t_N = duration
    context = loop.CreateDefaultContext(seed)
    simulator = Simulator(loop.diagram, context)
    ApplySimulatorConfig(simulator_config, simulator)
    start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(num_samples * h + 0.5 * h)
    except SimulationDiverged:
        failed = integrator_failure(loop, context, simulator_config)
        if failed is not None:
            raise failed from None
        raise
    except RuntimeError as err:
        failed = integrator_failure(loop, context, simulator_config)
        if failed is not None:
            raise failed from None
        message = str(err)
        q = loop.arm.GetOutputPort("q").Eval(loop.arm.GetMyContextFromRoot(context))
        worst = int(np.argmax(np.where(np.isfinite(q), np.abs(q), np.inf)))
        raise SimulationDiverged(
            f"simulation failed at t = {context.get_time():.4f} s (joint {worst + 1}, "
            f"q = {q[worst]:.4g} rad): {message.splitlines()[0]}"
        ) from None
    wall = time.perf_counter() - start
    failed = integrator_failure(loop, context, simulator_config)
    if failed is not None:
        raise failed
    logs = aligned_logs(loop, context, num_samples)
    for name, arr in logs.items():
        finite = np.isfinite(arr.reshape(arr.shape[0], -1))
        if not finite.all():
            row, joint = np.argwhere(~finite)[0]
            raise SimulationDiverged(
                f"non-finite {name} at t = {row * h:.4f} s (joint {joint + 1})"
            )
    return logs, wall


def check_duration(name, duration, period):
    """Raises ValueError naming ``name`` unless ``duration`` is a finite number of seconds in
    [period, MAX_DURATION]; returns it as a float."""
    if isinstance(duration, bool) or not isinstance(duration, numbers.Real):
        raise ValueError(f"{name} = {duration!r} is not a number")
    x = float(duration)
    if not math.isfinite(x) or not period <= x <= MAX_DURATION:
        raise ValueError(
            f"{name} = {x:g} s is outside the allowed range [{period:g}, "
            f"{MAX_DURATION:g}] s (at least one controller period, at most "
            f"{MAX_DURATION / 3600:g} h of simulated time)"
        )
    return x


def run_key(scenario: Scenario, controller: str, gains, duration: float) -> str:
    """A digest of everything that decides a run's logs (the scenario's plant, sensor,
    reference, disturbance, period and simulator, the controller, its gains and the duration);
    saved in the .npz so that a re-run can tell a finished run from a stale one. The gains
    enter as their values (a gains file's content, not its name)."""
    from ..controllers.gains import load_gains, scenario_gains

    resolved = (
        scenario_gains(scenario.gains, controller)
        if gains is None
        else load_gains(controller, gains)
    )
    gains = json.dumps(gains_to_mapping(resolved))
    what = dataclasses.replace(
        scenario,
        name="",
        description="",
        metrics=MetricsConfig(),
        figure_prefix="",
        figures=[],
        paper_table=None,
        duration=float(duration),
        gains=gains,
    )
    text = f"{yaml_dump_typed(what)}\ncontroller: {controller}\n"
    return hashlib.sha256(text.encode()).hexdigest()


def output_names(controller, csv=True):
    """The files of one run in its scenario's folder, in the order they are committed (the
    .csv only with ``csv``)."""
    return run_file_names(controller, csv)


def load_saved_run(out_dir, scenario_name, controller, key, csv=False):
    """The RunResult (``skipped``) of a run saved in ``out_dir`` with the same ``run_key``
    (and its .csv, with ``csv``), else None."""
    folder = os.path.join(out_dir, scenario_name)
    paths = tuple(os.path.join(folder, n) for n in output_names(controller, csv))
    if not all(os.path.isfile(p) for p in paths):
        return None
    try:
        with np.load(paths[-1]) as data:
            if "run_key" not in data.files or str(data["run_key"]) != key:
                return None
            if "q_meas" not in data.files:  # saved before the signals of loop.signals
                return None
            logs = {name: data[name] for name in ("t",) + SIGNALS if name in data.files}
            gains, source = json.loads(str(data["gains"])), str(data["gains_source"])
    except (OSError, ValueError, KeyError):
        return None
    return RunResult(
        scenario_name, controller, logs, 0.0, 0.0, paths[::-1], gains, source, key, True
    )


@dataclass
class RunResult:
    """One controller on one scenario: the aligned logs and how long it took."""

    scenario: str
    controller: str
    logs: dict
    wall_time: float
    build_time: float
    paths: tuple = ()  # the saved .npz (and .csv), once saved
    # The gains the run used (validated, per joint) as {field: list | float}, and where they
    # came from (a preset name, a file, "defaults", ...).
    gains: dict = field(default_factory=dict)
    gains_source: str = ""
    key: str = ""  # run_key, saved in the .npz
    skipped: bool = False  # True: found already saved by an earlier run, not simulated

    def save(self, out_dir, field="out_dir", csv=True):
        """Writes ``<out_dir>/<scenario>/<controller>.npz`` (compressed) and, with ``csv``,
        ``.csv`` (a header with units) as a unit (both or neither; the .npz, which holds
        ``run_key``, last); returns their paths (npz first). The npz also holds ``gains``
        (JSON of the gains mapping, see ``saved_gains``) and ``gains_source``."""
        arrays = {"t": self.logs["t"], **{k: self.logs[k] for k in SIGNALS if k in self.logs}}
        recorded = {
            "gains": np.array(json.dumps(self.gains)),
            "gains_source": np.array(self.gains_source),
            "run_key": np.array(self.key),
        }
        spec = find_spec(self.controller)
        npz, csv_path = write_run_files(
            os.path.join(out_dir, self.scenario),
            self.controller,
            arrays,
            recorded,
            csv=csv,
            sliding_unit=getattr(spec, "sliding_unit", "rad/s"),
            field=field,
        )
        return (npz, csv_path) if csv else (npz,)


def run_scenario(
    scenario: Scenario,
    controller: str,
    gains=None,
    duration: float | None = None,
    out_dir: str | None = None,
    out_field: str = "out_dir",
    skip_saved: bool = False,
    csv: bool = True,
) -> RunResult:
    """Builds and runs one controller on one scenario.

    With ``out_dir``, the output files are checked after the diagram is built (which checks
    every value) and before anything is simulated, and the logs are saved there as a unit
    after the run (``RunResult.paths``); ``out_field`` is the name an error gives the folder.
    With ``skip_saved`` as well, a run already saved there with the same ``run_key`` is
    loaded instead of simulated (``RunResult.skipped``). ``csv``: write the .csv beside the
    .npz.
    """
    duration = scenario.duration if duration is None else duration
    check_duration("duration", duration, scenario.period)
    key = run_key(scenario, controller, gains, duration)
    name = controller_name(controller)
    if out_dir is not None and skip_saved:
        saved = load_saved_run(out_dir, scenario.name, name, key, csv)
        if saved is not None:
            return saved
    start = time.perf_counter()
    loop = build_scenario_loop(scenario, controller, gains)
    build = time.perf_counter() - start
    if out_dir is not None:
        check_outputs(os.path.join(out_dir, scenario.name), output_names(name, csv), out_field)
    logs, wall = run_loop(loop, duration, scenario.simulator, scenario.seed)
    result = RunResult(
        scenario.name,
        name,
        logs,
        wall,
        build,
        gains=gains_to_mapping(loop.controller.gains),
        gains_source=describe_source(
            gains if gains is not None else scenario_gains_source(scenario.gains, controller)
        ),
        key=key,
    )
    if out_dir is not None:
        result.paths = result.save(out_dir, out_field, csv)
    return result


def saved_gains(npz_path):
    """The gains mapping a saved run recorded ({field: list | float}; ``load_gains`` reads it)."""
    with np.load(npz_path) as data:
        return json.loads(str(data["gains"]))
