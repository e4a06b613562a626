"""Running one closed loop with Drake's Simulator, aligning its logs, and saving them.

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

import dataclasses
import hashlib
import io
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

from ..controllers import controller_name, gains_to_mapping
from ..controllers.gains import describe_source, scenario_gains_source
from ..errors import ControllerError, SimulationDiverged
from ..files import check_outputs, write_together
from ..scenario.schema import MAX_DURATION, MetricsConfig, Scenario
from . import failure
from .closed_loop import ClosedLoop, build_scenario_loop
from .failure import Checkpoints, Failure, advance, describe_simulator, observe, state_failure

# The arrays of every saved run, N x n.
SIGNALS = ("q_ref", "q", "tau_m", "s", "H_hat", "theta", "tau_applied")


def aligned_logs(loop: ClosedLoop, context: Context, num_samples: int) -> dict[str, np.ndarray]:
    """Arrays of ``num_samples`` rows at t_k = k h: t (N,), q_ref, q, theta, tau_m,
    tau_applied, s, H_hat."""
    n = loop.arm.num_joints
    logs = {name: sink.FindLog(context) for name, sink in loop.loggers.items()}
    times = logs["q"].sample_times()
    if times.size < num_samples + 1:
        raise RuntimeError(f"expected {num_samples + 1} log samples, found {times.size}")
    out = {"t": times[:num_samples].copy()}
    out["q_ref"] = logs["reference"].data()[:n, :num_samples].T.copy()
    out["q_ref_d"] = logs["reference"].data()[n : 2 * n, :num_samples].T.copy()
    for name in ("q", "theta"):
        out[name] = logs[name].data()[:, :num_samples].T.copy()
    for name in ("tau_m", "tau_applied", "s", "H_hat"):
        if name in logs:
            out[name] = logs[name].data()[:, 1 : num_samples + 1].T.copy()
    if "tau_applied" not in out and "tau_m" in out:
        out["tau_applied"] = out["tau_m"].copy()
    return out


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
        advance(simulator, end, checkpoints, h)
    except ControllerError:
        raise
    except (SimulationDiverged, RuntimeError) as err:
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


def output_names(controller):
    """The files of one run in its scenario's folder, in the order they are committed."""
    return (f"{controller}.csv", f"{controller}.npz")


def load_saved_run(out_dir, scenario_name, controller, key):
    """The RunResult (``skipped``) of a run saved in ``out_dir`` with the same ``run_key``,
    else None."""
    csv, npz = (os.path.join(out_dir, scenario_name, n) for n in output_names(controller))
    if not (os.path.isfile(csv) and os.path.isfile(npz)):
        return None
    try:
        with np.load(npz) as data:
            if "run_key" not in data.files or str(data["run_key"]) != key:
                return None
            logs = {name: data[name] for name in ("t",) + SIGNALS}
            gains, source = json.loads(str(data["gains"])), str(data["gains_source"])
    except (OSError, ValueError, KeyError):
        return None
    return RunResult(
        scenario_name, controller, logs, 0.0, 0.0, (npz, csv), gains, source, key, True
    )


@dataclass
class RunResult:
    """One controller on one scenario: the aligned logs and how long it took."""

    scenario: str
    controller: str
    logs: dict
    wall_time: float
    build_time: float
    paths: tuple = ()  # the saved .npz and .csv, once saved
    # The gains the run used (validated, per joint) as {field: list | float}, and where they
    # came from (a preset name, a file, "defaults", ...).
    gains: dict = field(default_factory=dict)
    gains_source: str = ""
    key: str = ""  # run_key, saved in the .npz
    skipped: bool = False  # True: found already saved by an earlier run, not simulated

    def save(self, out_dir, field="out_dir"):
        """Writes ``<out_dir>/<scenario>/<controller>.npz`` and ``.csv`` as a unit (both or
        neither; the .npz, which holds ``run_key``, last); returns their paths. The npz also
        holds ``gains`` (JSON of the gains mapping, see ``saved_gains``) and
        ``gains_source``."""
        folder = os.path.join(out_dir, self.scenario)
        csv, npz = check_outputs(folder, output_names(self.controller), field)
        arrays = {"t": self.logs["t"], **{k: self.logs[k] for k in SIGNALS}}
        recorded = {
            "gains": np.array(json.dumps(self.gains)),
            "gains_source": np.array(self.gains_source),
            "run_key": np.array(self.key),
        }
        n = arrays["q"].shape[1]
        header = ["t"] + [f"{k}_{i + 1}" for k in SIGNALS for i in range(n)]
        table = np.column_stack([arrays["t"]] + [arrays[k] for k in SIGNALS])
        buffer = io.BytesIO()  # np.savez seeks, so it writes to memory first
        np.savez(buffer, **arrays, **recorded)
        write_together(
            [
                (
                    csv,
                    lambda f: np.savetxt(
                        f, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g"
                    ),
                    False,
                ),
                (npz, lambda f: f.write(buffer.getbuffer()), True),
            ]
        )
        return npz, csv


def run_scenario(
    scenario: Scenario,
    controller: str,
    gains=None,
    duration: float | None = None,
    out_dir: str | None = None,
    out_field: str = "out_dir",
    skip_saved: bool = False,
) -> RunResult:
    """Builds and runs one controller on one scenario.

    With ``out_dir``, the output files are checked after the diagram is built (which checks
    every value) and before anything is simulated, and the logs are saved there as a unit
    after the run (``RunResult.paths``); ``out_field`` is the name an error gives the folder.
    With ``skip_saved`` as well, a run already saved there with the same ``run_key`` is
    loaded instead of simulated (``RunResult.skipped``).
    """
    duration = scenario.duration if duration is None else duration
    check_duration("duration", duration, scenario.period)
    key = run_key(scenario, controller, gains, duration)
    name = controller_name(controller)
    if out_dir is not None and skip_saved:
        saved = load_saved_run(out_dir, scenario.name, name, key)
        if saved is not None:
            return saved
    start = time.perf_counter()
    loop = build_scenario_loop(scenario, controller, gains)
    build = time.perf_counter() - start
    if out_dir is not None:
        check_outputs(os.path.join(out_dir, scenario.name), output_names(name), out_field)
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
        result.paths = result.save(out_dir, out_field)
    return result


def saved_gains(npz_path):
    """The gains mapping a saved run recorded ({field: list | float}; ``load_gains`` reads it)."""
    with np.load(npz_path) as data:
        return json.loads(str(data["gains"]))
