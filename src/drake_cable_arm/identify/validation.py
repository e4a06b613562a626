"""Judging an identified model: its prediction of a held-out part of the log against the start
model's, and the TDE condition 0 < Mbar < 2 M(q) of the scenario's gains on it."""

from dataclasses import dataclass

import numpy as np

from ..controllers import CONTROLLERS
from ..plant.cable_arm import CableArmPlant
from ..scenario import resolve_run
from .fit import Shooting

MAX_CONDITION_SAMPLES = 400  # logged postures at which M(q) is evaluated


@dataclass
class Prediction:
    """One model on the held-out segments: the measured and the expected reading per sample
    (S, L + 1, n), the times, the RMSE and NRMSE per joint."""

    t: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray

    @property
    def rmse(self):
        e = (self.measured - self.predicted).reshape(-1, self.measured.shape[-1])
        return np.sqrt(np.mean(e**2, axis=0))

    @property
    def nrmse(self):
        q = self.measured.reshape(-1, self.measured.shape[-1])
        span = q.max(axis=0) - q.min(axis=0)
        return self.rmse / np.where(span > 0, span, np.nan)


def predict_held_out(shooting: Shooting, values) -> Prediction:
    """The model of the parameter ``values`` on ``shooting``'s segments, each from its own
    initial state fitted with the parameters held (both models are judged alike: the same
    segments, the same free initial states)."""
    r = shooting.fit_states(values).reshape(shooting.measured.shape)
    predicted = shooting.measured - r * shooting.noise.sigma
    idx = shooting.starts[:, None] + np.arange(shooting.length + 1)[None, :]
    return Prediction(shooting.log.t[idx], shooting.measured, predicted)


@dataclass
class ConditionRow:
    controller: str
    joint: int  # 1-based
    Mbar: float
    min_M: float  # min over the logged postures of the inertia tau_m sees, J + M_ii(q)
    max_M: float
    norm: float  # max over postures of ||I - (J + M(q))^-1 Mbar||_2 (the matrix form: < 1)

    @property
    def holds(self) -> bool:
        return bool(0.0 < self.Mbar < 2.0 * self.min_M)


def tde_condition(scenario, plant_config, q_samples) -> list[ConditionRow]:
    """0 < Mbar_i < 2 M_ii(q) for every built-in controller's Mbar of ``scenario`` and the
    inertia the motor torque drives on the arm ``plant_config`` (the motor's J plus the links'
    M(q) of the MultibodyPlant: with the cable taut, tau_m accelerates both), over the logged
    postures ``q_samples`` (N, n)."""
    arm = CableArmPlant(plant_config)
    plant, n = arm.plant, arm.num_joints
    context = plant.CreateDefaultContext()
    step = max(1, len(q_samples) // MAX_CONDITION_SAMPLES)
    inertias = []
    for q in q_samples[::step]:
        plant.SetPositions(context, q)
        inertias.append(plant.CalcMassMatrix(context) + np.diag(arm.motor.J))
    inertias = np.array(inertias)
    diag = np.diagonal(inertias, axis1=1, axis2=2)
    rows = []
    for name in CONTROLLERS:
        run = resolve_run(scenario, name)
        mbar = np.broadcast_to(np.asarray(run.gains.Mbar, dtype=float), (n,))
        norm = max(
            float(np.linalg.norm(np.eye(n) - np.linalg.solve(M, np.diag(mbar)), 2))
            for M in inertias
        )
        for i in range(n):
            rows.append(
                ConditionRow(name, i + 1, float(mbar[i]), diag[:, i].min(), diag[:, i].max(), norm)
            )
    return rows
