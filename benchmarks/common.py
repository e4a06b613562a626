"""Shared helpers of the benchmarks (speed.py runs them all): settings, the scenario, memory
readings, the simulator configurations compared, and the child process that runs one default
diagram for clean peak RSS and crash isolation (``python benchmarks/common.py --child SPEC``).
"""

import dataclasses
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc

import numpy as np

SCENARIO = "paper-simulation"
PROPOSED = "cnftsm_sta"
CHILD_TAG = "SPEED_CHILD_RESULT "

# --------------------------------------------------------------------------------------------
# Settings


@dataclasses.dataclass
class Settings:
    quick: bool
    duration: float  # sections 1, 2, 4 (the scenario's 15 s)
    repeats: int  # best-of for the timed runs of sections 1 and 2
    numpy_duration: float  # section 3, scaled to `duration`
    growth: tuple  # section 5 durations
    traced: tuple  # section 5 durations also run under tracemalloc
    update_calls: int  # per-call timing of TdeController._update
    reproduce: bool


def settings(quick):
    if quick:
        return Settings(True, 1.0, 1, 0.25, (0.5, 1.0, 2.0), (0.5, 1.0), 500, False)
    return Settings(False, 15.0, 3, 2.0, (15.0, 60.0, 240.0), (15.0, 60.0), 5000, True)


def sim_config_dict(cfg):
    return {
        "integration_scheme": cfg.integration_scheme,
        "max_step_size": cfg.max_step_size,
        "accuracy": cfg.accuracy,
        "use_error_control": cfg.use_error_control,
    }


def make_sim_config(d):
    from pydrake.systems.analysis import SimulatorConfig

    return SimulatorConfig(
        integration_scheme=d["integration_scheme"],
        max_step_size=d["max_step_size"],
        accuracy=d["accuracy"],
        use_error_control=d["use_error_control"],
    )


def describe_config(d):
    if d["use_error_control"]:
        return (
            f"{d['integration_scheme']}, error control, accuracy {d['accuracy']:g}, "
            f"max step {d['max_step_size'] * 1e3:g} ms"
        )
    return f"{d['integration_scheme']}, fixed step {d['max_step_size'] * 1e3:g} ms"


TIGHT = {
    "integration_scheme": "runge_kutta5",
    "max_step_size": 1e-4,
    "accuracy": 1e-11,
    "use_error_control": True,
}
ALTERNATIVES = [  # (label, config); the default setting is added from the scenario
    (
        "RK3 error-controlled 1e-6",
        {
            "integration_scheme": "runge_kutta3",
            "max_step_size": 1e-3,
            "accuracy": 1e-6,
            "use_error_control": True,
        },
    ),
    (
        "RK3 error-controlled 1e-4",
        {
            "integration_scheme": "runge_kutta3",
            "max_step_size": 1e-3,
            "accuracy": 1e-4,
            "use_error_control": True,
        },
    ),
    (
        "RK3 fixed 0.5 ms",
        {
            "integration_scheme": "runge_kutta3",
            "max_step_size": 5e-4,
            "accuracy": 1e-4,
            "use_error_control": False,
        },
    ),
]


def load(duration=None, simulator=None):
    """The paper-simulation scenario, with duration / simulator replaced (dataclasses.replace)."""
    from drake_cable_arm.scenario import load_scenario

    scenario = load_scenario(SCENARIO)
    changes = {}
    if duration is not None:
        changes["duration"] = duration
    if simulator is not None:
        changes["simulator"] = simulator
    return dataclasses.replace(scenario, **changes) if changes else scenario


def max_rss_mib():
    """Peak resident set size of this process so far (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def reset_peak_rss():
    """Resets this process's peak RSS (VmHWM) to its current RSS (Linux >= 4.0), so that the
    peak read after a run is the run's own, not that of importing pydrake. False if refused."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def peak_rss_mib():
    """VmHWM (the peak RSS since start or since reset_peak_rss), else ru_maxrss."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return max_rss_mib()


def current_rss_mib():
    """Resident set size now (Linux /proc); the peak so far where /proc is missing."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return max_rss_mib()


