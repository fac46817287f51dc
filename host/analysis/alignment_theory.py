"""Theoretical limits of the self-alignment, from the sensor errors alone
(independent of the filter; derivations in docs/alignment.md).

Static base, table not turning (a gyrocompass): the east gyro bias and the
horizontal accelerometer biases are not observable; the equilibrium of the
error equations under zero-velocity measurements leaves

    heading  phi_U = tan L nabla_E / g - eps_E / (Omega cos L)
    tilts    phi_E = -nabla_N / g,   phi_N = nabla_E / g

with eps, nabla the residual biases seen in n (first order, including the
scale-factor and misalignment errors acting on the earth rate and gravity),
or, with a non-orthogonal triad whose biases are correlated in s, the part
of them the observed components do not reveal (static_limit).

Turning table: a bias across the rotation axis turns in n and is estimated;
what is left is noise, and the bias along the rotation axis a (a unit vector
tilted from the vertical by the vehicle's roll and pitch): it drifts the
heading (its vertical part b) and adds a constant east rate (its east part
a_E) that a gyrocompass cannot tell from a heading error.  Estimated together
with the heading over the fine time T, the heading at the end has

    sigma_gyro^2 = N_E^2 / (Omega_N^2 T) * 4 [1 + 3 kappa + 3 kappa^2 + 3 mu^2 N_E^2/N_N^2] / [1 + 12 mu^2 N_E^2/N_N^2]

with kappa = a_E / (Omega_N b T), mu = a_N / (Omega_N b T), Omega_N = Omega cos L
and N_E, N_N the gyro angle random walks seen in the east and north channels
(the installation's noise mapped into s, averaged over the table's turn).
For a vertical axis (kappa = mu = 0) the factor is 2 (the end point of a line
whose slope is unknown), the textbook N / (Omega cos L sqrt(T)) being the
limit with the axis bias known.  The accelerometers' velocity random walk
adds its own term (the heading enters the north velocity as a t^2 signal);
both are computed from the Fisher information of the linear models below
and added in quadrature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

from ..sim import earth
from ..sim.installation import measurement_matrix
from ..sim.rotations import dcm_b_n_from_euler, dcm_b_s
from ..sim.scenario import AlignmentConfig, Scenario, TriadConfig
from ..sim.turntable import SchemePlan


def _compensation_matrix(t: TriadConfig) -> np.ndarray:
    """M^-1: what the firmware applies to the sensor outputs (nominal installation)."""
    return np.linalg.inv(measurement_matrix(t.alpha_rad, t.beta_rad, t.model))


def _error_matrix(t: TriadConfig) -> np.ndarray:
    """(I + dK)(I + dC) M: what the sensors apply to the truth."""
    m = measurement_matrix(t.alpha_rad, t.beta_rad, t.model)
    return np.diag(1.0 + np.asarray(t.scale_factor)) @ (np.eye(3) + np.asarray(t.misalignment_rad)) @ m


def imu_attitude(s: Scenario) -> np.ndarray:
    """C_s_n at the start (the table at its initial angle)."""
    i = s.initial
    c_b_n = dcm_b_n_from_euler(i.roll_rad, i.pitch_rad, i.yaw_rad)
    theta0 = SchemePlan(s.turntable, s.step_s).initial_angle_rad
    return c_b_n @ dcm_b_s(theta0).T


def residual_biases_s(s: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The constant residual biases in s the firmware does not know
    (M^-1 b; zero when the calibration is perfect)."""
    if s.navigation.calibration == "perfect":
        return np.zeros(3), np.zeros(3)
    return (_compensation_matrix(s.gyro) @ np.asarray(s.gyro.bias),
            _compensation_matrix(s.accel) @ np.asarray(s.accel.bias))


