"""A control law's failures are the controller's, caught at the sample they appear: the table of
what a law can do wrong, each named with the controller, the time, the joint and the inputs it
was given (``controllers.law_check``), on the framework-free TDE step and through the Drake
loop, a campaign row and the command line."""

import math
import textwrap

import pytest

from drake_cable_arm.controllers import ControlLaw
from drake_cable_arm.controllers.law_check import TORQUE_BOUND
from drake_cable_arm.controllers.sm_sta import PRESETS, sm_sta_law
from drake_cable_arm.controllers.tde import TdeController, make_tde_step_params, tde_step
from drake_cable_arm.errors import FAILURE_CAUSES, ControllerError, SimulationDiverged

_H = 1e-3
BAD_SAMPLE, BAD_JOINT = 7, 1  # 0-based: joint 2 at t = 7 ms


def _law_that(behaviour):
    """sm_sta's law, except on joint 2 at sample BAD_SAMPLE (a law sees no time: calls are
    counted, two joints per sample)."""
    calls = {"n": 0}

    def law(g, e, e_d, qr_dd, z, h):
        k, joint = divmod(calls["n"], 2)
        calls["n"] += 1
        if (k, joint) == (BAD_SAMPLE, BAD_JOINT):
            return behaviour(g, e, e_d, qr_dd, z, h)
        return sm_sta_law(g, e, e_d, qr_dd, z, h)

    return law


def _u(value):
    return lambda g, e, e_d, qr_dd, z, h: (value, 0.0, tuple(z))


def _raise(g, e, e_d, qr_dd, z, h):
    return 1.0 / 0.0


# (behaviour, words the message must hold)
KINDS = {
    "nan": (_u(math.nan), "returned a non-finite u = nan"),
    "inf": (_u(math.inf), "returned a non-finite u = inf"),
    "absurd": (_u(1e12), f"beyond {TORQUE_BOUND:g} N m"),
    "raises": (_raise, "raised ZeroDivisionError (float division by zero)"),
    "two values": (lambda *a: (1.0, 0.0), "returned 2 values"),
    "a list of three": (lambda *a: [1.0, 0.0, (0.0,)], None),  # accepted: a sequence of 3
    "string u": (lambda *a: ("1.0", 0.0, (0.0,)), "returned u = '1.0' (str), not a number"),
    "not a tuple": (lambda *a: 3.0, "returned float (3.0), not (u, s, integrals)"),
    "integrals": (lambda *a: (1.0, 0.0, (0.0, 0.0)), "returned 2 integrals but declares"),
    "nan integral": (lambda *a: (1.0, 0.0, (math.nan,)), "returned a non-finite z[0] = nan"),
}


def _step_through(law, samples=BAD_SAMPLE + 3):
    p = make_tde_step_params(
        ControlLaw("bad_law", law, num_integrals=1), PRESETS["paper-simulation"].validated(2), 2
    )
    memory = p.initial_memory()
    for k in range(samples):
        q = [0.01 * k, -0.02 * k]
        ref = [0.02 * k, 0.01, 0.3, -0.1, 0.0, 0.0]
        _, _, _, memory = tde_step(p, memory, q, [0.1, 0.2], ref, t=k * _H)
    return memory


@pytest.mark.parametrize("kind", list(KINDS))
def test_a_law_failure_is_named_as_the_controllers_at_its_sample(kind):
    behaviour, words = KINDS[kind]
    if words is None:
        _step_through(_law_that(behaviour))  # a list is a sequence of three: fine
        return
    with pytest.raises(ControllerError) as info:
        _step_through(_law_that(behaviour))
    err = info.value
    assert err.cause == "controller_error" and err.cause in FAILURE_CAUSES
    assert err.controller == "bad_law"
    assert err.time == pytest.approx(BAD_SAMPLE * _H) and err.joint == BAD_JOINT + 1
    # The inputs the law was given at that sample: e = q_r - q, e_d = q_r_d - v.
    assert err.inputs["e"] == pytest.approx(0.01 - (-0.02 * BAD_SAMPLE))
    assert err.inputs["e_d"] == pytest.approx(-0.1 - 0.2)
    assert err.inputs["qr_dd"] == 0.0 and len(err.inputs["z"]) == 1
    message = str(err)
    assert message.startswith("controller bad_law ")
    assert words in message
    assert f"at t = {BAD_SAMPLE * _H:.4f} s (joint 2), given e = " in message
    assert "not the plant or the integrator" in message
    for advice in ("max_step_size", "use_error_control", "simulator."):
        assert advice not in message
    assert isinstance(err, SimulationDiverged)  # the command line's one-line error path


