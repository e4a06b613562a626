"""The fit: multiple shooting (``shooting``) solved by ``scipy.optimize.least_squares``.

Unknowns: the fitted parameters (in units of their scale, bounded by the schema's ranges) and,
per segment, its initial state: the joint angle q0 and velocity v0 and, where the log has no
motor angle, the cable stretch theta0 - q0 (theta_dot0 = v0 then). They are free variables
rather than read off the log: a quantised angle (0.045 deg) is off by up to one count, which the
stiff cable turns into newtons of torque (Ks 2e4 N m/rad x 7.9e-4 rad = 16 N m), and a
differentiated one is noisy. Each segment's own variables touch only its own residuals, so one
simulation pass with one of them perturbed in every segment at once gives that column for all
segments: a Jacobian costs (parameters + 2 or 3 x joints + 1) passes over the fitted log,
however many segments. Residuals are (q_measured - expected reading) / sigma at every sample,
sigma the scenario's stated encoder noise (quantisation step / sqrt(12) and the Gaussian noise
added in quadrature).

Intervals: from the Jacobian J at the optimum and the residual variance s^2 = SSR / (m - P):
cov = s^2 (J^T J)^-1, its block of the parameters (the initial states profiled out per segment,
a Schur complement), 95 % from Student's t. A parameter whose column, after the initial states
are profiled out, is flat, or whose interval reaches past its allowed range, is reported as not
identifiable from this log.
"""

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares
from scipy.signal import savgol_filter
from scipy.stats import t as student_t

from .logs import MeasuredLog
from .parameters import with_values
from .shooting import ModelSpec, simulate_segments

# Finite-difference steps: a parameter's (in its scale), and q0 (rad), v0 (rad/s), stretch (rad).
PARAMETER_STEP = 1e-4
STATE_STEPS = {"q0": 1e-6, "v0": 1e-5, "stretch": 1e-8}
# A parameter whose profiled column moves the weighted residuals by less than this (their
# norm, in units of sigma) for a change of 100 % of its scale is flat.
FLAT_NORM = 1e-3
DIVERGED = 1e8  # the residual (in sigma) of a sample whose simulation is not finite
DENSE_LIMIT = 4e7  # Jacobian entries (8 bytes each) up to which the dense solver is used
SMOOTH_WINDOW_S = 0.031  # the Savitzky-Golay window of the starting guesses, s


@dataclass
class Model:
    """What the fit varies and what it holds: the scenario's plant and loop pieces (a ModelSpec
    without the fitted values), the fitted parameters, the joint count."""

    spec: ModelSpec
    parameters: list
    num_joints: int

    def spec_for(self, values) -> ModelSpec:
        plant = with_values(self.spec.plant, self.parameters, values, self.num_joints)
        return ModelSpec(plant, self.spec.disturbance, self.spec.simulator, self.spec.tau_max)


class Engine:
    """Runs simulation passes on a TaskPool (or in this process), the segments split into one
    chunk per worker."""

    def __init__(self, pool):
        self.pool = pool
        self.passes = 0

    def run(self, specs_and_states, t0s, period, taus):
        """[q (S, L + 1, n) for (spec, x0s) in specs_and_states]."""
        jobs = self.pool.jobs if self.pool is not None else 1
        chunks = np.array_split(np.arange(len(t0s)), min(jobs, len(t0s)))
        tasks = [
            (spec, t0s[c], period, taus[c], x0s[c])
            for spec, x0s in specs_and_states
            for c in chunks
        ]
        if self.pool is None:
            results = [simulate_segments(*task) for task in tasks]
        else:
            results = self.pool.map(simulate_segments, tasks)
        self.passes += len(specs_and_states)
        k = len(chunks)
        return [np.concatenate(results[i * k : (i + 1) * k]) for i in range(len(specs_and_states))]


@dataclass
class Noise:
    """The measurement model: reading = q - bias + noise of standard deviation sigma (rad)."""

    sigma: float
    bias: float
    stated: bool  # False: the scenario states no noise (residuals in rad, sigma = 1)

    @staticmethod
    def of(sensor):
        res = np.radians(sensor.encoder_resolution_deg or 0.0)
        noise = np.radians(max(sensor.noise_std_deg, default=0.0))
        sigma = float(np.hypot(res / np.sqrt(12.0), noise))
        # Drake's RotaryEncoders truncate: the reading is on average half a count below q.
        return Noise(sigma if sigma > 0 else 1.0, float(res / 2.0), sigma > 0)


