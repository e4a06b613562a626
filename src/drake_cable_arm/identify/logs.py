"""Reading a robot's log for ``identify``: a log of this package (``simulate``'s
``<controller>.npz``, ``hardware-sim``'s ``hardware_sim.npz``, ``controller``'s
``controller.npz``) or a CSV with the columns ``t`` (s), ``q_1..q_n`` (rad), ``tau_m_1..tau_m_n``
(N m) and optionally ``theta_1..theta_n`` (rad), one row per sample.

Every log is read into one convention: row k holds the time t_k, the measured joint angle at
t_k and the motor torque applied over [t_k, t_k+1) (both the simulate log and the bridge's
logs record it so). Every refusal is one ConfigError naming the log and what is wrong.
"""

import os
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

# (measured angle, applied torque) of each npz kind, first choice first: what the encoders gave
# (q_meas) where the log holds it, and the torque that reached the plant.
NPZ_ANGLES = ("q_meas", "q")
NPZ_TORQUES = ("tau_applied", "tau_m")
CSV_COLUMNS = "t, q_1..q_n (rad), tau_m_1..tau_m_n (N m), optionally theta_1..theta_n (rad)"


@dataclass
class MeasuredLog:
    """One log: t (N,), q (N, n) measured angles, tau (N, n) the torque over [t_k, t_k+1),
    theta (N, n) or None, and where each came from."""

    path: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    theta: np.ndarray | None
    columns: str

    @property
    def period(self) -> float:
        return float(np.median(np.diff(self.t)))

    @property
    def num_joints(self) -> int:
        return self.q.shape[1]

    def window(self, start: int, stop: int) -> "MeasuredLog":
        """The samples [start, stop)."""
        theta = None if self.theta is None else self.theta[start:stop]
        return MeasuredLog(
            self.path, self.t[start:stop], self.q[start:stop], self.tau[start:stop], theta,
            self.columns,
        )  # fmt: skip


