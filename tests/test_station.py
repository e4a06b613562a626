"""The arm station (``loop.station``): one construction of plant, disturbance, sensor and
actuation, with Drake's port names, used by the simulated loop and the ``hardware-sim`` driver.

Checks the ports a user wires by name, what each output carries (against hand-computed
clamps, delays and the plant's own ports), that a Drake PidController closes a tracking loop
on it by port names alone, that ``MakeClosedLoop(run)`` and ``HardwareSim`` both hold the
run's station (and the RunSpec's joint count), and that the joint count and the gains are
checked once, in ``resolve_run``: building, and a RunSpec sent to a worker, check neither
again.
"""

import dataclasses
import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

import drake_cable_arm.controllers.gains as gains_module
import drake_cable_arm.plant.arm_model as arm_model
import drake_cable_arm.scenario.run_spec as run_spec_module
from drake_cable_arm.bridge.hardware_sim import HardwareSim
from drake_cable_arm.bridge.transport import LcmBus
from drake_cable_arm.cli.hardware_sim import STATION_CONTROLLER
from drake_cable_arm.loop.closed_loop import MakeClosedLoop
from drake_cable_arm.loop.station import AddArmStation, ArmStation, MakeArmStation
from drake_cable_arm.scenario import load_scenario, resolve_run

