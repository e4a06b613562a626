"""The signals every run logs beyond the paper's, and their units.

What the controller received and what the plant did, so that an encoder, filter or TDE study
needs no re-run:

- ``q_meas``: the angle the controller received at t_k (after the sensor: noise, encoder
  quantisation; the plant's q with a perfect sensor);
- ``v_hat``: the velocity it received (the sensor's estimate, or the plant's v);
- ``v``: the plant's true joint velocity;
- ``qdd``: the plant's true link acceleration at t_k (from the link model (2), which the motor
  command reaches only through the cable state, so it is continuous at the sample);
- ``H_true``: the lumped dynamics of eq. (5), ``Mbar qdd + H = tau``, evaluated with the
  plant's true acceleration: H_true_k = tau_applied_k - Mbar qdd_k (Mbar the controller's).
  H_hat_k of eqs. (7)-(8) estimates it, so the TDE error is H_true - H_hat.

Units are part of the CSV header: ``q_1_rad``, ``tau_m_1_Nm``, ``s_1_rad_per_s``.
"""

import numpy as np

# Unit of each saved signal, as written in a CSV header (s: the controller's own, see
# ControllerSpec.sliding_unit).
SIGNAL_UNITS = {
    "t": "s",
    "q_ref": "rad",
    "q": "rad",
    "q_meas": "rad",
    "v": "rad/s",
    "v_hat": "rad/s",
    "qdd": "rad/s^2",
    "theta": "rad",
    "tau_m": "N m",
    "tau_applied": "N m",
    "s": None,
    "H_hat": "N m",
    "H_true": "N m",
}
# Logged at t_k itself (no controller output: no shift in ``aligned_logs``).
PLANT_SIDE = ("q_meas", "v_hat", "v", "qdd")


def measured_signal_ports(station):
    """{name: output port} of ``PLANT_SIDE`` of an ArmStation (``loop.station``) or a bare
    CableArmPlant (perfect measurements): what the controller's q and v inputs receive
    (``position_measured``, ``velocity_estimated``; the plant's q and v on a bare plant), the
    plant's v and, with the multibody link model, qdd (the closed form logs theta_dot and its
    drive input instead, from which ``add_closed_form_qdd`` computes qdd after the run)."""
    port, has = station.GetOutputPort, station.HasOutputPort
    ports = {
        "q_meas": port("position_measured" if has("position_measured") else "q"),
        "v_hat": port("velocity_estimated" if has("velocity_estimated") else "v"),
        "v": port("v"),
    }
    if has("qdd"):
        ports["qdd"] = port("qdd")
    else:
        ports["theta_dot"] = port("theta_dot")
        ports["drive_input"] = port("drive_input")
    return ports


def add_closed_form_qdd(logs, arm, raw):
    """Adds ``qdd`` to ``logs`` for a closed-form plant, from the logged state and
    disturbance at each t_k (``raw``: {name: N x n}) and the plant's own equations
    (planar_2r.Planar2R.acceleration of the link torque of eqs. 3 and 2), vectorised."""
    from ..plant.motor_cable import cable_torque, link_torque

    model = getattr(arm, "link_parameters", None)
    if model is None or "drive_input" not in raw or "qdd" in logs:
        return logs
    n = arm.num_joints
    q, v, theta = logs["q"].T, logs["v"].T, logs["theta"].T
    theta_dot, tau_d = raw["theta_dot"].T, raw["drive_input"][:, n:].T
    m, f = arm.motor, arm.friction
    col = lambda x: np.asarray(x, dtype=float)[:, None]  # noqa: E731 - per joint, broadcast
    tau_s = cable_torque(theta, theta_dot, q, v, col(m.Ks), col(m.Ds))
    tau_link = link_torque(tau_s, v, tau_d, col(f.Fv), col(f.Fc), f.v_smooth)
    # Planar2R.acceleration written out over all samples at once (M's entries as arrays).
    c2 = np.cos(q[1])
    m11, m12, m22 = model.a + 2 * model.b * c2, model.c + model.b * c2, model.c
    r = tau_link - model.bias(q, v) - model.gravity(q)
    det = m11 * m22 - m12 * m12
    logs["qdd"] = np.column_stack(
        [(m22 * r[0] - m12 * r[1]) / det, (m11 * r[1] - m12 * r[0]) / det]
    )
    return logs


def lumped_dynamics(tau_applied, qdd, Mbar):
    """H_true = tau_applied - Mbar qdd (eq. 5), row by row; ``Mbar`` per joint (n,)."""
    return np.asarray(tau_applied) - np.asarray(Mbar, dtype=float)[None, :] * np.asarray(qdd)


def unit_token(unit):
    """A unit as a header token: "N m" -> "Nm", "rad/s" -> "rad_per_s", "rad/s^2" ->
    "rad_per_s2"."""
    return unit.replace(" ", "").replace("/", "_per_").replace("^", "")


def csv_header(signals, num_joints, sliding_unit="rad/s"):
    """The CSV header of ``signals`` (after ``t``), e.g. ``t_s,q_1_rad,...,tau_m_1_Nm``."""
    columns = ["t_s"]
    for name in signals:
        unit = SIGNAL_UNITS.get(name, "") if name != "s" else sliding_unit
        suffix = f"_{unit_token(unit)}" if unit else ""
        columns += [f"{name}_{i + 1}{suffix}" for i in range(num_joints)]
    return ",".join(columns)


def add_lumped_dynamics(logs, Mbar):
    """Adds ``H_true`` to ``logs`` (aligned, with tau_applied and qdd) when ``Mbar`` is known
    and the controller estimates H; returns ``logs``."""
    if Mbar is not None and "H_hat" in logs and "qdd" in logs and "tau_applied" in logs:
        logs["H_true"] = lumped_dynamics(logs["tau_applied"], logs["qdd"], Mbar)
    return logs


def controller_mbar(controller, num_joints):
    """Mbar per joint of a built controller (its validated gains), or None."""
    gains = getattr(controller, "gains", None)
    mbar = getattr(gains, "Mbar", None)
    if mbar is None:
        return None
    return np.broadcast_to(np.asarray(mbar, dtype=float), (num_joints,)).copy()
