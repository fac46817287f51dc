"""Linear error-state (psi-angle) model of the rotating SINS: the paper's Eq. 9
as it applies to an s-frame mechanisation, propagated in numpy.

State, n = ENU, vertical channel held (as in the runs):
    x = [psi_E, psi_N, psi_U, dv_E, dv_N, dr_E, dr_N]
    psi' = -omega_in x psi - C_s_n d_omega_s              (attitude, psi-angle)
    dv'  = -psi x f_n + C_s_n d_f_s - (2 omega_ie + omega_en) x dv - omega_s^2 dr
    dr'  = dv - omega_en x dr
with C_est = (I - [psi x]) C_true.  The paper's Eq. 9 carries platform-angle
terms C_b_n [phi x] C_s_b because it mechanises in b with the encoder angle;
mechanising in s removes them, and the encoder error enters once, through the
initial IMU attitude C_s_n(0) = C_b_n C_s_b(theta_measured): psi(0) = -d_theta C_s_n z.

Sensor errors in s, for a triad with measurement matrix M and error matrix
E = (I + dK)(I + dC) M (the simulator's model), after the firmware's M^-1:
    d_omega_s = M^-1 (E - M) omega_is_s + M^-1 eps,   d_f_s = M^-1 (E - M) f_s + M^-1 nabla
White noise enters through the covariance P' = F P + P F^T + G Q G^T.

Discretised at `step_s` (default 1 s) with Phi = expm(F h) and the input
averaged over each step by 5-point Gauss-Legendre (the table turns 6 deg in a
second, so the average of C_s_n over the step is exact to ~1e-12).  Because
the model is linear, every error source is propagated as its own column and
the contributions add up to the total.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..sim import earth
from ..sim.installation import measurement_matrix
from ..sim.rotations import dcm_b_n_from_euler, dcm_b_s, skew
from ..sim.scenario import Scenario, TriadConfig
from ..sim.turntable import SchemePlan, TurntableState, propagate

N_STATE = 7
PSI = slice(0, 3)
DV = slice(3, 5)
DR = slice(5, 7)

_GL5_X = 0.5 + 0.5 * np.array([-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640])
_GL5_W = 0.5 * np.array([0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                         0.2369268850561891])


@dataclass
class ErrorModelResult:
    time_s: np.ndarray  # (n,)
    sources: list[str]
    states: np.ndarray  # (n, 7, n_sources): deterministic contribution of each source
    sigma: np.ndarray  # (n, 7) standard deviation from the white noise
    noise_sources: list[str]

    @property
    def total(self) -> np.ndarray:
        return self.states.sum(axis=2)

    def position_error_enu_m(self, source: int | None = None) -> np.ndarray:
        x = self.total if source is None else self.states[:, :, source]
        return x[:, DR]

    def velocity_error_enu_mps(self, source: int | None = None) -> np.ndarray:
        x = self.total if source is None else self.states[:, :, source]
        return x[:, DV]


def _triad_error_terms(triad: TriadConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M^-1 (E - M), M^-1 bias, M^-1) of a triad."""
    m = measurement_matrix(triad.alpha_rad, triad.beta_rad, triad.model)
    e = np.diag(1.0 + np.asarray(triad.scale_factor)) @ (np.eye(3) + np.asarray(triad.misalignment_rad)) @ m
    m_inv = np.linalg.inv(m)
    return m_inv @ (e - m), m_inv @ np.asarray(triad.bias), m_inv


def _matrix_error_only(triad: TriadConfig, kind: str) -> np.ndarray:
    """M^-1 (E - M) of the triad with only its scale factors (kind *_sf) or
    only its misalignments (kind *_mis)."""
    zero3 = (0.0,) * 3
    only = TriadConfig(alpha_rad=triad.alpha_rad, beta_rad=triad.beta_rad, model=triad.model,
                       scale_factor=triad.scale_factor if kind.endswith("_sf") else zero3,
                       misalignment_rad=triad.misalignment_rad if kind.endswith("_mis") else (zero3,) * 3)
    return _triad_error_terms(only)[0]