def rmse_deg(a, b):
    return [float(x) for x in np.degrees(np.sqrt(np.mean((a - b) ** 2, axis=0)))]


def advance(diagram, context, duration, config, period):
    """Simulates like simulate.run_loop (same end time); returns (wall, simulator)."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    num_samples = int(round(duration / period)) + 1
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(config, simulator)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(num_samples * period + 0.5 * period)
    return time.perf_counter() - start, simulator


# --------------------------------------------------------------------------------------------
# Child process: one run of the default diagram, for clean peak RSS and crash isolation


def child_main(spec):
    """Runs one scenario loop and prints one JSON line (wall, build, memory, q to an .npz)."""
    from drake_cable_arm.errors import SimulationDiverged
    from drake_cable_arm.loop.closed_loop import MakeClosedLoop
    from drake_cable_arm.loop.simulate import run_loop
    from drake_cable_arm.scenario import resolve_run

    scenario = load(spec["duration"], make_sim_config(spec["simulator"]))
    out = {"duration": scenario.duration, "simulator": spec["simulator"]}
    start = time.perf_counter()
    loop = MakeClosedLoop(resolve_run(scenario, spec["controller"]))
    out["build_s"] = time.perf_counter() - start
    run_loop(loop, 0.01, scenario.simulator)  # lazy initialisation out of the measurement
    out["peak_reset"] = reset_peak_rss()
    out["rss_before_mib"] = current_rss_mib()
    if spec.get("trace"):
        tracemalloc.start()
    cpu = time.process_time()
    try:
        logs, wall = run_loop(loop, scenario.duration, scenario.simulator)
    except SimulationDiverged as err:
        out["diverged"] = str(err)
        print(CHILD_TAG + json.dumps(out), flush=True)
        return 0
    if spec.get("trace"):
        out["tracemalloc_peak_mib"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    out["wall_s"], out["cpu_s"] = wall, time.process_time() - cpu
    out["rss_peak_mib"] = peak_rss_mib() if out["peak_reset"] else max_rss_mib()
    out["process_peak_rss_mib"] = max_rss_mib()
    out["rss_delta_mib"] = out["rss_peak_mib"] - out["rss_before_mib"]
    if spec.get("npz"):
        np.savez(spec["npz"], t=logs["t"], q=logs["q"], q_ref=logs["q_ref"])
    print(CHILD_TAG + json.dumps(out), flush=True)
    return 0


def child_command(controller, duration, simulator, npz=None, trace=False):
    spec = {
        "controller": controller,
        "duration": duration,
        "simulator": simulator,
        "npz": npz,
        "trace": trace,
    }
    return [sys.executable, os.path.abspath(__file__), "--child", json.dumps(spec)]


def finish_child(proc, stdout, stderr):
    if proc.returncode != 0:
        how = (
            f"crashed with signal {-proc.returncode}"
            if proc.returncode < 0
            else f"exited with status {proc.returncode}"
        )
        tail = " | ".join((stderr or "").strip().splitlines()[-3:])
        return {"error": f"child {how}" + (f": {tail}" if tail else "")}
    for line in reversed(stdout.splitlines()):
        if line.startswith(CHILD_TAG):
            return json.loads(line[len(CHILD_TAG) :])
    return {"error": "child printed no result"}


def run_child(controller, duration, simulator, npz=None, trace=False, timeout=900):
    proc = subprocess.Popen(
        child_command(controller, duration, simulator, npz, trace),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, stderr = proc.communicate()
        return {"error": f"child timed out after {timeout} s"}
    return finish_child(proc, stdout, stderr)


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--child":
        sys.exit("usage: common.py --child SPEC_JSON (speed.py starts it)")
    sys.exit(child_main(json.loads(sys.argv[2])))