def test_a_non_finite_measurement_is_not_blamed_on_the_controller():
    """A NaN velocity reaching the controller is the plant's (a raw divergence, its cause
    still to be verified), not the law's."""
    p = make_tde_step_params(
        ControlLaw("sm_sta", sm_sta_law, 1), PRESETS["paper-simulation"].validated(2), 2
    )
    with pytest.raises(SimulationDiverged) as info:
        tde_step(p, p.initial_memory(), [0.0, 0.0], [0.0, math.nan], [0.0] * 6, t=0.003)
    assert not isinstance(info.value, ControllerError)
    assert info.value.joint == 2 and "velocity error nan" in str(info.value)


def test_through_the_drake_loop_the_error_arrives_unchanged():
    """In a Simulator the ControllerError is raised at its sample, with no re-simulation."""
    from drake_cable_arm.loop.closed_loop import BuildClosedLoop
    from drake_cable_arm.loop.simulate import run_loop
    from drake_cable_arm.scenario import schema, sources

    ctrl = TdeController(
        ControlLaw("bad_law", _law_that(_u(math.nan)), 1),
        PRESETS["paper-simulation"].validated(2),
        2,
    )
    loop = BuildClosedLoop(
        ctrl, reference=sources.reference_factory(schema.QuinticReference()), delay_samples=1
    )
    with pytest.raises(ControllerError) as info:
        run_loop(loop, 0.5, schema.default_simulator_config())
    assert info.value.time == pytest.approx(BAD_SAMPLE * _H) and info.value.joint == 2
    assert "re-simulated" not in str(info.value)


PLUGIN = textwrap.dedent("""
    from drake_cable_arm.controllers import ControlLaw, ControllerSpec
    from drake_cable_arm.controllers.sm_sta import PRESETS, SmStaGains, sm_sta_law

    def law(g, e, e_d, qr_dd, z, h):
        if z[0] > 0.02:  # the integral of sgn(s) passes 0.02 after ~20 ms
            raise KeyError("gain table")
        return sm_sta_law(g, e, e_d, qr_dd, z, h)

    RAISES = ControllerSpec(
        law=ControlLaw("raises_mid_run", law, 1),
        gains_type=SmStaGains,
        presets=dict(PRESETS),
        title="raises mid-run",
    )
""")


def test_a_plugin_that_raises_mid_run_is_a_controller_error_row_with_its_text(tmp_path):
    from drake_cable_arm.studies.evaluate import evaluate

    path = tmp_path / "raises.py"
    path.write_text(PLUGIN)
    row = evaluate({"name": "p", "duration": 0.5}, f"{path}:RAISES")
    assert row["diverged"] and row["failure"] == "controller_error"
    assert 0.0 < row["diverged_at"] < 0.5
    assert row["failure_error"].startswith("controller raises_mid_run raised KeyError")
    assert f"at t = {row['diverged_at']:.4f} s" in row["failure_error"]


def test_the_command_line_names_it_on_one_line(tmp_path):
    from conftest import run_in_process

    path = tmp_path / "raises.py"
    path.write_text(PLUGIN)
    done = run_in_process(
        "simulate",
        "--scenario",
        "paper-simulation",
        "--controller",
        f"{path}:RAISES",
        "--duration",
        "0.5",
        "--out",
        tmp_path / "out",
        cwd=tmp_path,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("drake-cable-arm: error: controller raises_mid_run raised ")
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    folder = tmp_path / "out" / "paper-simulation"
    assert not folder.exists() or not any(folder.iterdir())  # no log of a failed run
