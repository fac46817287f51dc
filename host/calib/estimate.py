"""Least-squares calibration of each triad from a lab run (docs/calibration.md).

Model, per window w (a static stop or a constant-rate turn) and sensor axis i,
with z the mean output counts * lsb / T over the window (rad/s or m/s^2):

    z_wi = sum_j K_ij a_wj + b_i + a_i |sum_j K_ij a_wj| + sum_j G_ij f_wj + e_wi

a_w the reference (mean omega_is_s or f_s of the window under the nominal
table, labtable.window_means), K the full measurement matrix (installation x
non-orthogonality x scale factors: row i = the sensitive axis times its scale
factor), b the bias, a the scale-factor asymmetry, G the gyros' g-sensitivity
(optional).  The accelerometers use the static windows, the gyros all.

The errors e have two parts: the sensor noise of the window mean (per-sample
variance pooled from the static windows, over the window length) and the
reference errors the table's errors cause, common to many windows and to the
three axes: J P J^T with J = K d a_w / d t (the table errors t, their 1-sigma
from the plan, P = diag(sigma^2)).  Generalised least squares on all windows
and axes at once, theta = (A^T R^-1 A)^-1 A^T R^-1 z, covariance
(A^T R^-1 A)^-1; the |.| term and J are evaluated at the current estimate
and the solve repeated (Gauss-Newton: the second pass moves the estimate
by < 0.01 sigma, a third by < 1e-8 sigma).

Why least squares first (and not the systematic, navigation-based Kalman
filter): with a rate-and-position table the references are known in every
window, the problem is linear in the parameters, and least squares gives the
estimate and its covariance in closed form, which the Monte Carlo and the
Cramér-Rao bound can check exactly.  The systematic filter is for units that
cannot leave the vehicle and is left for later (docs/calibration.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..sim import labtable
from ..sim.calplan import CalibrationPlan
from ..sim.installation import measurement_matrix
from ..sim.scenario import TriadConfig

TRIADS = ("gyro", "accel")


def parameter_names(triad: str, asymmetry: bool, g_sensitivity: bool) -> tuple[str, ...]:
    names = [f"K[{i}][{j}]" for i in range(3) for j in range(3)] + [f"bias[{i}]" for i in range(3)]
    if asymmetry:
        names += [f"asymmetry[{i}]" for i in range(3)]
    if g_sensitivity and triad == "gyro":
        names += [f"g_sensitivity[{i}][{j}]" for i in range(3) for j in range(3)]
    return tuple(names)


def used_windows(plan: CalibrationPlan, triad: str) -> np.ndarray:
    """Indices of the segments a triad is calibrated from: the accelerometers
    from the static stops (a turning table smears gravity), the gyros from all."""
    kinds = [s.kind for s in labtable.segments(plan)]
    return np.array([k for k, kind in enumerate(kinds) if triad == "gyro" or kind == "static"], dtype=int)


def drawing(plan: CalibrationPlan, triad: str) -> TriadConfig:
    return plan.imu.gyro if triad == "gyro" else plan.imu.accel


def sensor_model(theta: np.ndarray, a: np.ndarray, f: np.ndarray, asymmetry: bool, g_sensitivity: bool) -> np.ndarray:
    """Mean outputs (windows, 3) of the model for parameters theta."""
    k = theta[:9].reshape(3, 3)
    out = a @ k.T + theta[9:12]
    n = 12
    if asymmetry:
        out = out + theta[n:n + 3] * np.abs(a @ k.T)
        n += 3
    if g_sensitivity:
        out = out + f @ theta[n:n + 9].reshape(3, 3).T
    return out


def _design(a: np.ndarray, f: np.ndarray, k: np.ndarray, n_params: int, asymmetry: bool,
            g_sensitivity: bool) -> np.ndarray:
    """A with rows (window w, axis i) in the order w * 3 + i."""
    w = a.shape[0]
    design = np.zeros((w, 3, n_params))
    magnitude = np.abs(a @ k.T)
    for i in range(3):
        design[:, i, 3 * i:3 * i + 3] = a
        design[:, i, 9 + i] = 1.0
        col = 12
        if asymmetry:
            design[:, i, col + i] = magnitude[:, i]
            col += 3
        if g_sensitivity:
            design[:, i, col + 3 * i:col + 3 * i + 3] = f
    return design.reshape(3 * w, n_params)


@functools.lru_cache(maxsize=16)
def reference_jacobians(plan: CalibrationPlan) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The nominal references (omega, f: segments x 3), their derivatives with
    respect to the table errors (segments x 3 x errors) by central
    differences of labtable.window_means, and the errors' 1-sigma."""
    sigma = labtable.error_sigmas(plan)
    commanded = labtable.true_rates(plan)
    omega0, f0 = labtable.window_means(plan, None, commanded)
    d_omega = np.zeros(omega0.shape + (sigma.shape[0],))
    d_f = np.zeros(f0.shape + (sigma.shape[0],))
    for t in range(sigma.shape[0]):
        if sigma[t] == 0.0:
            continue
        h = np.zeros(sigma.shape[0])
        h[t] = sigma[t]  # the model is smooth: a one-sigma step is well inside its linear range
        op, fp = labtable.window_means(plan, labtable.errors_from_vector(h), commanded)
        om, fm = labtable.window_means(plan, labtable.errors_from_vector(-h), commanded)
        d_omega[..., t] = (op - om) / (2.0 * h[t])
        d_f[..., t] = (fp - fm) / (2.0 * h[t])
    return omega0, f0, d_omega, d_f


