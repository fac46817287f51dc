"""The IMU on its turntable: ideal increments from the truth, then the sensor
error model of Eq. 1 on each non-orthogonal axis, then integer counts.

Ideal increments.  Over step k, (t_{k-1}, t_k], the gyros see
    omega_is_s(t) = C_b_s(theta(t)) omega_ib_b(t) + theta_dot(t) z
and the accelerometers
    f_s(t) = C_b_s(theta(t)) C_n_b(t) f_n(t),  f_n = dv/dt + (2 omega_ie + omega_en) x v - g.
The increments are their integrals: the turntable's own part exactly
(theta_k - theta_{k-1}), the rest by 3-point Gauss-Legendre quadrature,
exact for polynomials of degree 5 in t: at 100 Hz with the turntable at
6 deg/s the truncation is ~ (omega T)^6 / 2e6 relative, far below any sensor
error modelled (tests compare with an independent high-rate integration).

Errors, per sensor axis i (Eq. 1 with the installation of Eq. 5):
    y = (I + dK)(I + dC) M x  +  (bias + b_GM(t)) T  +  n,   counts = y / lsb
with M the measurement matrix (installation.py), n white (rate noise sigma
at the sample rate, times T, and/or a random walk sqrt(T)), b_GM a first-order
Gauss-Markov bias instability updated at 1 Hz and interpolated linearly
(valid for correlation times >= 10 s, which scenario validation enforces).
Counts are integers: the fraction left over is carried into the next sample,
as real IMUs do, so the sum of counts x lsb stays within one lsb of the sum
of the true increments.

Every operation is element-wise in the sample (no pairwise sums over the
sample axis) and every random stream is drawn in sample order, so a run
split into chunks of any size gives bit-identical counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import earth
from .installation import measurement_matrix
from .scenario import Scenario, TriadConfig
from .trajectory import Trajectory, TruthState

# Gauss-Legendre nodes and weights on [0, 1]
_GL_X = (0.5 - math.sqrt(15.0) / 10.0, 0.5, 0.5 + math.sqrt(15.0) / 10.0)
_GL_W = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)

INT32_MAX = 2**31 - 1
GM_UPDATE_S = 1.0


def _mt_vec(c: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C^T v for stacks of 3x3 C and 3-vectors v, component by component."""
    return np.stack(
        [
            c[..., 0, 0] * v[..., 0] + c[..., 1, 0] * v[..., 1] + c[..., 2, 0] * v[..., 2],
            c[..., 0, 1] * v[..., 0] + c[..., 1, 1] * v[..., 1] + c[..., 2, 1] * v[..., 2],
            c[..., 0, 2] * v[..., 0] + c[..., 1, 2] * v[..., 1] + c[..., 2, 2] * v[..., 2],
        ],
        axis=-1,
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def body_rate_and_specific_force(state: TruthState) -> tuple[np.ndarray, np.ndarray]:
    """omega_ib_b and f_b (RFU) from the truth: the kinematics of a vehicle
    navigating in ENU on the rotating WGS-84 earth."""
    omega_ie = earth.earth_rate_n(state.latitude_rad)
    omega_en = earth.transport_rate_n(state.latitude_rad, state.height_m, state.velocity_enu)
    gravity = np.zeros(np.shape(state.latitude_rad) + (3,))
    gravity[..., 2] = -earth.normal_gravity(state.latitude_rad, state.height_m)
    f_n = state.acceleration_enu + _cross(2.0 * omega_ie + omega_en, state.velocity_enu) - gravity
    omega_ib_b = _mt_vec(state.c_b_n, omega_ie + omega_en) + state.omega_nb_b
    f_b = _mt_vec(state.c_b_n, f_n)
    return omega_ib_b, f_b


def _cos_sin_small(delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of angles known to be small (|delta| < 0.02 rad) by their
    series (truncation < 1e-20), else by the library functions."""
    if delta.size and float(np.max(np.abs(delta))) < 0.02:
        d2 = delta * delta
        c = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
        s = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)))
        return c, s
    return np.cos(delta), np.sin(delta)


def ideal_increments(
    trajectory: Trajectory,
    t_start: np.ndarray,
    step_s: float,
    theta_prev: np.ndarray,
    omega_prev: np.ndarray,
    accel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Perfect gyro and accelerometer increments in s, component-major (3, n)
    each, for steps starting at t_start with the turntable going from
    (theta_prev, omega_prev) at constant acceleration `accel` over each step.

    At a node tau of the step, C_b_s turns by theta = theta_prev + delta with
    delta = omega_prev tau + accel tau^2 / 2 small, so cos and sin of theta
    come from those of theta_prev by the angle-sum rule (two library calls per
    step instead of six)."""
    steady = bool(np.all(accel == 0.0)) and bool(np.all(omega_prev == omega_prev[0]))
    # (a == 0 makes the acceleration term exactly 0.0: the same bits either way)
    table_turn = omega_prev * step_s if steady else omega_prev * step_s + 0.5 * accel * step_s * step_s
    c0 = np.cos(theta_prev)
    s0 = np.sin(theta_prev)
    if trajectory.stationary:
        # At rest the body-frame rate and force are constant, and the
        # increments need only the step averages of cos and sin of theta.
        # With delta(x) = lam x, x in [0, 1] (a turntable at constant rate over
        # the step), those are exact: sin(lam)/lam and (1 - cos lam)/lam,
        # taken by their series (|lam| <= 0.02 keeps the truncation < 1e-20);
        # steps where the table accelerates, or turns faster, use the 3-point
        # Gauss-Legendre rule instead.  The choice is per sample, so it does not
        # depend on how a run is cut into chunks.
        omega_b, f_b = body_rate_and_specific_force(trajectory.state(np.zeros(1)))
        omega_b = omega_b[0]
        f_b = f_b[0]
        # A steady table (the usual case) has one lam for the whole chunk: the
        # series is then evaluated once, with the same IEEE operations.
        lam = float(omega_prev[0]) * step_s if steady else omega_prev * step_s
        l2 = lam * lam
        mean_cos_delta = 1.0 - l2 / 6.0 * (1.0 - l2 / 20.0 * (1.0 - l2 / 42.0))
        mean_sin_delta = lam * (0.5 - l2 / 24.0 * (1.0 - l2 / 30.0 * (1.0 - l2 / 56.0)))
        general = (accel != 0.0) | (np.abs(lam) > 0.02)
        if np.any(general):
            mean_cos_delta = np.broadcast_to(mean_cos_delta, accel.shape).copy()
            mean_sin_delta = np.broadcast_to(mean_sin_delta, accel.shape).copy()
            idx = np.nonzero(general)[0]
            a_c = np.zeros(idx.size)
            a_s = np.zeros(idx.size)
            for x, w in zip(_GL_X, _GL_W):
                tau = x * step_s
                delta = omega_prev[idx] * tau + 0.5 * accel[idx] * tau * tau
                a_c += w * np.cos(delta)
                a_s += w * np.sin(delta)
            mean_cos_delta[idx] = a_c
            mean_sin_delta[idx] = a_s
        cw = c0 * mean_cos_delta - s0 * mean_sin_delta
        sw = s0 * mean_cos_delta + c0 * mean_sin_delta
        dtheta = np.empty((3, t_start.shape[0]))
        dv = np.empty((3, t_start.shape[0]))
        tmp = np.empty(t_start.shape[0])
        for out, v in ((dtheta, omega_b), (dv, f_b)):
            np.multiply(cw, v[0], out=out[0])
            out[0] += np.multiply(sw, v[1], out=tmp)
            out[0] *= step_s
            np.multiply(cw, v[1], out=out[1])
            out[1] -= np.multiply(sw, v[0], out=tmp)
            out[1] *= step_s
            out[2] = step_s * v[2]
        dtheta[2] += table_turn
        return dtheta, dv
    node_cs = []
    for x in _GL_X:
        tau = x * step_s
        cd, sd = _cos_sin_small(omega_prev * tau + 0.5 * accel * tau * tau)
        node_cs.append((c0 * cd - s0 * sd, s0 * cd + c0 * sd))
    dtheta = np.zeros((3, t_start.shape[0]))
    dv = np.zeros((3, t_start.shape[0]))
    for (c, s), x, w in zip(node_cs, _GL_X, _GL_W):
        omega_b, f_b = body_rate_and_specific_force(trajectory.state(t_start + x * step_s))
        for out, v in ((dtheta, omega_b), (dv, f_b)):
            out[0] += (w * step_s) * (c * v[:, 0] + s * v[:, 1])
            out[1] += (w * step_s) * (c * v[:, 1] - s * v[:, 0])
            out[2] += (w * step_s) * v[:, 2]
    dtheta[2] += table_turn
    return dtheta, dv


@dataclass
class TriadErrorState:
    """Carried from chunk to chunk: quantisation remainders, the bias
    instability's 1 Hz nodes still needed (values of nodes first_node,
    first_node + 1, ...), and the count of saturated samples."""

    remainder: np.ndarray = field(default_factory=lambda: np.zeros(3))
    first_node: int = 0
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    saturated: int = 0


class SensorTriad:
    """Error model and quantisation of one triad (see the module comment)."""

    def __init__(self, config: TriadConfig, step_s: float, noise_rng: np.random.Generator, gm_rng: np.random.Generator):
        self.config = config
        self.step_s = step_s
        c = config
        m = measurement_matrix(c.alpha_rad, c.beta_rad, c.model)
        scale_misalignment = np.diag(1.0 + np.asarray(c.scale_factor)) @ (np.eye(3) + np.asarray(c.misalignment_rad))
        self.error_matrix = scale_misalignment @ m  # y = E x (without additive errors)
        self.measurement_matrix = m
        self.bias_increment = np.asarray(c.bias) * step_s
        self.noise_sigma = np.sqrt((np.asarray(c.noise) * step_s) ** 2 + np.asarray(c.random_walk) ** 2 * step_s)
        self.gm_sigma = np.asarray(c.bias_instability, dtype=float)
        self.gm_phi = math.exp(-GM_UPDATE_S / c.correlation_time_s)
        self.noise_rng = noise_rng
        self.gm_rng = gm_rng
        self.state = TriadErrorState()
        if np.any(self.gm_sigma > 0):
            # stationary start: node 0 drawn from the steady-state distribution
            self.state.nodes = (self.gm_sigma * self.gm_rng.standard_normal(3))[None, :]

    def _gm_at(self, t: np.ndarray) -> np.ndarray:
        """Gauss-Markov bias (3, n) at the increasing times t: nodes every
        second, drawn in order (exact first-order recursion), linear between."""
        st = self.state
        last_needed = int(math.floor(t[-1] / GM_UPDATE_S)) + 1
        have_last = st.first_node + st.nodes.shape[0] - 1
        if last_needed > have_last:
            n_new = last_needed - have_last
            drive = self.gm_rng.standard_normal((n_new, 3)) * (self.gm_sigma * math.sqrt(1.0 - self.gm_phi**2))
            new = np.empty((n_new, 3))
            previous = st.nodes[-1]
            for j in range(n_new):  # one per simulated second
                previous = self.gm_phi * previous + drive[j]
                new[j] = previous
            st.nodes = np.concatenate([st.nodes, new])
        first_needed = int(math.floor(t[0] / GM_UPDATE_S))
        if first_needed > st.first_node:  # forget nodes no later time needs
            st.nodes = st.nodes[first_needed - st.first_node :]
            st.first_node = first_needed
        node_t = (st.first_node + np.arange(st.nodes.shape[0])) * GM_UPDATE_S
        return np.stack([np.interp(t, node_t, st.nodes[:, i]) for i in range(3)])

    def measure(self, x: np.ndarray, t_mid: np.ndarray) -> np.ndarray:
        """Integer counts (float64, component-major (3, n)) for true s-frame
        increments x (3, n)."""
        e = self.error_matrix / self.config.lsb  # straight to counts
        bias = self.bias_increment / self.config.lsb
        y = np.empty_like(x)
        tmp = np.empty_like(x[0])
        for i in range(3):
            row = y[i]
            np.multiply(x[0], e[i, 0], out=row)
            row += np.multiply(x[1], e[i, 1], out=tmp)
            row += np.multiply(x[2], e[i, 2], out=tmp)
            row += bias[i]
        if np.any(self.noise_sigma > 0):
            # Standard normals drawn sample-major (any chunking gives the same
            # stream) in single precision: ~25 % faster, and a noise value
            # needs no more than 24 bits.
            draw = self.noise_rng.standard_normal((x.shape[1], 3), dtype=np.float32)
            sigma = self.noise_sigma / self.config.lsb
            for i in range(3):
                row = y[i]
                row += np.multiply(draw[:, i], sigma[i], out=tmp)
        if np.any(self.gm_sigma > 0):
            y += self._gm_at(t_mid) * (self.step_s / self.config.lsb)
        return self._quantise(y)

    def _quantise(self, counts_real: np.ndarray) -> np.ndarray:
        """Integer counts with the fraction carried over: counts_k =
        floor(R + sum_{j<=k} c_j) - floor(R + sum_{j<k} c_j), summing the
        integer parts (trunc) and the fractional parts separately so that the
        running sum stays small and exact to ~1e-11 count.  Works in place on
        counts_real."""
        frac, whole = np.modf(counts_real, out=(counts_real, np.empty_like(counts_real)))
        frac[:, 0] += self.state.remainder
        running = np.cumsum(frac, axis=1, out=frac)
        floors = np.floor(running)
        self.state.remainder = running[:, -1] - floors[:, -1]
        whole[:, 1:] += np.subtract(floors[:, 1:], floors[:, :-1], out=running[:, 1:])
        whole[:, 0] += floors[:, 0]
        # A sensor word is int32: clip and count (the firmware would see a saturated sample).
        if max(float(whole.max()), -float(whole.min())) > INT32_MAX:
            over = np.abs(whole) > INT32_MAX
            self.state.saturated += int(np.count_nonzero(np.any(over, axis=0)))
            np.clip(whole, -INT32_MAX, INT32_MAX, out=whole)
        return whole


def make_triads(scenario: Scenario) -> tuple[SensorTriad, SensorTriad, np.random.Generator]:
    """Gyro and accelerometer triads with their own random streams, and the
    encoder's stream, all derived from the scenario's seed."""
    streams = np.random.SeedSequence(scenario.seed).spawn(5)
    # SFC64: a small, fast generator that passes the usual statistical test
    # batteries; one independent stream per use, so chunking never mixes them.
    rng = [np.random.Generator(np.random.SFC64(s)) for s in streams]
    gyro = SensorTriad(scenario.gyro, scenario.step_s, rng[0], rng[1])
    accel = SensorTriad(scenario.accel, scenario.step_s, rng[2], rng[3])
    return gyro, accel, rng[4]