def _sources(s: Scenario) -> list[tuple[str, str, int | None]]:
    """The deterministic error sources present in a scenario: (name, kind,
    sensor axis for the biases, else None)."""
    out: list[tuple[str, str, int | None]] = []
    for i in range(3):
        if s.gyro.bias[i] != 0.0:
            out.append((f"gyro {i + 1} drift", "gyro_bias", i))
    for i in range(3):
        if s.accel.bias[i] != 0.0:
            out.append((f"accel {i + 1} bias", "accel_bias", i))
    if any(s.gyro.scale_factor):
        out.append(("gyro scale factor", "gyro_sf", None))
    if any(s.accel.scale_factor):
        out.append(("accel scale factor", "accel_sf", None))
    if np.any(np.asarray(s.gyro.misalignment_rad)):
        out.append(("gyro misalignment", "gyro_mis", None))
    if np.any(np.asarray(s.accel.misalignment_rad)):
        out.append(("accel misalignment", "accel_mis", None))
    if s.turntable.encoder_bias_rad != 0.0:
        out.append(("encoder error", "encoder", None))
    return out


def system_matrix(lat: float, g: float, radius: float) -> np.ndarray:
    """F of the stationary psi-angle model (omega_en = 0, vertical held)."""
    omega_ie = earth.earth_rate_n(lat)
    f_n = np.array([0.0, 0.0, g])
    f = np.zeros((N_STATE, N_STATE))
    f[PSI, PSI] = -skew(omega_ie)
    f[DV, PSI] = skew(f_n)[:2, :]  # -psi x f = f x psi = [f x] psi
    f[DV, DV] = -2.0 * skew(omega_ie)[:2, :2]
    f[DV, DR] = -(g / radius) * np.eye(2)
    f[DR, DV] = np.eye(2)
    return f


