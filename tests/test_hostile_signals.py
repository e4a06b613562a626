"""Signals at every moment of a command, table-driven (issue 30): during the start-up imports,
inside a long simulation step (an error-controlled integrator on tiny steps, a plant whose
derivatives overflow) and in a margin study. Each waits for an observable event (a line the
program printed) before it sends the signal, then asserts the exit code, the one line and that
no partial file is left.
"""

import os
import signal
import subprocess
import sys

import pytest

from conftest import files_under, run_in_process

PROGRAM = [sys.executable, "-m", "drake_cable_arm"]
CONSOLE = [os.path.join(os.path.dirname(sys.executable), "drake-cable-arm")]  # the script
SLOW = (
    "name: slow\nduration: 5\nmetrics: {windows: [[0.0, 5.0]]}\n"
    "simulator: {integration_scheme: runge_kutta3, use_error_control: true, "
    "accuracy: 1.0e-300, max_step_size: 0.001}\n"
)
HEAVY = (
    "name: heavy\nduration: 2\nmetrics: {windows: [[0.0, 2.0]]}\nplant: {payload_mass: 1.0e300}\n"
)


def _as_from_a_terminal():
    """In the child before it starts: SIGINT as a terminal's program has it. A suite started in
    the background (``nohup``, ``make test &``) passes SIGINT on ignored, and a program that
    inherits it ignored keeps ignoring it, rightly, which is not the case under test."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _after_line(argv, until, signum, env=None, stream="stdout", program=PROGRAM):
    """Starts the program, reads ``stream`` until a line for which ``until(line)`` holds, sends
    ``signum``; returns (exit code, the rest of stdout, all of stderr's lines)."""
    proc = subprocess.Popen(
        program + argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **(env or {})},
        preexec_fn=_as_from_a_terminal,
    )
    seen = []
    try:
        pipe = proc.stdout if stream == "stdout" else proc.stderr
        for line in pipe:
            seen.append(line)
            if until(line):
                break
        else:
            raise AssertionError(f"the program ended before the event: {''.join(seen)[-2000:]}")
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    if stream == "stderr":
        err = "".join(seen) + err
    return proc.returncode, out, err.splitlines()


# (id, the import whose completion is the event, signal): start-up is the imports of pydrake,
# NumPy and pyarrow, before any command runs.
STARTUP = [
    ("numpy-int", "numpy", signal.SIGINT, PROGRAM),
    ("pydrake-int", "pydrake", signal.SIGINT, PROGRAM),
    ("pydrake-term", "pydrake", signal.SIGTERM, PROGRAM),
    ("pyarrow-int", "pyarrow", signal.SIGINT, PROGRAM),
    ("console-script-int", "pydrake", signal.SIGINT, CONSOLE),
    ("console-script-term", "numpy", signal.SIGTERM, CONSOLE),
]


@pytest.mark.parametrize(
    "module, signum, program", [r[1:] for r in STARTUP], ids=[r[0] for r in STARTUP]
)
def test_a_signal_during_start_up_is_one_line(tmp_path, module, signum, program):
    """-X importtime prints a line as each import completes: the signal lands while the
    program imports (never a KeyboardInterrupt traceback or 'initialization failed')."""
    code, _, err = _after_line(
        ["simulate", "--scenario", "paper-simulation", "--controller", "sm_sta", "--out",
         str(tmp_path / "out"), "--duration", "0.05"],
        lambda line: line.startswith("import time:")
        and line.rsplit("|", 1)[-1].strip().startswith(module),
        signum,
        env={"PYTHONPROFILEIMPORTTIME": "1"},
        stream="stderr",
        program=program,
    )  # fmt: skip
    said = [line for line in err if not line.startswith("import time:")]
    assert code == 128 + signum, said
    assert len(said) == 1 and said[0].startswith(
        f"drake-cable-arm: interrupted by {signal.Signals(signum).name}"
    ), said
    assert not (tmp_path / "out").exists() or files_under(tmp_path / "out") == []


