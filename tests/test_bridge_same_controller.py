"""The controller node runs the controller the simulation studies: ``MakeController(run)``, with
the scenario's TDE low-pass and the clamped torque fed back to eq. (7).

Driven in process (in-process LCM, ``memq://``, one status per cycle) with the statuses an
in-process run of a realistic scenario gave its controller (t_k, q_meas_k, v_hat_k: a 20 Hz
TDE low-pass, a torque limit that binds, encoder noise and quantisation, one sample of loop
delay), the node must send, sample for sample, the clamped torque that run's controller
computed. What the controller received is recorded by a spy on its update (the logged
q_meas and v_hat are sampled before the noise draw of t_k, so they can be one encoder count
off what the controller received).

The same commands are also the ``simulate`` command's (``cli.main``, its saved log's
tau_m, clamped), sample for sample: the spied loop is the one ``simulate`` runs.

This guards against a node that builds its own controller and drops the filter or the
saturation feedback (what was studied would not be what runs on the robot): either dropped
moves the commands by far more than the tolerance (checked below).
"""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from drake_cable_arm import cli
from drake_cable_arm.bridge.controller_node import ControllerNode, TdeStep
from drake_cable_arm.bridge.limits import STEP_FRACTION, torque_limit
from drake_cable_arm.bridge.messages import (
    COMMAND_CHANNEL,
    RUNNING,
    STATUS_CHANNEL,
    WAITING,
    decode_command,
    encode_status,
)
from drake_cable_arm.bridge.runtime import ReferenceSampler
from drake_cable_arm.bridge.transport import LcmBus
from drake_cable_arm.controllers import TdeController
from drake_cable_arm.loop.closed_loop import MakeClosedLoop, MakeController
from drake_cable_arm.scenario import load_scenario, resolve_run

TAU_MAX = 12.0  # N m: below the 15.8 N m this run asks for at its start, so the limit binds
# 0.5 s: 500 samples, 49 of them on the limit, the commands without the filter or the feedback
# 4.7 / 2.7 N m away; the first-run integrator check its new plant settings call for covers
# min(1 s, its length) (at 1.5 s, 7 s of this module's 15).
SCENARIO = f"""
name: realistic-bridge
duration: 0.5
reference: !SinusoidReference
  amplitudes_deg: [20.0, 10.0]
  frequencies_hz: [0.5, 0.25]
disturbance:
  amplitude: 0.0
plant:
  tau_max: [{TAU_MAX}]
sensor:
  encoder_resolution_deg: 0.045
  noise_std_deg: [0.01]
delay_samples: 1
tde_qdd_cutoff_hz: 20.0
seed: 3
gains: paper-experiment
metrics:
  windows: [[0.0, 0.5]]
"""


@pytest.fixture(scope="module")
def realistic(tmp_path_factory):
    """The run and, per sample of ``MakeClosedLoop(run)`` simulated, what its controller's
    update received (t, estimated_state: q_meas, v_hat) and computed (tau_m), recorded by a
    spy around ``TdeController._update``."""
    path = tmp_path_factory.mktemp("scenario") / "realistic.yaml"
    path.write_text(SCENARIO)
    run = resolve_run(load_scenario(str(path)), "cnftsm_sta")
    n, seen = run.num_joints, []
    update = TdeController._update

    def spy(self, context, discrete_state):
        x = self.estimated_state_port.Eval(context).copy()
        status = update(self, context, discrete_state)
        tau = discrete_state.get_vector(self._group["tau_m"]).value().copy()
        seen.append((context.get_time(), x[:n], x[n:], tau))
        return status

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(TdeController, "_update", spy)
        loop = MakeClosedLoop(run, log=False)
    simulator = Simulator(loop.diagram, loop.CreateDefaultContext(run.seed))
    ApplySimulatorConfig(run.scenario.simulator, simulator)
    simulator.AdvanceTo(run.duration + 0.5 * run.scenario.period)
    logs = {name: np.array(v) for name, v in zip(("t", "q_meas", "v_hat", "tau_m"), zip(*seen))}
    out = tmp_path_factory.mktemp("simulate")
    argv = ["simulate", "--scenario", str(path), "--controller", "cnftsm_sta", "--out", str(out)]
    assert cli.main(argv) == 0
    with np.load(out / run.scenario.name / "cnftsm_sta.npz") as saved:
        simulated = {name: saved[name] for name in ("t", "tau_m")}
    return run, logs, simulated