def propagate_error_model(scenario: Scenario, step_s: float = 1.0) -> ErrorModelResult:
    """Deterministic contributions of every error source and the noise sigma,
    for a stationary scenario (the paper's case)."""
    s = scenario
    if s.trajectory.kind != "stationary":
        raise ValueError("the error-equation model is implemented for the stationary case")
    lat, h = s.initial.latitude_rad, s.initial.height_m
    g = float(earth.normal_gravity(lat, h))
    radius = float(np.sqrt((earth.radius_meridian(lat) + h) * (earth.radius_prime_vertical(lat) + h)))
    f_sys = system_matrix(lat, g, radius)
    phi = expm(f_sys * step_s)
    # Van Loan-free noise input: Q_k ~ int Phi(t) G Q G^T Phi(t)^T dt by 5-point GL
    c_b_n = dcm_b_n_from_euler(s.initial.roll_rad, s.initial.pitch_rad, s.initial.yaw_rad)
    omega_ie_n = earth.earth_rate_n(lat)
    f_n = np.array([0.0, 0.0, g])

    gyro_sf, gyro_bias, gyro_minv = _triad_error_terms(s.gyro)
    accel_sf, accel_bias, accel_minv = _triad_error_terms(s.accel)
    sources = _sources(s)

    # turntable angle at the sub-step nodes, from the same discrete plan as the simulator
    n_steps = int(round(s.duration_s / step_s))
    imu_step = s.step_s
    per = int(round(step_s / imu_step))
    plan = SchemePlan(s.turntable, imu_step)
    tt = TurntableState(plan.initial_angle_rad, 0.0)
    accel_all = plan.accelerations(1, n_steps * per)
    theta_end, omega_end = propagate(tt, accel_all, imu_step)
    theta_start = np.concatenate([[plan.initial_angle_rad], theta_end[:-1]])
    omega_start = np.concatenate([[0.0], omega_end[:-1]])

    def table_at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.clip((t / imu_step).astype(np.int64), 0, theta_start.size - 1)
        tau = t - k * imu_step
        theta = theta_start[k] + omega_start[k] * tau + 0.5 * accel_all[k] * tau * tau
        rate = omega_start[k] + accel_all[k] * tau
        return theta, rate

    n_src = len(sources)
    states = np.zeros((n_steps + 1, N_STATE, n_src))
    x = np.zeros((N_STATE, n_src))
    for j, (_, kind, _) in enumerate(sources):
        if kind == "encoder":
            theta0 = plan.initial_angle_rad
            c_s_n0 = c_b_n @ dcm_b_s(theta0).T
            x[PSI, j] = -s.turntable.encoder_bias_rad * c_s_n0[:, 2]
    states[0] = x
    noise_names = []
    q_gyro = (np.asarray(s.gyro.noise) ** 2 * imu_step + np.asarray(s.gyro.random_walk) ** 2)  # PSD per sensor axis
    q_accel = (np.asarray(s.accel.noise) ** 2 * imu_step + np.asarray(s.accel.random_walk) ** 2)
    if np.any(q_gyro > 0):
        noise_names.append("gyro noise")
    if np.any(q_accel > 0):
        noise_names.append("accel noise")
    cov = np.zeros((N_STATE, N_STATE))
    sigma = np.zeros((n_steps + 1, N_STATE))

    # Process in blocks of steps to keep the per-step Python work small.
    block = 3600
    for b0 in range(0, n_steps, block):
        nb = min(block, n_steps - b0)
        t_nodes = (b0 + np.arange(nb)[:, None] + _GL5_X[None, :]) * step_s  # (nb, 5)
        theta, rate = table_at(t_nodes.ravel())
        c_s_n = c_b_n[None] @ np.swapaxes(dcm_b_s(theta), -1, -2)  # (nb*5, 3, 3)
        omega_is_s = np.einsum("nji,j->ni", c_s_n, omega_ie_n)  # C_n_s omega_ie_n (at rest)
        omega_is_s[:, 2] += rate
        f_s = np.einsum("nji,j->ni", c_s_n, f_n)
        w = np.tile(_GL5_W, nb)[:, None]
        inputs = np.zeros((nb * 5, N_STATE, n_src))
        for j, (_, kind, axis) in enumerate(sources):
            if kind == "gyro_bias":
                assert axis is not None  # (_sources gives every bias its axis)
                d_s = np.broadcast_to(gyro_minv[:, axis] * s.gyro.bias[axis], (nb * 5, 3))
                inputs[:, PSI, j] = -np.einsum("nij,nj->ni", c_s_n, d_s)
            elif kind == "accel_bias":
                assert axis is not None
                d_s = np.broadcast_to(accel_minv[:, axis] * s.accel.bias[axis], (nb * 5, 3))
                inputs[:, DV, j] = np.einsum("nij,nj->ni", c_s_n, d_s)[:, :2]
            elif kind in ("gyro_sf", "gyro_mis"):
                d_s = omega_is_s @ _matrix_error_only(s.gyro, kind).T
                inputs[:, PSI, j] = -np.einsum("nij,nj->ni", c_s_n, d_s)
            elif kind in ("accel_sf", "accel_mis"):
                d_s = f_s @ _matrix_error_only(s.accel, kind).T
                inputs[:, DV, j] = np.einsum("nij,nj->ni", c_s_n, d_s)[:, :2]
        # step average of the input, times the step: the forcing of each step
        forcing = (inputs * w[:, :, None]).reshape(nb, 5, N_STATE, n_src).sum(axis=1) * step_s
        # noise PSD in n for this block (average of C Q C^T over the nodes)
        q_n = np.zeros((nb, N_STATE, N_STATE))
        if noise_names:
            g_cov = gyro_minv @ np.diag(q_gyro) @ gyro_minv.T
            a_cov = accel_minv @ np.diag(q_accel) @ accel_minv.T
            cg = np.einsum("nij,jk,nlk->nil", c_s_n, g_cov, c_s_n)
            ca = np.einsum("nij,jk,nlk->nil", c_s_n, a_cov, c_s_n)
            qn = np.zeros((nb * 5, N_STATE, N_STATE))
            qn[:, PSI, PSI] = cg
            qn[:, DV, DV] = ca[:, :2, :2]
            q_n = (qn * w[:, :, None]).reshape(nb, 5, N_STATE, N_STATE).sum(axis=1) * step_s
        for i in range(nb):
            # x_{k+1} = Phi x_k + (forcing applied mid-step): Phi^(1/2) u h, to O(F^2 h^2)
            x = phi @ x + forcing[i] + 0.5 * step_s * (f_sys @ forcing[i])
            states[b0 + i + 1] = x
            if noise_names:
                cov = phi @ cov @ phi.T + q_n[i]
                sigma[b0 + i + 1] = np.sqrt(np.maximum(np.diag(cov), 0.0))
    time_s = np.arange(n_steps + 1) * step_s
    return ErrorModelResult(time_s, [name for name, _, _ in sources], states, sigma, noise_names)
