"""Running one closed loop with Drake's Simulator and aligning its logs (``loop.records``
saves and loads them).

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

import os
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Context

from ..errors import IntegratorFailed, SimulationDiverged
from ..files import check_outputs
from ..scenario.run_spec import RunSpec, check_duration
from .closed_loop import ClosedLoop, MakeClosedLoop
from .records import RunResult, load_saved_run, output_names
from .signals import PLANT_SIDE, add_closed_form_qdd, add_lumped_dynamics, controller_mbar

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
    raw = {k: logs[k].data()[:, :num_samples].T for k in ("theta_dot", "drive_input") if k in logs}
    add_closed_form_qdd(out, loop.arm, raw)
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


def run_scenario(
    run: RunSpec,
    out_dir: str | None = None,
    out_field: str = "out_dir",
    skip_saved: bool = False,
    csv: bool = True,
) -> RunResult:
    """Builds and runs one resolved run (``scenario.resolve_run``).

    With ``out_dir``, the output files are checked before anything is simulated, and the logs
    are saved there as a unit after the run (``RunResult.paths``); ``out_field`` is the name an
    error gives the folder. With ``skip_saved`` as well, a run already saved there with the
    same key is loaded instead of simulated (``RunResult.skipped``). ``csv``: write the .csv
    beside the .npz.
    """
    if not isinstance(run, RunSpec):
        raise TypeError(f"run = {type(run).__name__} must be a RunSpec (scenario.resolve_run)")
    name = run.scenario.name
    if out_dir is not None and skip_saved:
        saved = load_saved_run(out_dir, name, run.name, run.key, csv)
        if saved is not None:
            return saved
    start = time.perf_counter()
    loop = MakeClosedLoop(run)
    build = time.perf_counter() - start
    if out_dir is not None:
        check_outputs(os.path.join(out_dir, name), output_names(run.name, csv), out_field)
    logs, wall = run_loop(loop, run.duration, run.scenario.simulator, run.seed)
    result = RunResult(
        name,
        run.name,
        logs,
        wall,
        build,
        gains=run.gains_mapping(),
        gains_source=run.gains_source,
        key=run.key,
    )
    if out_dir is not None:
        result.paths = result.save(out_dir, out_field, csv)
    return result
