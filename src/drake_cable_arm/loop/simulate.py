"""Running one closed loop with Drake's Simulator and aligning its logs (``loop.records``
saves and loads them).

Log alignment: the VectorLogSinks publish every controller period h. A publish event at t_k
sees the state *before* the discrete update at t_k, so the controller signals it records
(tau_m, s, H_hat) are those computed at t_k-1, while q, theta and the reference are the values
at t_k. ``aligned_logs`` shifts the controller signals back by one sample so that row k holds
everything at t_k (the loop is run one period past the end to record the last row). The same
holds for ``tau_applied``, the torque that reached the plant over [t_k, t_k+1) (tau_m itself
when the loop has no delay and no torque limit).

A run that fails (the controller's error beyond its limit, a non-finite or unbounded plant
state, a simulator exception) raises the error of its verified cause, decided by re-simulating
the failing stretch under a tight integrator (``loop.failure``): ClosedLoopUnstable or
IntegratorFailed; a controller's non-finite or absurd output is its ControllerError.
"""

import os
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Context

from ..errors import ControllerError, SimulationDiverged
from ..files import check_outputs, stop_requested
from ..scenario.run_spec import RunSpec, check_duration
from . import failure
from .closed_loop import ClosedLoop, MakeClosedLoop
from .failure import (
    Checkpoints,
    Failure,
    advance,
    describe_simulator,
    observe,
    state_failure,
    watch,
)
from .records import RunResult, output_names
from .signals import PLANT_SIDE, add_closed_form_qdd, add_lumped_dynamics, controller_mbar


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


def run_loop(
    loop: ClosedLoop,
    duration: float,
    simulator_config: SimulatorConfig,
    seed: int = 0,
    diagnose: bool = True,
) -> tuple[dict[str, np.ndarray], float]:
    """Simulates ``loop`` over [0, duration] and returns (aligned logs, wall time in s).
    ``seed`` seeds every random draw (sensor noise): the same seed gives the same bits.

    A failed run raises the error of its verified cause (``loop.failure.diagnose``, which
    re-simulates the failing stretch under a tight integrator, costing only on failure):
    ClosedLoopUnstable or IntegratorFailed, each with ``time`` and ``joint``; a controller's
    law that raises or returns a non-finite or absurd control raises its ControllerError at
    that sample. ``diagnose=False``: a plain SimulationDiverged, cause not verified.

    ValueError naming ``duration`` unless it is a number of s in [period, MAX_DURATION];
    TypeError unless ``loop`` is a ClosedLoop.
    """
    if not hasattr(loop, "diagram") or not hasattr(loop, "period"):
        raise TypeError(f"loop = {loop!r} must be a ClosedLoop (from BuildClosedLoop)")
    h = loop.period
    duration = check_duration("duration", duration, h)
    num_samples = int(round(duration / h)) + 1  # t_0 ... t_N, t_N = duration
    end = num_samples * h + 0.5 * h
    context = loop.CreateDefaultContext(seed)
    simulator = Simulator(loop.diagram, context)
    ApplySimulatorConfig(simulator_config, simulator)
    checkpoints = Checkpoints(loop) if diagnose else None
    start = time.perf_counter()
    found, logs = None, None
    try:
        simulator.Initialize()
        watch(simulator, loop, simulator_config)
        advance(simulator, end, checkpoints, h)
    except ControllerError:
        raise
    except (SimulationDiverged, RuntimeError) as err:
        if stop_requested():  # a signal's exception, turned into another by pybind11
            raise
        found = observe(loop, context, err)
    wall = time.perf_counter() - start
    found = found or state_failure(loop, context)
    if found is None:
        logs = aligned_logs(loop, context, num_samples)
        for name, arr in logs.items():
            finite = np.isfinite(arr.reshape(arr.shape[0], -1))
            if not finite.all():
                row, joint = np.argwhere(~finite)[0]
                found = Failure(row * h, int(joint) + 1, f"non-finite {name}")
                break
    if found is not None:
        if not diagnose:
            raise found.error(describe_simulator(simulator_config))
        raise failure.diagnose(loop, context, found, simulator_config, seed, checkpoints, end)
    return logs, wall


def run_scenario(
    run: RunSpec,
    out_dir: str | None = None,
    out_field: str = "out_dir",
    csv: bool = True,
) -> RunResult:
    """Builds and runs one resolved run (``scenario.resolve_run``).

    With ``out_dir``, the output files are checked before anything is simulated, and the logs
    are saved there as a unit after the run (``RunResult.paths``); ``out_field`` is the name an
    error gives the folder (a study that resumes decides what to load instead:
    ``studies.reproduce``). ``csv``: write the .csv beside the .npz.
    """
    start = time.perf_counter()
    loop = MakeClosedLoop(run)  # a TypeError unless run is a RunSpec
    build = time.perf_counter() - start
    name = run.scenario.name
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