def window_statistics(counts: np.ndarray, windows, lsb: float, step_s: float, static: np.ndarray):
    """Mean output per window (windows, 3) in SI and the variance (3,) of one
    sample's white noise, pooled over the static windows.

    The variance comes from the scatter of block means (blocks of m samples,
    at least 16 blocks in the shortest static window), not of single samples:
    the counts carry their quantisation remainder from sample to sample, so a
    sum of m counts errs by under 2 lsb whatever m, while the white noise of
    a sum grows as m.  With a noise below one lsb per sample (the paper's
    gyros) single samples would show mostly quantisation."""
    scale = lsb / step_s
    means = np.array([counts[s:s + n].sum(axis=0) * scale / n for s, n in windows])
    shortest = min(windows[k][1] for k in static)
    m = max(1, shortest // 16)
    sum_sq = np.zeros(3)
    dof = 0
    for k in static:
        s, n = windows[k]
        blocks = n // m
        x = counts[s:s + blocks * m].reshape(blocks, m, 3).sum(axis=1) * (scale / m)
        sum_sq += ((x - x.mean(axis=0)) ** 2).sum(axis=0) * m
        dof += blocks - 1
    return means, sum_sq / max(dof, 1)


def _gls_with_nuisance(design: np.ndarray, jac: np.ndarray, sigma_t: np.ndarray, noise_var: np.ndarray,
                       z: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """GLS with R = diag(noise_var) + J diag(sigma_t^2) J^T, solved in its
    equivalent, better conditioned form: theta and the table errors t
    together, t with its prior, by QR on the stacked whitened system

        [A / s_n   J / s_n] [theta]   [z / s_n]
        [   0      I / s_t] [  t  ] = [   0   ]

    (the reference errors are 10^3 times the noise of a window mean, so R
    itself has a condition number near 10^10).  Returns theta, its
    covariance (the theta block of the joint one) and chi^2."""
    s_n = np.sqrt(noise_var)
    top = np.hstack([design, jac]) / s_n[:, None]
    bottom = np.hstack([np.zeros((jac.shape[1], design.shape[1])), np.diag(1.0 / sigma_t)])
    stacked = np.vstack([top, bottom])
    rhs = np.concatenate([z / s_n, np.zeros(jac.shape[1])])
    column = np.linalg.norm(stacked, axis=0)
    q, r = np.linalg.qr(stacked / column)
    solution = np.linalg.solve(r, q.T @ rhs) / column
    r_inv = np.linalg.inv(r) / column[:, None]
    p = design.shape[1]
    covariance = (r_inv @ r_inv.T)[:p, :p]
    residual = stacked @ solution - rhs
    return solution[:p], covariance, float(residual @ residual)


@dataclass(frozen=True)
class TriadEstimate:
    """A triad's estimate, its covariance and the fit's residuals (SI)."""

    triad: str
    names: tuple[str, ...]
    theta: np.ndarray
    covariance: np.ndarray
    lsb: float
    model: str  # the drawing's installation model (for the derived angles)
    residuals: np.ndarray  # (windows used, 3) z - model
    chi2: float
    dof: int
    noise_sigma: np.ndarray  # (3,) per-sample output sigma, estimated
    windows_used: np.ndarray

    @property
    def sigma(self) -> np.ndarray:
        return np.sqrt(np.diag(self.covariance))

    def value(self, name: str) -> float:
        return float(self.theta[self.names.index(name)])

    def block(self, prefix: str, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Estimate and sigma of a named block, e.g. ("K", (3, 3)); zeros when not estimated."""
        idx = [i for i, n in enumerate(self.names) if n.split("[")[0] == prefix]
        if not idx:
            return np.zeros(shape), np.zeros(shape)
        return self.theta[idx].reshape(shape), self.sigma[idx].reshape(shape)

    @property
    def measurement_matrix(self) -> np.ndarray:
        return self.theta[:9].reshape(3, 3)

    @property
    def bias(self) -> np.ndarray:
        return self.theta[9:12]


def estimate_triad(plan: CalibrationPlan, triad: str, counts: np.ndarray, windows, read_rates: np.ndarray | None = None,
                   iterations: int = 2) -> TriadEstimate:
    """GLS estimate of one triad from its counts over the plan's windows; the
    rate windows' references use the rates read off the encoder (default:
    the commanded ones)."""
    asymmetry = plan.estimate_asymmetry
    g_sens = plan.estimate_g_sensitivity and triad == "gyro"
    names = parameter_names(triad, asymmetry, g_sens)
    config = drawing(plan, triad)
    used = used_windows(plan, triad)
    static = np.array([k for k, s in enumerate(labtable.segments(plan)) if s.kind == "static"], dtype=int)
    omega0, f0, d_omega, d_f = reference_jacobians(plan)
    if read_rates is not None:
        omega0, f0 = labtable.window_means(plan, None, read_rates)
    a = (omega0 if triad == "gyro" else f0)[used]
    d_a = (d_omega if triad == "gyro" else d_f)[used]
    f = f0[used]
    z_all, sample_var = window_statistics(counts, windows, config.lsb, plan.step_s, static)
    z = z_all[used]
    lengths = np.array([windows[k][1] for k in used], dtype=float)
    noise_var = (sample_var[None, :] / lengths[:, None]).reshape(-1)
    sigma_t = labtable.error_sigmas(plan)
    kept = sigma_t > 0
    k = measurement_matrix(config.alpha_rad, config.beta_rad, config.model)  # the drawing, to start from
    theta = np.zeros(len(names))
    covariance = np.zeros((len(names), len(names)))
    chi2 = 0.0
    for _ in range(iterations):
        design = _design(a, f, k, len(names), asymmetry, g_sens)
        jac = np.einsum("ij,wjt->wit", k, d_a).reshape(3 * a.shape[0], -1)[:, kept]
        theta, covariance, chi2 = _gls_with_nuisance(design, jac, sigma_t[kept], noise_var, z.reshape(-1))
        k = theta[:9].reshape(3, 3)
    residuals = z - sensor_model(theta, a, f, asymmetry, g_sens)
    return TriadEstimate(
        triad=triad, names=names, theta=theta, covariance=covariance, lsb=config.lsb, model=config.model,
        residuals=residuals, chi2=chi2, dof=int(z.size - len(names)),
        noise_sigma=np.sqrt(sample_var), windows_used=used,
    )


@dataclass(frozen=True)
class CalibrationResult:
    plan: CalibrationPlan
    gyro: TriadEstimate
    accel: TriadEstimate


def calibrate(record: labtable.LabRecord) -> CalibrationResult:
    """Both triads from one lab record."""
    plan = record.plan
    return CalibrationResult(
        plan,
        estimate_triad(plan, "gyro", record.gyro_counts, record.windows, record.read_rates_rad_s),
        estimate_triad(plan, "accel", record.accel_counts, record.windows, record.read_rates_rad_s),
    )


def truth_vector(truth: labtable.TriadTruth, names: tuple[str, ...]) -> np.ndarray:
    """The simulated truth in the estimator's parameterisation."""
    values = {}
    e = truth.measurement_matrix
    for i in range(3):
        values[f"bias[{i}]"] = truth.config.bias[i]
        values[f"asymmetry[{i}]"] = truth.asymmetry[i]
        for j in range(3):
            values[f"K[{i}][{j}]"] = e[i, j]
            values[f"g_sensitivity[{i}][{j}]"] = truth.g_sensitivity[i, j]
    return np.array([values[n] for n in names])


# ------------------------------------------------------- derived quantities


def axes_from_matrix(k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Physical model: row i of K = (1 + s_i) u_i, so the scale factor error
    s_i = |row| - 1 and alpha_i, beta_i of the unit vector u_i (Eq. 5's signs:
    axes 2 and 3 have their horizontal part negated)."""
    norms = np.linalg.norm(k, axis=1)
    u = k / norms[:, None]
    sign = np.array([1.0, -1.0, -1.0])
    alpha = np.arcsin(np.clip(u[:, 2], -1.0, 1.0))
    beta = np.arctan2(sign * u[:, 0], sign * u[:, 1])
    return alpha, beta, norms - 1.0


def derived_axes(estimate: TriadEstimate, reference_beta: np.ndarray | None = None):
    """alpha, beta and scale factor per axis with their sigmas (delta method),
    for the physical model; beta is unwrapped towards reference_beta."""
    k = estimate.measurement_matrix
    alpha, beta, scale = axes_from_matrix(k)
    if reference_beta is not None:
        beta = reference_beta + (beta - reference_beta + math.pi) % (2 * math.pi) - math.pi
    jac = np.zeros((9, 9))
    h = 1e-7
    for p in range(9):
        dk = np.zeros(9)
        dk[p] = h
        ap, bp, sp = axes_from_matrix(k + dk.reshape(3, 3))
        am, bm, sm = axes_from_matrix(k - dk.reshape(3, 3))
        db = (bp - bm + math.pi) % (2 * math.pi) - math.pi
        jac[:, p] = np.concatenate([ap - am, db, sp - sm]) / (2 * h)
    cov = jac @ estimate.covariance[:9, :9] @ jac.T
    sig = np.sqrt(np.diag(cov))
    return (alpha, sig[:3]), (beta, sig[3:6]), (scale, sig[6:])
