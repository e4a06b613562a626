"""The framework-free TDE step (``tde_step``) that TdeController wraps and a real-time loop
calls: the same numbers as the LeafSystem, the applied-torque history of eq. (7), and the
optional low-pass on qdd_hat against its closed form."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from conftest import asymmetric_cnftsm_gains
from drake_cable_arm.controllers import CONTROLLERS, make_controller
from drake_cable_arm.controllers.tde import make_tde_step_params, tde_step

_H = 1e-3


def _inputs(k):
    """q, v, [q_r; q_r_d; q_r_dd] and an applied torque at sample k, different per joint."""
    q = [0.1 * math.sin(0.5 * k + 0.2), -0.05 + 0.004 * k**2 - 0.001 * k**3]
    v = [0.3 - 0.05 * k, -0.2 + 0.07 * k]
    ref = [0.2 + 0.01 * k, -0.1 - 0.02 * k, 0.1, -0.3 + 0.01 * k, 0.5, -0.4]
    applied = [0.7 * math.cos(0.3 * k), -0.2 + 0.05 * k]
    return q, v, ref, applied


def _gains(L):
    return asymmetric_cnftsm_gains(L)


def _run_leaf(ctrl, steps, applied):
    ctx = ctrl.CreateDefaultContext()
    out = []
    for k in range(steps):
        q, v, ref, a = _inputs(k)
        ctx.SetTime(k * _H)
        n = len(q)
        ctrl.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([q, v]))
        ctrl.GetInputPort("desired_state").FixValue(ctx, np.asarray(ref)[: 2 * n])
        ctrl.GetInputPort("desired_acceleration").FixValue(ctx, np.asarray(ref)[2 * n :])
        if applied:
            ctrl.GetInputPort("tau_applied").FixValue(ctx, a)
        ctx.SetDiscreteState(ctrl.EvalUniquePeriodicDiscreteUpdate(ctx))
        out.append([ctrl.read_state(ctx, g).tolist() for g in ("tau_m", "s", "H_hat")])
    memory = np.concatenate(
        [ctrl.read_state(ctx, p) for p in ("tau_hist", "q_hist", "z", "qdd_f", "k")]
    )
    return out, memory


@pytest.mark.parametrize("name", list(CONTROLLERS))
@pytest.mark.parametrize("m", [1, 2])
@pytest.mark.parametrize("applied", [False, True])
@pytest.mark.parametrize("cutoff", [None, 30.0])
def test_step_is_what_the_leaf_system_runs(name, m, applied, cutoff):
    spec = CONTROLLERS[name]
    gains = spec.gains_type(L=m * _H).validated(2)
    ctrl = make_controller(name, gains, 2, _H, qdd_cutoff_hz=cutoff, tau_applied_input=applied)
    leaf, leaf_memory = _run_leaf(ctrl, 9, applied)
    p = make_tde_step_params(spec.law, gains, 2, _H, qdd_cutoff_hz=cutoff)
    memory = p.initial_memory()
    for k in range(9):
        q, v, ref, a = _inputs(k)
        tau, s, H_hat, memory = tde_step(p, memory, q, v, ref, a if applied else None, k * _H)
        assert [tau, s, H_hat] == leaf[k]
    assert_array_equal(memory, leaf_memory)


@pytest.mark.parametrize("m", [1, 2])
def test_eq7_uses_the_applied_torque_m_samples_back(m):
    """H_hat_k = tau_applied over [t_k-m, t_k-m+1) - Mbar qdd_hat_k-m, never the command."""
    p = make_tde_step_params(CONTROLLERS["cnftsm_sta"].law, _gains(m * _H).validated(2), 2, _H)
    memory, applied, qs = p.initial_memory(), {}, {}
    for k in range(10):
        q, v, ref, a = _inputs(k)
        a = a if k > 0 else [0.0, 0.0]  # nothing was applied before t_0
        applied[k - 1], qs[k] = a, q  # fed at t_k: what was applied over [t_k-1, t_k)
        _, _, H_hat, memory = tde_step(p, memory, q, v, ref, a)
        for i in range(2):
            tau_km = applied[k - m][i] if k - m >= -1 else 0.0
            qdd = (q[i] - 2 * qs[k - m][i] + qs[k - 2 * m][i]) / (m * _H) ** 2 if k > 2 * m else 0.0
            assert_allclose(H_hat[i], tau_km - p.Mbar[i] * qdd, rtol=1e-12, atol=1e-12)


def test_qdd_filter_against_its_closed_form():
    """q_k = c (k h)^2 / 2 makes qdd_hat exactly c after the warm-up (T = 2L): the filtered
    estimate is then c (1 - a^j) at the j-th sample past it, a = exp(-2 pi f_c h), and with
    zero applied torque H_hat = -Mbar c (1 - a^j)."""
    fc, c, m = 25.0, [3.0, -2.0], 2
    a = math.exp(-2 * math.pi * fc * _H)
    p = make_tde_step_params(
        CONTROLLERS["cnftsm_sta"].law, _gains(m * _H).validated(2), 2, _H, qdd_cutoff_hz=fc
    )
    assert p.qdd_filter == a and p.memory_size == 3 * m * 2 + 4 + 2 + 1
    memory = p.initial_memory()
    for k in range(40):
        q = [0.5 * ci * (k * _H) ** 2 for ci in c]
        _, _, H_hat, memory = tde_step(p, memory, q, [0.0, 0.0], [0.0] * 6, [0.0, 0.0])
        j = k - 2 * m  # samples past the warm-up, k > 2m
        expected = [-p.Mbar[i] * c[i] * (1 - a**j) if j > 0 else 0.0 for i in range(2)]
        assert_allclose(H_hat, expected, rtol=1e-7, atol=1e-12)
    assert_allclose(memory[p.layout["qdd_f"]], [ci * (1 - a**35) for ci in c], rtol=1e-7)


def test_qdd_cutoff_must_be_positive():
    with pytest.raises(ValueError, match=r"qdd_cutoff_hz = -1 is outside"):
        make_controller("sm_sta", "paper-simulation", 2, _H, qdd_cutoff_hz=-1.0)
