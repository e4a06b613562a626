"""When the integrator cannot be trusted: a run whose plant state blows up is reported as the
integrator's failure (with the settings and what to change), not as the controller's; and
``simulate --check-integrator`` flags a fixed-step setting that runs but is wrong."""

import pytest

from drake_cable_arm.cli import main
from drake_cable_arm.errors import IntegratorFailed, SimulationDiverged
from drake_cable_arm.loop.closed_loop import MakeClosedLoop
from drake_cable_arm.loop.integrator_check import WARN_DEG, check_integrator
from drake_cable_arm.loop.simulate import run_loop
from drake_cable_arm.scenario import load_scenario
from drake_cable_arm.scenario.run_spec import resolve_run


def _scenario(scheme, step):
    s = load_scenario("paper-simulation")
    s.simulator.integration_scheme, s.simulator.max_step_size = scheme, step
    return s


def test_a_blown_up_plant_state_is_the_integrators_failure():
    """Fixed-step RK3 at 1 ms on the stiff cable: the velocity reaches ~1e6 rad/s within
    7 ms (measured). The controller would report an error beyond 2 pi; the run must name
    the integrator, its settings and the fix."""
    s = _scenario("runge_kutta3", 1e-3)
    with pytest.raises(IntegratorFailed) as info:
        run_loop(MakeClosedLoop(resolve_run(s, "cnftsm_sta")), 0.05, s.simulator)
    message = str(info.value)
    assert message.startswith("integrator failed at t = 0.00")
    assert "RK3 at 1 ms diverges" in message
    assert "where error-controlled RK5 at accuracy 1e-09 tracks within" in message
    assert "not the controller" in message
    assert "simulator.max_step_size (e.g. 0.0001)" in message
    assert "simulator.use_error_control: true" in message
    assert isinstance(info.value, SimulationDiverged)  # the CLI's one-line error path
    assert info.value.cause == "integrator" and 0.0 < info.value.time < 0.01


def test_the_cli_reports_it_on_one_line(tmp_path, capsys):
    path = tmp_path / "rk3.yaml"
    path.write_text(
        "name: rk3\nsimulator: {integration_scheme: runge_kutta3, max_step_size: 0.001}\n"
    )
    assert (
        main(
            [
                "simulate",
                "--scenario",
                str(path),
                "--controller",
                "sm_sta",
                "--duration",
                "0.05",
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.startswith("drake-cable-arm: error: integrator failed at t = ")
    assert err.count("\n") == 1


def test_check_passes_the_default_setting():
    """The default RK2 at 0.25 ms: measured 9.3e-5 deg over the first second."""
    check = check_integrator(
        resolve_run(load_scenario("paper-simulation"), "cnftsm_sta"), duration=0.3
    )
    assert check.trusted and 0 < check.max_dev_deg < 2e-4
    assert "warning" not in check.report()


def test_check_integrator_flags_a_setting_that_runs_but_is_wrong(tmp_path, capsys):
    """Fixed-step RK3 at 0.5 ms runs without failing but is 3.9 deg off within 0.5 s
    (measured); the command prints the deviation and a warning and exits 1."""
    path = tmp_path / "rk3.yaml"
    path.write_text(
        "name: rk3-half-ms\nsimulator: {integration_scheme: runge_kutta3, max_step_size: 0.0005}\n"
    )
    code = main(
        [
            "simulate",
            "--scenario",
            str(path),
            "--controller",
            "cnftsm_sta",
            "--duration",
            "0.5",
            "--out",
            str(tmp_path / "out"),
            "--check-integrator",
            "0.3",
        ]
    )
    out = capsys.readouterr().out
    assert code == 1
    line = next(x for x in out.splitlines() if x.startswith("integrator check"))
    assert "over the first 0.3 s" in line
    assert "runge_kutta3, fixed step 0.0005 s against runge_kutta5, error control" in line
    dev = float(line.split("= ")[1].split(" deg")[0])
    assert dev > 100 * WARN_DEG
    assert "warning: the deviation exceeds 0.001 deg" in out