class Shooting:
    """The multiple-shooting problem on ``log`` with segments of ``length`` samples."""

    def __init__(self, log: MeasuredLog, length: int, model: Model, noise: Noise, engine):
        self.log, self.length, self.model = log, length, model
        self.noise, self.engine = noise, engine
        self.n = model.num_joints
        self.starts = np.arange(0, len(log.t) - length, length)
        self.S = len(self.starts)
        self.kinds = ["q0", "v0"] + ([] if log.theta is not None else ["stretch"])
        self.F = len(self.kinds) * self.n  # free variables per segment
        self.p = len(model.parameters)
        idx = self.starts[:, None] + np.arange(length + 1)[None, :]
        self.measured = log.q[idx]  # (S, L + 1, n)
        self.t0s = log.t[self.starts]
        self.taus = log.tau[self.starts[:, None] + np.arange(length)[None, :]]
        self.period = log.period
        window = _odd(SMOOTH_WINDOW_S / self.period, len(log.t))
        self.q_smooth = savgol_filter(log.q, window, 3, axis=0)
        self.v_smooth = savgol_filter(log.q, window, 3, deriv=1, delta=self.period, axis=0)
        if log.theta is not None:
            self.theta_dot = savgol_filter(log.theta, window, 3, deriv=1, delta=self.period, axis=0)
        self._cache = {}

    # -- the unknowns ----------------------------------------------------------------------
    def initial_guess(self, values):
        """The free initial states from the smoothed log (the stretch quasi-static, from the
        motor equation with the parameters ``values``)."""
        a = self.starts
        parts = [self.q_smooth[a] + self.noise.bias, self.v_smooth[a]]
        if "stretch" in self.kinds:
            plant = self.model.spec_for(values).plant
            m = plant.motor.validated(self.n)
            parts.append((self.log.tau[a] - m.Dm * self.v_smooth[a]) / m.Ks)
        return np.concatenate(parts, axis=1).reshape(-1)

    def states(self, free):
        """[q; v; theta; theta_dot] at every segment start (S, 4n) from the free variables."""
        n = self.n
        f = free.reshape(self.S, self.F)
        q0, v0 = f[:, :n], f[:, n : 2 * n]
        if "stretch" in self.kinds:
            theta0, theta_dot0 = q0 + f[:, 2 * n :], v0
        else:
            theta0 = self.log.theta[self.starts]
            theta_dot0 = self.theta_dot[self.starts]
        return np.concatenate([q0, v0, theta0, theta_dot0], axis=1)

    def split(self, x):
        return x[: self.p], x[self.p :]

    def values(self, z):
        return np.array([zi * p.scale for zi, p in zip(z, self.model.parameters, strict=True)])

    # -- residuals and Jacobian ------------------------------------------------------------
    def _residual(self, q):
        r = ((self.measured - (q - self.noise.bias)) / self.noise.sigma).reshape(-1)
        # A parameter vector whose open-loop segment blows up is far off, not an error: a
        # large finite misfit keeps the optimiser stepping back from it.
        return np.nan_to_num(r, nan=DIVERGED, posinf=DIVERGED, neginf=-DIVERGED)

    def predict(self, jobs):
        """Residual vectors of [(z, free)]."""
        runs = [(self.model.spec_for(self.values(z)), self.states(free)) for z, free in jobs]
        qs = self.engine.run(runs, self.t0s, self.period, self.taus)
        return [self._residual(q) for q in qs]

    def fun(self, x, fixed=None):
        z, free = self._unknowns(x, fixed)
        key = (z.tobytes(), free.tobytes())
        if key not in self._cache:
            self._cache = {key: self.predict([(z, free)])[0]}
        return self._cache[key]

    def _unknowns(self, x, fixed):
        if fixed is not None:  # only the initial states vary
            return np.asarray(fixed, dtype=float), x
        return self.split(x)

    def jac(self, x, fixed=None):
        """The sparse Jacobian: dense columns of the parameters, one block per segment."""
        z, free = self._unknowns(x, fixed)
        r0 = self.fun(x, fixed)
        jobs = []
        if fixed is None:
            for k in range(self.p):
                dz = z.copy()
                dz[k] += PARAMETER_STEP
                jobs.append((dz, free))
        steps = [STATE_STEPS[kind] for kind in self.kinds for _ in range(self.n)]
        for c, step in enumerate(steps):
            df = free.reshape(self.S, self.F).copy()
            df[:, c] += step
            jobs.append((z, df.reshape(-1)))
        rs = self.predict(jobs)
        p = 0 if fixed is not None else self.p
        dense = np.column_stack([(r - r0) / PARAMETER_STEP for r in rs[:p]]) if p else None
        rows_per = (self.length + 1) * self.n
        blocks = np.stack(
            [(r - r0).reshape(self.S, rows_per) / s for r, s in zip(rs[p:], steps, strict=True)],
            axis=2,
        )  # (S, rows, F)
        free_part = sparse.block_diag(list(blocks), format="csr")
        if dense is None:
            return free_part
        return sparse.hstack([sparse.csr_matrix(dense), free_part], format="csr")

    # -- solving ---------------------------------------------------------------------------
    def solve(self, max_nfev=40):
        """least_squares over the parameters and the initial states; returns a FitResult."""
        params = self.model.parameters
        z0 = np.array([p.start / p.scale for p in params])
        x0 = np.concatenate([z0, self.initial_guess(self.values(z0))])
        lo = [p.low / p.scale + (1e-9 if p.low_open else 0.0) for p in params]
        hi = [p.high / p.scale for p in params]
        lo += [-np.inf] * (len(x0) - self.p)
        hi += [np.inf] * (len(x0) - self.p)
        x0[: self.p] = np.clip(x0[: self.p], np.array(lo[: self.p]) + 1e-9, hi[: self.p])
        result = least_squares(
            self.fun, x0, bounds=(lo, hi), max_nfev=max_nfev, **self._solver(len(x0))
        )
        return self.summarise(result.x, result.nfev, result.status)

    def fit_states(self, values, max_nfev=20):
        """The initial states alone for the parameters ``values`` (validation); returns the
        residuals at the optimum, in units of sigma."""
        z = np.array([v / p.scale for v, p in zip(values, self.model.parameters, strict=True)])
        x0 = self.initial_guess(values)
        result = least_squares(
            self.fun, x0, kwargs={"fixed": z}, max_nfev=max_nfev, **self._solver(len(x0))
        )
        return self.fun(result.x, z)

    def _solver(self, unknowns):
        """least_squares options: trust-region reflective; the exact (dense SVD) subproblem
        while the Jacobian fits in DENSE_LIMIT entries (it converges in a third of the
        evaluations of LSMR here), LSMR on the sparse Jacobian beyond."""
        rows = self.S * (self.length + 1) * self.n
        dense = rows * unknowns <= DENSE_LIMIT
        jac = (lambda x, **kw: self.jac(x, **kw).toarray()) if dense else self.jac
        return dict(
            jac=jac,
            method="trf",
            tr_solver="exact" if dense else "lsmr",
            x_scale="jac",
            xtol=1e-8,
            ftol=1e-6,
        )

    def summarise(self, x, nfev, status):
        z, _ = self.split(x)
        r = self.fun(x)
        J = self.jac(x).tocsr()
        m, P = len(r), len(x)
        dof = max(m - P, 1)
        s2 = float(r @ r) / dof
        reduced = self._profiled(J)  # (m, p): the parameters' columns, states profiled out
        norms = np.linalg.norm(reduced, axis=0)
        flat = (norms < FLAT_NORM) | (norms < 1e-9 * max(norms.max(initial=0.0), 1e-300))
        std = np.full(self.p, np.nan)
        keep = np.flatnonzero(~flat)
        if keep.size:
            fisher = reduced[:, keep].T @ reduced[:, keep]
            cov = s2 * np.linalg.pinv(fisher, rcond=1e-12)
            std[keep] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        tq = float(student_t.ppf(0.975, dof))
        return FitResult(
            parameters=self.model.parameters,
            estimate=self.values(z),
            std=std * np.array([p.scale for p in self.model.parameters]),
            t_quantile=tq,
            flat=flat,
            column_norm=norms,
            residual_variance=s2,
            samples=m,
            unknowns=P,
            segments=self.S,
            nfev=nfev,
            status=status,
            passes=self.engine.passes,
        )

    def _profiled(self, J):
        """The parameters' columns of J with each segment's initial-state columns projected
        out (per segment: Jp - Jf Jf^+ Jp), so that their norms and Gram matrix are those of the
        parameters' information after the states are fitted."""
        rows_per = (self.length + 1) * self.n
        dense = J[:, : self.p].toarray()
        out = np.empty_like(dense)
        for j in range(self.S):
            rows = slice(j * rows_per, (j + 1) * rows_per)
            cols = slice(self.p + j * self.F, self.p + (j + 1) * self.F)
            Jf = J[rows, cols].toarray()
            Jp = dense[rows]
            coef, *_ = np.linalg.lstsq(Jf, Jp, rcond=None)
            out[rows] = Jp - Jf @ coef
        return out