def read_log(path, num_joints: int, min_samples: int = 2) -> MeasuredLog:
    """The log at ``path`` (.npz or .csv) for an arm of ``num_joints`` joints, checked: the
    columns present, one per joint, time finite and strictly increasing, no NaN sample, and at
    least ``min_samples`` samples (one segment of the fit)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ConfigError(f"--log {path!r}: no such file", path="--log", file=path)
    if path.endswith(".npz"):
        t, q, tau, theta, columns = _read_npz(path)
    elif path.endswith(".csv"):
        t, q, tau, theta, columns = _read_csv(path, num_joints)
    else:
        raise ConfigError(
            f"--log {path!r} is neither .npz (a log of simulate, hardware-sim or controller) "
            f"nor .csv (columns {CSV_COLUMNS})",
            path="--log",
            file=path,
        )
    log = MeasuredLog(path, t, q, tau, theta, columns)
    _check(log, num_joints, min_samples)
    return log


def _read_npz(path):
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except Exception as err:  # noqa: BLE001 - a broken or foreign file, in one line
        raise ConfigError(
            f"--log {path!r} could not be read as .npz: {err}", path="--log", file=path
        ) from None
    angle = next((k for k in NPZ_ANGLES if k in arrays), None)
    torque = next((k for k in NPZ_TORQUES if k in arrays), None)
    for name, found, options in (("t", "t" in arrays, ("t",)), ("angle", angle, NPZ_ANGLES),
                                 ("torque", torque, NPZ_TORQUES)):  # fmt: skip
        if not found:
            raise ConfigError(
                f"--log {path!r} has no column {' or '.join(options)} ({name}): it holds "
                f"{', '.join(sorted(arrays)) or 'nothing'}",
                path="--log",
                file=path,
            )
    theta = arrays.get("theta")
    columns = f"t, {angle}, {torque}" + (", theta" if theta is not None else "")
    return (
        _float(path, "t", arrays["t"]),
        _float(path, angle, arrays[angle]),
        _float(path, torque, arrays[torque]),
        None if theta is None else _float(path, "theta", theta),
        columns,
    )


def _float(path, name, array):
    try:
        return np.asarray(array, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(
            f"--log {path!r}: column {name} is not numbers", path="--log", file=path
        ) from None


def _read_csv(path, n):
    try:
        with open(path, encoding="utf-8") as f:
            header = [h.strip() for h in f.readline().split(",")]
            rows = [line for line in f if line.strip()]
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(
            f"--log {path!r} could not be read: {err}", path="--log", file=path
        ) from None
    index = {h: i for i, h in enumerate(header)}
    joints = sorted(
        int(h[2:]) for h in header if h.startswith("q_") and h[2:].isdigit()
    )  # fmt: skip
    if joints and joints != list(range(1, len(joints) + 1)):
        raise ConfigError(
            f"--log {path!r}: the q columns are q_{joints}, not q_1..q_m", path="--log", file=path
        )
    if len(joints) != n and joints:
        raise ConfigError(
            f"--log {path!r} has {len(joints)} joint columns q_1..q_{len(joints)} but the "
            f"scenario's arm has {n} joints",
            path="--log",
            file=path,
        )
    want = ["t"] + [f"q_{i}" for i in range(1, n + 1)] + [f"tau_m_{i}" for i in range(1, n + 1)]
    missing = [c for c in want if c not in index]
    if missing:
        raise ConfigError(
            f"--log {path!r} has no column {', '.join(missing)}: a CSV log needs {CSV_COLUMNS}",
            path="--log",
            file=path,
        )
    has_theta = all(f"theta_{i}" in index for i in range(1, n + 1))
    table = []
    for number, line in enumerate(rows, start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            raise ConfigError(
                f"--log {path!r} line {number} has {len(cells)} values, the header {len(header)}",
                path="--log",
                file=path,
            )
        try:
            table.append([float(c) for c in cells])
        except ValueError:
            raise ConfigError(
                f"--log {path!r} line {number} holds a value that is not a number",
                path="--log",
                file=path,
            ) from None
    table = np.array(table, dtype=float).reshape(-1, len(header))

    def cols(prefix):
        return table[:, [index[f"{prefix}_{i}"] for i in range(1, n + 1)]]

    theta = cols("theta") if has_theta else None
    columns = "t, q_i, tau_m_i" + (", theta_i" if has_theta else "")
    return table[:, index["t"]], cols("q"), cols("tau_m"), theta, columns


def _check(log, n, min_samples):
    path, t = log.path, log.t
    if t.ndim != 1:
        raise ConfigError(
            f"--log {path!r}: t has shape {t.shape}, expected one value per sample",
            path="--log",
            file=path,
        )
    for name, attr in (("q", "q"), ("tau_m", "tau"), ("theta", "theta")):
        x = getattr(log, attr)
        if x is None:
            continue
        if x.ndim == 1 and n == 1:
            x = x[:, None]
            setattr(log, attr, x)
        if x.ndim != 2 or x.shape[0] != t.size:
            raise ConfigError(
                f"--log {path!r}: {name} has shape {x.shape}, expected ({t.size}, {n}) "
                "(one row per sample of t)",
                path="--log",
                file=path,
            )
        if x.shape[1] != n:
            raise ConfigError(
                f"--log {path!r}: {name} has {x.shape[1]} joints but the scenario's arm has {n}",
                path="--log",
                file=path,
            )
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
        if bad.size:
            raise ConfigError(
                f"--log {path!r}: {name} is not finite (NaN or inf) at {bad.size} samples, "
                f"the first at t = {t[bad[0]]:g} s (row {bad[0]})",
                path="--log",
                file=path,
            )
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ConfigError(
            f"--log {path!r}: t is not finite at row {bad[0]} (t = {t[bad[0]]})",
            path="--log",
            file=path,
        )
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise ConfigError(
            f"--log {path!r}: t is not strictly increasing: t = {t[k]:g} s at row {k}, then "
            f"{t[k + 1]:g} s",
            path="--log",
            file=path,
        )
    if t.size < min_samples:
        raise ConfigError(
            f"--log {path!r} holds {t.size} samples ({t[-1] - t[0] if t.size else 0:g} s): "
            f"shorter than one segment of the fit ({min_samples} samples)",
            path="--log",
            file=path,
        )
    if steps.size and np.max(np.abs(steps - np.median(steps))) > 1e-6 * np.median(steps) + 1e-9:
        raise ConfigError(
            f"--log {path!r}: t is not evenly sampled (steps from {steps.min():g} to "
            f"{steps.max():g} s): identify needs one sample per controller period",
            path="--log",
            file=path,
        )