def _at_rest_errors_n(s: Scenario, c_s_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residual rate and specific-force errors in n of the IMU at rest in
    attitude c_s_n: biases plus scale factor and misalignment acting on the
    earth rate and gravity (first order)."""
    lat, h = s.initial.latitude_rad, s.initial.height_m
    omega_s = c_s_n.T @ earth.earth_rate_n(lat)
    f_s = c_s_n.T @ np.array([0.0, 0.0, earth.normal_gravity(lat, h)])
    eps_s, nabla_s = residual_biases_s(s)
    if s.navigation.calibration != "perfect":
        for triad, x, out in ((s.gyro, omega_s, eps_s), (s.accel, f_s, nabla_s)):
            e, m_inv = _error_matrix(triad), _compensation_matrix(triad)
            out += m_inv @ (e @ x) - x
    return c_s_n @ eps_s, c_s_n @ nabla_s


@dataclass(frozen=True)
class StaticLimit:
    """Bias-limited attitude errors of a static alignment (rad, ENU phi angles)."""

    heading_rad: float
    tilt_east_rad: float  # phi_E
    tilt_north_rad: float  # phi_N
    classic_heading_rad: float  # tan L nabla_E / g - eps_E / (Omega cos L): the east biases unknown
    gyro_bias_east_rad_s: float
    accel_bias_east_m_s2: float
    accel_bias_north_m_s2: float


def _bias_prior_n(s: Scenario, c_s_n: np.ndarray, triad: TriadConfig, sigma) -> np.ndarray:
    """Prior covariance in n of a triad's residual bias: independent biases of
    the given sigmas on the sensor axes (default: the data sheet's |b_i|),
    mapped into s by M^-1 (so correlated there for a non-orthogonal triad)."""
    sig = np.abs(np.asarray(triad.bias, dtype=float)) if sigma is None else np.asarray(sigma, dtype=float)
    w = c_s_n @ _compensation_matrix(triad)
    return w @ np.diag(sig**2) @ w.T


def static_limit(s: Scenario, gyro_bias_sigma=None, accel_bias_sigma=None) -> StaticLimit:
    """The attitude error left when a static alignment has converged.

    At rest the zero-velocity measurements fix six combinations of the nine
    constant unknowns z = (phi, eps_n, nabla_n) (the equilibrium of the error
    equations: g phi_E + nabla_N, -g phi_N + nabla_E,
    Omega_U phi_N - Omega_N phi_U - eps_E, -Omega_U phi_E - eps_N,
    Omega_N phi_E - eps_U, and nabla_U from the vertical channel).  The other
    three are known only through the prior, so the error is
    (I - K H) z_true with the Gaussian gain K = P0 H^T (H P0 H^T)^-1 of the
    sensors' bias statistics.  With independent, equal priors in n (an
    orthogonal triad) it is the textbook
        phi_U = tan L nabla_E / g - eps_E / (Omega cos L),  phi_E = -nabla_N / g,  phi_N = nabla_E / g
    (`classic_heading_rad`); a non-orthogonal triad correlates the biases in
    s (M^-1), so part of the east bias follows from the observed
    components and the heading error differs (docs/alignment.md)."""
    lat = s.initial.latitude_rad
    g = float(earth.normal_gravity(lat, s.initial.height_m))
    c_s_n = imu_attitude(s)
    eps_n, nabla_n = _at_rest_errors_n(s, c_s_n)
    omega_n = earth.OMEGA_IE * math.cos(lat)
    omega_u = earth.OMEGA_IE * math.sin(lat)
    a = s.alignment or AlignmentConfig()
    h = np.zeros((6, 9))
    h[0, 0], h[0, 7] = g, 1.0
    h[1, 1], h[1, 6] = -g, 1.0
    h[2, 1], h[2, 2], h[2, 3] = omega_u, -omega_n, -1.0
    h[3, 0], h[3, 4] = -omega_u, -1.0
    h[4, 0], h[4, 5] = omega_n, -1.0
    h[5, 8] = 1.0
    p0 = np.zeros((9, 9))
    p0[:3, :3] = np.diag([a.initial_tilt_sigma_rad**2, a.initial_tilt_sigma_rad**2, a.initial_heading_sigma_rad**2])
    p0[3:6, 3:6] = _bias_prior_n(s, c_s_n, s.gyro, gyro_bias_sigma)
    p0[6:9, 6:9] = _bias_prior_n(s, c_s_n, s.accel, accel_bias_sigma)
    z = np.concatenate([np.zeros(3), eps_n, nabla_n])
    gain = p0 @ h.T @ np.linalg.pinv(h @ p0 @ h.T)
    error = z - gain @ (h @ z)
    return StaticLimit(
        heading_rad=float(error[2]),
        tilt_east_rad=float(error[0]),
        tilt_north_rad=float(error[1]),
        classic_heading_rad=math.tan(lat) * nabla_n[0] / g - eps_n[0] / omega_n,
        gyro_bias_east_rad_s=float(eps_n[0]),
        accel_bias_east_m_s2=float(nabla_n[0]),
        accel_bias_north_m_s2=float(nabla_n[1]),
    )


def _turning_information_n(s: Scenario, triad: TriadConfig, white: tuple, walk: tuple, observed: int = 3) -> np.ndarray:
    """Mean inverse noise density (observed x observed, n: east, north[, up])
    of a triad on the turning table, for the channels that are observed.

    The per-axis random walks are mapped into s by M^-1 (a non-orthogonal
    triad's s-frame noise is correlated between the axes and anisotropic);
    the table turns that covariance in n, and an estimator weights each
    instant by its inverse, so the information is the average of
    (C S C^T)^-1 over the table angle (the signals change slowly against
    the turn)."""
    root_t = math.sqrt(s.step_s)
    n2 = np.array([math.hypot(w * root_t, r) ** 2 for w, r in zip(white, walk)])
    m_inv = _compensation_matrix(triad)
    s_s = m_inv @ np.diag(n2) @ m_inv.T
    i = s.initial
    c_b_n = dcm_b_n_from_euler(i.roll_rad, i.pitch_rad, i.yaw_rad)
    theta = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    c = c_b_n @ np.swapaxes(dcm_b_s(theta), -1, -2)
    s_n = (c @ s_s @ np.swapaxes(c, -1, -2))[:, :observed, :observed]
    return np.mean(np.linalg.inv(s_n), axis=0)


def _information(channels: list[list], weights: np.ndarray, t_end: float) -> np.ndarray:
    """Fisher information int_0^T H^T W H dt for channels (rows of H, each a
    list of polynomial coefficient arrays in t, one per parameter) with the
    constant weight matrix W."""
    n_par = len(channels[0])
    info = np.zeros((n_par, n_par))
    for c, row_c in enumerate(channels):
        for d, row_d in enumerate(channels):
            if weights[c, d] == 0.0:
                continue
            for a in range(n_par):
                for b in range(n_par):
                    prod = P.polymul(row_c[a], row_d[b])
                    info[a, b] += weights[c, d] * P.polyval(t_end, P.polyint(prod))
    return info


@dataclass(frozen=True)
class RotatingLimit:
    """Noise-limited heading of a rotating alignment after fine_time_s (rad)."""

    fine_time_s: float
    textbook_rad: float  # N_E / (Omega cos L sqrt T): the axis bias known, no accelerometer noise
    gyro_rad: float  # gyro noise, the axis bias estimated with the heading
    accel_rad: float  # accelerometer noise
    total_rad: float  # the two in quadrature
    axis_n: tuple[float, float, float]  # the rotation axis in n (a_E, a_N, b)
    axis_bias_rad_s: float  # the residual bias along the axis
    axis_bias_heading_rad: float  # a_E eps_axis / (Omega cos L): the heading error if it were not estimated

    @property
    def axis_factor(self) -> float:
        return self.gyro_rad / self.textbook_rad


def rotating_limit(s: Scenario, fine_time_s: float) -> RotatingLimit:
    """The heading limit of a turning-table alignment over fine_time_s (see the module comment)."""
    lat = s.initial.latitude_rad
    g = float(earth.normal_gravity(lat, s.initial.height_m))
    omega_n = earth.OMEGA_IE * math.cos(lat)
    i = s.initial
    axis = dcm_b_n_from_euler(i.roll_rad, i.pitch_rad, i.yaw_rad)[:, 2]
    a_e, a_n, b = (float(x) for x in axis)
    t_end = float(fine_time_s)
    # (the gyros' vertical noise drives the heading, which is not observed directly)
    wg = _turning_information_n(s, s.gyro, s.gyro.noise, s.gyro.random_walk, observed=2)
    wa = _turning_information_n(s, s.accel, s.accel.noise, s.accel.random_walk)
    zero = np.array([0.0])
    one = np.array([1.0])

    # Gyro channels: the tilt rates, observed perfectly (the velocity is
    # measured); unknowns (alpha = heading at T, e = axis bias):
    #   east:  phi_E' = -Omega_N alpha - (Omega_N b (T - t) + a_E) e - w_E
    #   north: phi_N' = -a_N e - w_N                   (the Omega_U phi_E term is known)
    gyro_channels = [[np.array([-omega_n]), np.array([-(omega_n * b * t_end + a_e), omega_n * b])],
                     [zero, np.array([-a_n])]]
    info = _information(gyro_channels, wg, t_end)
    gyro = math.sqrt(np.linalg.inv(info)[0, 0])

    # Accelerometer channels: the velocity rates over g, white noise; unknowns
    # (c_E, c_N, c_U, alpha, e), the c's the constant tilts and biases:
    #   east:  -phi_N + nabla_E/g = c_E + a_N e t
    #   north:  phi_E + nabla_N/g = c_N - Omega_N alpha t - ((Omega_N b T + a_E) t - Omega_N b t^2/2) e
    #   up:     nabla_U/g          = c_U        (the vertical channel, measured too)
    accel_channels = [[one, zero, zero, zero, np.array([0.0, a_n])],
                      [zero, one, zero, np.array([0.0, -omega_n]),
                       np.array([0.0, -(omega_n * b * t_end + a_e), 0.5 * omega_n * b])],
                      [zero, zero, one, zero, zero]]
    info_a = _information(accel_channels, wa * g * g, t_end)
    accel = math.sqrt(np.linalg.inv(info_a)[3, 3])

    eps_s, _ = residual_biases_s(s)
    textbook = 1.0 / (omega_n * math.sqrt(t_end * wg[0, 0]))
    return RotatingLimit(
        fine_time_s=t_end,
        textbook_rad=textbook,
        gyro_rad=gyro,
        accel_rad=accel,
        total_rad=math.hypot(gyro, accel),
        axis_n=(a_e, a_n, b),
        axis_bias_rad_s=float(eps_s[2]),
        axis_bias_heading_rad=a_e * float(eps_s[2]) / omega_n,
    )



@dataclass(frozen=True)
class AlignmentBound:
    """What the optimal estimator of the linear error model achieves after
    fine_time_s: its noise sigmas, and the error the constant sensor errors
    leave (noise-free, deterministic), rad."""

    fine_time_s: float
    heading_sigma_rad: float
    tilt_sigma_rad: tuple[float, float]  # (phi_E, phi_N)
    heading_error_rad: float
    tilt_error_rad: tuple[float, float]


def _constant_errors(s: Scenario, c_b_n: np.ndarray, theta: np.ndarray, rate: float):
    """The truth's residual sensor errors, split into the part constant in s
    (biases; the scale factor on the table's own rate) and the part constant
    in n (scale factor and misalignment on the earth rate and gravity, averaged
    over the table angle), for a base at rest."""
    lat, h = s.initial.latitude_rad, s.initial.height_m
    eps_s, nabla_s = residual_biases_s(s)
    u_g = np.zeros(3)
    u_a = np.zeros(3)
    if s.navigation.calibration != "perfect":
        d_g = _compensation_matrix(s.gyro) @ _error_matrix(s.gyro) - np.eye(3)
        d_a = _compensation_matrix(s.accel) @ _error_matrix(s.accel) - np.eye(3)
        eps_s = eps_s + d_g @ np.array([0.0, 0.0, rate])
        c = c_b_n @ np.swapaxes(dcm_b_s(theta), -1, -2)
        ct = np.swapaxes(c, -1, -2)
        u_g = np.mean(c @ d_g @ ct, axis=0) @ earth.earth_rate_n(lat)
        u_a = np.mean(c @ d_a @ ct, axis=0) @ np.array([0.0, 0.0, earth.normal_gravity(lat, h)])
    return eps_s, nabla_s, u_g, u_a


def alignment_bound(s: Scenario, fine_time_s: float, step_s: float = 1.0, measurement_period_s: float = 1.0,
                    velocity_sigma_mps: float = 1e-9) -> AlignmentBound:
    """The limit of an alignment from the sensor errors alone, by its own
    route: the continuous linear error model of a base at rest on the earth
    (states phi and dv in n, eps and nabla in s; the table's rotation in C_s_n(t);
    the triads' noise mapped into s by M^-1, anisotropic and correlated for a
    non-orthogonal triad), discretised by Van Loan's method with scipy's expm
    at the attitude of each sub-step's middle, and the optimal (Kalman)
    estimator of it on zero-velocity measurements of a still base.  Sharing
    nothing with the firmware's filter, it gives
      - the noise sigmas (the covariance), and
      - the error the constant sensor errors leave, noise-free: the biases
        (with the data-sheet prior |b_i| per sensor axis and the attitude
        prior of the [alignment] plan) and, as inputs the model does not
        have, the scale-factor and misalignment errors on the earth rate and
        gravity (docs/alignment.md).
    For an isotropic triad the sigma agrees with the closed forms of
    rotating_limit(); for an anisotropic one the quadrature sum of the two
    closed forms is optimistic (the gyros' quiet direction cannot be
    exploited through noisy accelerometers), and this is the limit."""
    from scipy.linalg import expm

    lat = s.initial.latitude_rad
    g = float(earth.normal_gravity(lat, s.initial.height_m))
    omega_ie = earth.earth_rate_n(lat)
    i = s.initial
    a = s.alignment or AlignmentConfig()
    c_b_n = dcm_b_n_from_euler(i.roll_rad, i.pitch_rad, i.yaw_rad)
    theta0 = SchemePlan(s.turntable, s.step_s).initial_angle_rad
    rate = s.turntable.rate_rad_s if s.turntable.scheme == "continuous" else 0.0
    turn = np.linspace(0.0, 2 * math.pi, 72, endpoint=False) if rate else np.array([theta0])
    eps_s, nabla_s, u_g, u_a = _constant_errors(s, c_b_n, turn, rate)

    def density(triad: TriadConfig) -> np.ndarray:
        root_t = math.sqrt(s.step_s)
        n2 = np.array([math.hypot(w * root_t, r) ** 2 for w, r in zip(triad.noise, triad.random_walk)])
        m_inv = _compensation_matrix(triad)
        return m_inv @ np.diag(n2) @ m_inv.T

    def prior(triad: TriadConfig) -> np.ndarray:
        m_inv = _compensation_matrix(triad)
        return m_inv @ np.diag(np.maximum(np.abs(np.asarray(triad.bias)), 1e-12) ** 2) @ m_inv.T

    def skew(v) -> np.ndarray:
        return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])

    s_g, s_a = density(s.gyro), density(s.accel)
    n = 12  # [phi, dv, eps_s, nabla_s]; with the constant n-frame inputs [u_g, u_a] appended (18)
    p = np.zeros((n, n))
    p[0:3, 0:3] = np.diag([a.initial_tilt_sigma_rad**2, a.initial_tilt_sigma_rad**2, a.initial_heading_sigma_rad**2])
    p[6:9, 6:9] = prior(s.gyro)
    p[9:12, 9:12] = prior(s.accel)
    error = np.concatenate([np.zeros(6), eps_s, nabla_s])
    inputs = np.concatenate([u_g, u_a])
    r = velocity_sigma_mps**2
    per_measurement = int(round(measurement_period_s / step_s))
    for k in range(int(round(fine_time_s / step_s))):
        c = c_b_n @ dcm_b_s(theta0 + rate * (k + 0.5) * step_s).T
        f = np.zeros((n + 6, n + 6))
        f[0:3, 0:3] = -skew(omega_ie)
        f[0:3, 6:9] = -c
        f[3:6, 0:3] = skew([0.0, 0.0, g])
        f[3:6, 3:6] = -2.0 * skew(omega_ie)
        f[3:6, 9:12] = c
        f[0:3, 12:15] = -np.eye(3)  # an unmodelled rate error, constant in n
        f[3:6, 15:18] = np.eye(3)  # an unmodelled specific-force error
        q = np.zeros((n, n))
        q[0:3, 0:3] = c @ s_g @ c.T
        q[3:6, 3:6] = c @ s_a @ c.T
        m = np.zeros((2 * n, 2 * n))
        m[:n, :n] = -f[:n, :n]
        m[:n, n:] = q
        m[n:, n:] = f[:n, :n].T
        e = expm(m * step_s)
        phi = e[n:, n:].T
        p = phi @ p @ phi.T + phi @ e[:n, n:]
        error = (expm(f * step_s) @ np.concatenate([error, inputs]))[:n]
        if (k + 1) % per_measurement == 0:
            for j in range(3, 6):  # zero velocity, scalar Joseph updates
                gain = p[:, j] / (p[j, j] + r)
                a_j = np.eye(n)
                a_j[:, j] -= gain
                p = a_j @ p @ a_j.T + r * np.outer(gain, gain)
                error = error - gain * error[j]  # the estimate follows the noise-free measurement
        p = 0.5 * (p + p.T)
    return AlignmentBound(
        fine_time_s=float(fine_time_s),
        heading_sigma_rad=math.sqrt(p[2, 2]),
        tilt_sigma_rad=(math.sqrt(p[0, 0]), math.sqrt(p[1, 1])),
        heading_error_rad=float(error[2]),
        tilt_error_rad=(float(error[0]), float(error[1])),
    )