@dataclass
class FitResult:
    parameters: list
    estimate: np.ndarray
    std: np.ndarray  # nan where flat
    t_quantile: float
    flat: np.ndarray
    column_norm: np.ndarray
    residual_variance: float
    samples: int
    unknowns: int
    segments: int
    nfev: int
    status: int
    passes: int
    log_path: str = ""

    def interval(self, k):
        """The 95 % interval of parameter k (nan, nan where it is flat)."""
        half = self.t_quantile * self.std[k]
        return self.estimate[k] - half, self.estimate[k] + half

    def identifiable(self, k) -> bool:
        """False where the column is flat or the interval reaches past the allowed range."""
        if self.flat[k]:
            return False
        low, high = self.interval(k)
        p = self.parameters[k]
        return bool(np.isfinite(low) and np.isfinite(high) and low > p.low and high < p.high)

    def reason(self, k) -> str:
        if self.flat[k]:
            return "flat Jacobian column: the log does not excite it"
        if not self.identifiable(k):
            return "the 95 % interval reaches past its allowed range"
        return ""


def _odd(samples, limit):
    """An odd Savitzky-Golay window of about ``samples`` samples, at least 5, at most the log."""
    w = max(5, int(round(samples)) | 1)
    top = limit if limit % 2 else limit - 1
    return min(w, top)