def _commands(run, logs):
    """The node's command for each recorded status, driven in process (``memq://``)."""
    controller = MakeController(run)
    tau_max, source = torque_limit(run.scenario, run.num_joints)
    assert source == "the scenario's plant.tau_max"
    bus = LcmBus("memq://")
    node = ControllerNode(run.scenario, controller, bus, run.num_joints, tau_max, listen=0)
    commands = bus.subscribe(COMMAND_CHANNEL)
    got = []
    for k, t in enumerate(logs["t"]):
        utime = round(t * 1e6)
        applied = np.clip(logs["tau_m"][k - 2], -TAU_MAX, TAU_MAX) if k > 1 else np.zeros(2)
        status = encode_status(
            utime,
            logs["q_meas"][k],
            logs["v_hat"][k],
            applied,
            np.zeros(2),
            9,
            WAITING if k == 0 else RUNNING,
        )
        bus.publish(STATUS_CHANNEL, status)
        node.cycle(0)
        bus.poll()
        answers = [decode_command(data, 2) for _, data in commands.take()]
        assert [a.utime for a in answers] == [utime]
        got.append(answers[0].tau)
    assert node.record.reinits == [(0.0, "start", 0.0)]
    return np.array(got)


@pytest.fixture(scope="module")
def node_commands(realistic):
    run, logs, _ = realistic
    return _commands(run, logs)


def test_the_scenario_holds_every_condition_the_equality_is_claimed_for(realistic):
    run, logs, _ = realistic
    scenario = run.scenario
    assert scenario.tde_qdd_cutoff_hz == 20.0
    assert scenario.delay_samples == 1
    assert list(scenario.plant.tau_max) == [TAU_MAX, TAU_MAX]
    assert all(x > 0 for x in scenario.sensor.noise_std_deg)
    assert scenario.sensor.encoder_resolution_deg == 0.045
    controller = MakeController(run)
    assert controller.params.qdd_filter is not None and controller.tau_applied_port is not None
    clamped = np.abs(logs["tau_m"]) > TAU_MAX
    assert clamped.sum() >= 20, "the limit must bind for the saturation feedback to count"


def test_the_node_sends_what_the_simulated_controller_computed_sample_for_sample(
    realistic, node_commands
):
    run, logs, _ = realistic
    want = np.clip(logs["tau_m"], -TAU_MAX, TAU_MAX)
    steps = np.abs(np.diff(want, axis=0))
    assert steps.max() < STEP_FRACTION * TAU_MAX, "the node's step bound must not bind here"
    np.testing.assert_allclose(node_commands, want, rtol=0, atol=1e-9)


def test_the_node_sends_what_simulate_saved_sample_for_sample(realistic, node_commands):
    run, logs, simulated = realistic
    rows = len(simulated["t"])
    assert rows == round(run.duration / run.period) + 1 <= len(logs["t"])
    np.testing.assert_allclose(simulated["t"], logs["t"][:rows], rtol=0, atol=1e-12)
    want = np.clip(simulated["tau_m"], -TAU_MAX, TAU_MAX)
    np.testing.assert_allclose(node_commands[:rows], want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("dropped", ["filter", "saturation feedback"])
def test_a_controller_that_drops_a_condition_sends_other_commands(realistic, dropped):
    """The tolerance is meaningful: the run's controller without its low-pass, or with the
    commanded instead of the clamped torque in eq. (7), gives commands far from the node's."""
    run, logs, _ = realistic
    controller = MakeController(run)
    if dropped == "filter":
        controller = TdeController(
            controller.law, run.gains, run.num_joints, period=run.period, tau_applied_input=True
        )
    step, reference = TdeStep(controller), ReferenceSampler(run.scenario.reference, 2)
    sent, got = np.zeros(2), []
    for k, t in enumerate(logs["t"]):
        fed = None if dropped == "saturation feedback" else sent
        tau, _ = step(t, logs["q_meas"][k], logs["v_hat"][k], reference(t), fed)
        sent = np.clip(tau, -TAU_MAX, TAU_MAX)
        got.append(sent)
    # Measured: 4.7 N m without the filter, 2.7 N m without the feedback (tolerance 1e-9).
    assert np.abs(np.array(got) - np.clip(logs["tau_m"], -TAU_MAX, TAU_MAX)).max() > 0.5
