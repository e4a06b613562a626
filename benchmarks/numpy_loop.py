"""Section 3 of the speed benchmark: the closed loop as a plain NumPy program (what a user
would write without Drake), timed on a short run and scaled, checked against the Drake run."""

import math
import time

import numpy as np

from common import PROPOSED, Settings, load, rmse_deg

# Link model of the model card (the URDF models/cable_arm_2dof.urdf): uniform rods.
LINKS = {
    "m1": 2.5,
    "l1": 0.30,
    "c1": 0.15,
    "I1": 2.5 * 0.30**2 / 12,
    "m2": 1.2,
    "l2": 0.25,
    "c2": 0.125,
    "I2": 1.2 * 0.25**2 / 12,
}


def quintic(times, waypoints, t):
    """Table 1 reference at t: the quintic per segment at rest at each waypoint (clamped)."""
    t = min(max(t, times[0]), times[-1])
    j = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
    T = times[j + 1] - times[j]
    x = (t - times[j]) / T
    p0, dp = waypoints[:, j], waypoints[:, j + 1] - waypoints[:, j]
    return (
        p0 + dp * (10 * x**3 - 15 * x**4 + 6 * x**5),
        dp * (30 * x**2 - 60 * x**3 + 30 * x**4) / T,
        dp * (60 * x - 180 * x**2 + 120 * x**3) / T**2,
    )


def imported_step(scenario, n):
    """The package's proposed controller as the framework-free TDE step the LeafSystem wraps
    (``controllers.tde.tde_step``: law, eqs. 7-8, warm-up, integrals), called from the NumPy
    loop (not copied). Returns (params, initial memory)."""
    from drake_cable_arm.controllers import controller_spec, load_gains
    from drake_cable_arm.controllers.tde import make_tde_step_params

    gains = load_gains(PROPOSED, scenario.gains).validated(n)
    params = make_tde_step_params(controller_spec(PROPOSED).law, gains, n, scenario.period)
    return params, params.initial_memory()


def numpy_loop(scenario, duration, dt=2.5e-4):
    """The closed loop without Drake; returns (q, q_ref) at t_k = k h, k = 0 .. N."""
    n, h = 2, scenario.period
    motor, fric = scenario.plant.motor.validated(n), scenario.plant.friction.validated(n)
    J, Dm, Ks, Ds = motor.J, motor.Dm, motor.Ks, motor.Ds
    Fv, Fc, vs = fric.Fv, fric.Fc, fric.v_smooth
    g0, P = scenario.plant.gravity, LINKS
    amp, w = scenario.disturbance.amplitude, 2.0 * math.pi * scenario.disturbance.frequency_hz
    times = np.asarray(scenario.reference.times, dtype=float)
    waypoints = np.radians(np.asarray(scenario.reference.waypoints_deg, dtype=float))
    a11 = P["m1"] * P["c1"] ** 2 + P["I1"] + P["m2"] * (P["l1"] ** 2 + P["c2"] ** 2) + P["I2"]
    a12, a22 = P["m2"] * P["l1"] * P["c2"], P["m2"] * P["c2"] ** 2 + P["I2"]
    g1, g2 = (P["m1"] * P["c1"] + P["m2"] * P["l1"]) * g0, P["m2"] * P["c2"] * g0

    def f(t, x, tau_m):
        q, v, th, thd = x[0:2], x[2:4], x[4:6], x[6:8]
        c, s = math.cos(q[1]), math.sin(q[1])
        M = np.array([[a11 + 2 * a12 * c, a22 + a12 * c], [a22 + a12 * c, a22]])
        b = -a12 * s
        C = np.array([[b * v[1], b * (v[0] + v[1])], [-b * v[0], 0.0]])
        c12 = math.cos(q[0] + q[1])
        G = np.array([g1 * math.cos(q[0]) + g2 * c12, g2 * c12])
        tau_s = Ks * (th - q) + Ds * (thd - v)  # (3)
        Fr = Fv * v + Fc * np.tanh(v / vs)
        qdd = np.linalg.solve(M, tau_s - Fr - amp * math.sin(w * t) - C @ v - G)  # (2)
        thdd = (tau_m - tau_s - Dm * thd) / J  # (1)
        return np.concatenate([v, qdd, thd, thdd])

    from drake_cable_arm.controllers.tde import tde_step

    params, memory = imported_step(scenario, n)
    N, sub = int(round(duration / h)), int(round(h / dt))
    x = np.zeros(8)
    q_log, qr_log = np.zeros((N + 1, n)), np.zeros((N + 1, n))
    for k in range(N + 1):
        t = k * h
        q, v = x[0:2].copy(), x[2:4].copy()
        qr, qr_d, qr_dd = quintic(times, waypoints, t)
        q_log[k], qr_log[k] = q, qr
        if k == N:
            break
        tau, _, _, memory = tde_step(
            params,
            memory,
            q.tolist(),
            v.tolist(),
            qr.tolist() + qr_d.tolist() + qr_dd.tolist(),
            None,
            t,
        )
        tau = np.array(tau)  # (7), (8), (20), ZOH
        for j in range(sub):  # RK4, ZOH tau
            tj = t + j * dt
            k1 = f(tj, x, tau)
            k2 = f(tj + dt / 2, x + dt / 2 * k1, tau)
            k3 = f(tj + dt / 2, x + dt / 2 * k2, tau)
            k4 = f(tj + dt, x + dt * k3, tau)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q_log, qr_log


def bench_numpy(s: Settings, drake_logs):
    scenario = load(s.duration)
    walls, cpus = [], []
    for _ in range(s.repeats):
        start, cpu = time.perf_counter(), time.process_time()
        q, qr = numpy_loop(scenario, s.numpy_duration)
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    wall, scale = min(walls), s.duration / s.numpy_duration
    rows = q.shape[0]
    dq, dqr = drake_logs["q"][:rows], drake_logs["q_ref"][:rows]
    return {
        "duration": s.numpy_duration,
        "scaled_to": s.duration,
        "simulate_s": wall,
        "simulate_all_s": walls,
        "scaled_simulate_s": wall * scale,
        "cpu_s": min(cpus),
        "scaled_cpu_s": min(cpus) * scale,
        "rtf": s.numpy_duration / wall,
        "max_abs_dq_vs_drake_deg": float(np.degrees(np.abs(q - dq).max())),
        "rmse_numpy_deg": rmse_deg(qr, q),
        "rmse_drake_deg": rmse_deg(dqr, dq),
        "law_signature": "controllers.tde.tde_step (floats)",
    }