# (id, scenario text, signal): a run that is slow inside the C++ integrator between two
# controller samples stops within one integrator step.
FINE = (
    "name: fine\nduration: 5\nmetrics: {windows: [[0.0, 5.0]]}\n"
    "simulator: {integration_scheme: runge_kutta2, max_step_size: 1.0e-8}\n"
)
SLOW_RUNS = [
    ("error-control-term", SLOW, signal.SIGTERM),
    ("error-control-int", SLOW, signal.SIGINT),
    ("fine-fixed-step-term", FINE, signal.SIGTERM),  # 100 000 steps per controller period
]


@pytest.mark.parametrize("text, signum", [r[1:] for r in SLOW_RUNS], ids=[r[0] for r in SLOW_RUNS])
def test_a_signal_inside_a_long_simulation_step_stops_the_run(tmp_path, text, signum):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(text)
    out = tmp_path / "out"
    code, stdout, err = _after_line(
        ["simulate", "--scenario", str(scenario), "--controller", "sm_sta", "--out", str(out)],
        lambda line: line.startswith("simulating "),
        signum,
    )
    assert code == 128 + signum, err
    assert err == [f"drake-cable-arm: interrupted by {signal.Signals(signum).name}"], err
    assert not out.exists() or files_under(out) == [], files_under(out)


def test_a_plant_whose_derivatives_overflow_fails_at_once(tmp_path):
    """payload_mass 1e300: the error-controlled re-simulation of the failure (and the first
    run's integrator check) would shrink its step for ever on non-finite derivatives; the
    derivatives are checked first, so the run fails in one line, in bounded time. (In this
    process: the command's exit code and line, not its process, are the point.)"""
    scenario = tmp_path / "heavy.yaml"
    scenario.write_text(HEAVY)
    done = run_in_process(
        "simulate", "--scenario", scenario, "--controller", "sm_sta", "--out", tmp_path / "out",
        cwd=tmp_path,
    )  # fmt: skip
    (line,) = done.stderr.strip().splitlines()
    assert done.returncode == 2, line
    assert "the plant's time derivatives are not finite" in line, line


def test_the_tight_integrator_refuses_non_finite_derivatives_in_process():
    """The same, through the API: ``run_loop`` under the tight integrator raises at t = 0."""
    from drake_cable_arm.errors import SimulationDiverged
    from drake_cable_arm.loop.closed_loop import MakeClosedLoop
    from drake_cable_arm.loop.failure import TIGHT_SIMULATOR
    from drake_cable_arm.loop.simulate import run_loop
    from drake_cable_arm.scenario import load_scenario, resolve_run

    scenario = load_scenario("paper-simulation")
    scenario.plant.payload_mass = 1.0e300
    loop = MakeClosedLoop(resolve_run(scenario, "sm_sta", duration=0.01))
    with pytest.raises(SimulationDiverged, match="time derivatives are not finite") as caught:
        run_loop(loop, 0.01, TIGHT_SIMULATOR, diagnose=False)
    assert caught.value.time == 0.0


MARGIN = (
    "name: m\nscenario: paper-simulation\ncontrollers: [sm_sta]\nparameter: delay_samples\n"
    "range: [0, 40]\nset: {duration: 0.3, metrics.windows: [[0.0, 0.3]]}\n"
)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["int", "term"])
def test_a_signal_early_in_a_margin_is_not_lost(tmp_path, signum):
    """At the margin's first line (the study has just started: its first runs are being
    set up), the signal stops it: exit 130 / 143 and one line, never a finished study."""
    spec = tmp_path / "m.yaml"
    spec.write_text(MARGIN)
    out = tmp_path / "out"
    code, stdout, err = _after_line(
        ["margin", str(spec), "--out", str(out), "--workers", "1", "--no-figures"],
        lambda line: bool(line.strip()),
        signum,
    )
    assert code == 128 + signum, (stdout, err)
    said = [line for line in err if line.startswith("drake-cable-arm:")]
    assert len(said) == 1 and said[0].startswith(
        f"drake-cable-arm: interrupted by {signal.Signals(signum).name}"
    ), err
    assert "Traceback" not in "\n".join(err)
    assert not os.path.exists(out / "margins.csv")
    assert not [f for f in files_under(out) if ".tmp-" in f] if out.exists() else True