TAU_MAX = 20.0
SCENARIO = f"""
name: station
duration: 1.0
reference: !SinusoidReference
  amplitudes_deg: [10.0, 5.0]
  frequencies_hz: [0.5, 0.5]
disturbance:
  amplitude: 0.0
plant:
  tau_max: [{TAU_MAX}, 30.0]
sensor:
  encoder_resolution_deg: 0.045
  noise_std_deg: [0.01]
delay_samples: 2
tde_qdd_cutoff_hz: 20.0
metrics:
  windows: [[0.0, 1.0]]
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("station") / "station.yaml"
    path.write_text(SCENARIO)
    return resolve_run(load_scenario(str(path)), "cnftsm_sta")


def _ports(system, kind):
    count = getattr(system, f"num_{kind}_ports")()
    port = getattr(system, f"get_{kind}_port")
    return {port(i).get_name(): port(i).size() for i in range(count)}


def test_the_station_has_drakes_port_names(run):
    station = MakeArmStation(run)
    n = run.num_joints
    assert _ports(station, "input") == {"actuation": n}
    outputs = _ports(station, "output")
    for name, size in {
        "state_estimated": 2 * n,
        "position_measured": n,
        "velocity_estimated": n,
        "tau_limited": n,
        "tau_applied": n,
        "state": 2 * n,
        "q": n,
        "v": n,
        "theta": n,
        "theta_dot": n,
        "tau_s": n,
    }.items():
        assert outputs.pop(name) == size, name
    assert outputs in ({"drive_input": 2 * n}, {"qdd": n})  # closed form or multibody
    assert station.num_joints == n == 2
    assert station.actuation.delay_samples == 2
    assert_array_equal(station.actuation.tau_max, [TAU_MAX, 30.0])


def _held(station, tau, steps):
    """Fixes ``tau`` at the station's input, advances ``steps`` periods and returns
    {output name: value} at each sample t_0 ... t_steps."""
    context = station.CreateDefaultContext()
    station.SetInitialState(context, seed=1)
    station.GetInputPort("actuation").FixValue(context, tau)
    simulator = Simulator(station, context)
    names = ("tau_limited", "tau_applied", "position_measured", "state_estimated", "q", "v")
    rows = []
    for k in range(steps + 1):
        simulator.AdvanceTo(k * station.period)
        rows.append({name: station.GetOutputPort(name).Eval(context).copy() for name in names})
    return rows


def test_the_outputs_are_the_clamped_delayed_and_measured_signals(run):
    """A constant command beyond the limit on joint 1: tau_limited is its clamp at once,
    tau_applied the clamp from sample d = 2 on (zero before); state_estimated is
    [position_measured; velocity_estimated] and position_measured the true angle within one
    encoder count plus the noise."""
    tau = np.array([25.0, -1.0])
    rows = _held(MakeArmStation(run), tau, 4)
    clamp = np.array([TAU_MAX, -1.0])
    for k, row in enumerate(rows):
        assert_array_equal(row["tau_limited"], clamp)
        assert_array_equal(row["tau_applied"], clamp if k >= 2 else np.zeros(2))
        assert_array_equal(row["state_estimated"][:2], row["position_measured"])
        count = np.radians(0.045)
        assert np.all(np.abs(row["position_measured"] - row["q"]) < count + np.radians(0.06))


def test_without_actuation_the_command_reaches_the_plant_as_given(run):
    """``actuation=False`` (the driver's station): no limit, no delay."""
    station = MakeArmStation(run, actuation=False)
    assert station.actuation is None
    tau = np.array([25.0, -1.0])
    for row in _held(station, tau, 2):
        assert_array_equal(row["tau_limited"], tau)
        assert_array_equal(row["tau_applied"], tau)


def test_a_drake_pid_closes_a_loop_on_the_station_by_port_names(run):
    """A user's diagram: the station, a PidController and a constant set point, wired by
    name; the arm settles near the set point (PD on the measured state, through the limit
    and the delay)."""
    builder = DiagramBuilder()
    station = AddArmStation(builder, run)
    pid = builder.AddSystem(PidController([400.0] * 2, [0.0] * 2, [40.0] * 2))
    goal = np.array([0.1, -0.05])
    target = builder.AddSystem(ConstantVectorSource(np.concatenate([goal, np.zeros(2)])))
    builder.Connect(station.GetOutputPort("state_estimated"), pid.GetInputPort("estimated_state"))
    builder.Connect(target.get_output_port(), pid.GetInputPort("desired_state"))
    builder.Connect(pid.GetOutputPort("control"), station.GetInputPort("actuation"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    station.SetInitialState(context, seed=0)
    Simulator(diagram, context).AdvanceTo(2.0)
    q = station.GetOutputPort("q").Eval(station.GetMyContextFromRoot(context))
    # PD against gravity leaves a steady offset: measured max |q - goal| 0.029 rad.
    assert np.abs(q - goal).max() < 0.045
    assert np.abs(q).max() > 0.02  # it moved


def test_the_simulated_loop_and_the_driver_hold_the_runs_station(run):
    loop = MakeClosedLoop(run, log=False)
    assert isinstance(loop.station, ArmStation)
    assert loop.arm is loop.station.arm and loop.actuation is loop.station.actuation
    assert loop.actuation.delay_samples == 2 and loop.station.num_joints == run.num_joints
    driver_run = resolve_run(run.scenario, STATION_CONTROLLER, {})
    sim = HardwareSim(driver_run, LcmBus("memq://"))
    assert isinstance(sim.diagram, ArmStation) and sim.diagram.actuation is None
    assert sim.num_joints == driver_run.num_joints == 2
    assert sim.sensor is sim.diagram.sensor is not None


def test_builders_take_a_runspec_only(run):
    with pytest.raises(TypeError, match="must be a RunSpec"):
        MakeArmStation(run.scenario)
    with pytest.raises(TypeError, match="must be a RunSpec"):
        HardwareSim(run.scenario, LcmBus("memq://"))
    assert_allclose(run.period, 1e-3)


def test_the_joint_count_and_the_gains_are_checked_once_in_resolve_run(run, monkeypatch):
    calls = []
    validate = gains_module.validate
    monkeypatch.setattr(gains_module, "validate", lambda *a: calls.append(a) or validate(*a))
    gains = {"preset": "paper-experiment", "k4": [6.0]}
    resolved = resolve_run(run.scenario, "cnftsm_sta", gains)
    assert len(calls) == 1 and resolved.num_joints == 2

    def read_again(*args):
        raise AssertionError("the joint count was read again after resolve_run")

    monkeypatch.setattr(run_spec_module, "count_joints", read_again)
    monkeypatch.setattr(arm_model, "count_joints", read_again)
    sent = pickle.loads(pickle.dumps(resolved))  # as a worker receives it
    for field in dataclasses.fields(resolved.gains):
        assert_array_equal(getattr(sent.gains, field.name), getattr(resolved.gains, field.name))
    assert sent.key == resolved.key
    loop = MakeClosedLoop(sent, log=False)
    assert_array_equal(loop.controller.gains.k4, [6.0, 6.0])
    HardwareSim(sent, LcmBus("memq://"))
    assert len(calls) == 1, "gains validated again after resolve_run"
