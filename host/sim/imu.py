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

The per-sample loops (the stationary increments, the error model and the
quantisation) are compiled (kernels.py, numba) and give the bits of the
numpy implementation they replaced (reference.py, held to it by
tests/python/test_sim_reference.py); the moving-vehicle quadrature, whose
cost is the truth trajectory, is numpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from . import earth, kernels
from .installation import measurement_matrix
from .rng import Sfc64Stream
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


class IdealIncrements:
    """Perfect gyro and accelerometer increments in s, (n, 3) each, for the
    steps first .. first + n - 1 with the turntable going from (theta_prev,
    omega_prev) at constant acceleration `accel` over each step.

    At a node tau of the step, C_b_s turns by theta = theta_prev + delta with
    delta = omega_prev tau + accel tau^2 / 2 small, so cos and sin of theta
    come from those of theta_prev by the angle-sum rule (two library calls per
    step instead of six).

    At rest the body-frame rate and force are constant, and the increments
    need only the step averages of cos and sin of delta.  With delta(x) =
    lam x, x in [0, 1] (a turntable at constant rate over the step), those are
    exact: sin(lam)/lam and (1 - cos lam)/lam, taken by their series (|lam| <=
    0.02 keeps the truncation < 1e-20); steps where the table accelerates, or
    turns faster, use the 3-point Gauss-Legendre rule instead.  The choice is
    per sample, so it does not depend on how a run is cut into chunks
    (kernels.stationary_increments)."""

    def __init__(self, trajectory: Trajectory, step_s: float, reuse: bool = False):
        """reuse: the arrays returned are overwritten by the next call (saves
        the page faults of fresh ones for a caller that is done with them)."""
        self.trajectory = trajectory
        self.step_s = step_s
        self._reuse = reuse
        self._buffer = np.empty((0, 3))
        self._trig = np.empty((2, 0))  # cos and sin of the table angle (scratch)
        if trajectory.stationary:
            omega_b, f_b = body_rate_and_specific_force(trajectory.state(np.zeros(1)))
            self._omega_b = np.ascontiguousarray(omega_b[0])
            self._f_b = np.ascontiguousarray(f_b[0])

    def __call__(self, first: int, theta_prev: np.ndarray, omega_prev: np.ndarray, accel: np.ndarray,
                 worker: Executor | None, worker_share: float,
                 worker_first: Callable[[], object] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(dtheta, dv) for steps first, first + 1, ...; with a worker, at
        rest, the last `worker_share` of the steps is computed there
        meanwhile, after `worker_first()` (other work of the caller's that
        the worker does first, so that both threads finish together; its
        result is dropped: the callable keeps what it needs)."""
        n = theta_prev.shape[0]
        if not self.trajectory.stationary:
            job = worker.submit(worker_first) if worker is not None and worker_first is not None else None
            if job is None and worker_first is not None:
                worker_first()
            t_start = (np.arange(first, first + n) - 1) * self.step_s
            dtheta, dv = moving_increments(self.trajectory, t_start, self.step_s, theta_prev, omega_prev, accel)
            if job is not None:
                job.result()
            return np.ascontiguousarray(dtheta.T), np.ascontiguousarray(dv.T)
        if not self._reuse:
            dtheta, dv = np.empty((n, 3)), np.empty((n, 3))
        else:
            if self._buffer.shape[0] < 2 * n:
                self._buffer = np.empty((2 * n, 3))
            dtheta, dv = self._buffer[:n], self._buffer[n : 2 * n]
        if n == 0:
            return dtheta, dv
        if self._trig.shape[1] < n:
            self._trig = np.empty((2, n))
        trig = self._trig
        steady = kernels.steady_table(omega_prev, accel)
        omega_steady = float(omega_prev[0])

        def part(lo: int, hi: int) -> None:
            kernels.stationary_increments(theta_prev[lo:hi], omega_prev[lo:hi], accel[lo:hi], steady, omega_steady,
                                          self.step_s, self._omega_b, self._f_b, dtheta[lo:hi], dv[lo:hi],
                                          trig[0, lo:hi], trig[1, lo:hi])

        if worker is None:
            if worker_first is not None:
                worker_first()
            part(0, n)
        else:
            split = n - int(round(worker_share * n))

            def worker_part() -> None:
                if worker_first is not None:
                    worker_first()
                part(split, n)

            job = worker.submit(worker_part)
            part(0, split)
            job.result()
        return dtheta, dv


def moving_increments(
    trajectory: Trajectory,
    t_start: np.ndarray,
    step_s: float,
    theta_prev: np.ndarray,
    omega_prev: np.ndarray,
    accel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """IdealIncrements for a moving vehicle, component-major (3, n) each,
    for steps starting at t_start: the truth at the three Gauss-Legendre
    nodes of each step."""
    steady = bool(np.all(accel == 0.0)) and bool(np.all(omega_prev == omega_prev[0]))
    # (a == 0 makes the acceleration term exactly 0.0: the same bits either way)
    table_turn = omega_prev * step_s if steady else omega_prev * step_s + 0.5 * accel * step_s * step_s
    theta_prev = np.ascontiguousarray(theta_prev, dtype=float)
    c0, s0 = np.empty_like(theta_prev), np.empty_like(theta_prev)
    kernels.table_cos_sin_into(theta_prev, c0, s0)  # (the numpy twin, table_trig.py, is the reference's: 26x slower)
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

    remainder: np.ndarray = field(default_factory=lambda: np.zeros(3))  # updated in place by the kernel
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
        # White noise: single-precision standard normals (a noise value needs
        # no more than 24 bits), drawn sample-major, so any chunking gives the
        # same stream; numpy's SFC64 stream, drawn in the triad kernel (rng.py, kernels.py).
        self.noise = Sfc64Stream(noise_rng)
        self.gm_rng = gm_rng
        self.state = TriadErrorState()
        if np.any(self.gm_sigma > 0):
            # stationary start: node 0 drawn from the steady-state distribution
            self.state.nodes = (self.gm_sigma * self.gm_rng.standard_normal(3))[None, :]
        # straight to counts
        self._e_counts = np.ascontiguousarray(self.error_matrix / c.lsb)
        self._bias_counts = np.ascontiguousarray(self.bias_increment / c.lsb)
        self._sigma_counts = np.ascontiguousarray(self.noise_sigma / c.lsb)
        self._gm_scale = step_s / c.lsb
        self._use_noise = bool(np.any(self.noise_sigma > 0))  # (the stream is drawn by the kernel, 3 a sample)
        self._no_nodes = np.zeros((0, 3))

    def _gm_nodes(self, t_first: float, t_last: float) -> np.ndarray:
        """The Gauss-Markov bias's nodes every second covering the times
        t_first .. t_last, drawn in order (exact first-order recursion);
        the bias is linear between them."""
        st = self.state
        last_needed = int(math.floor(t_last / GM_UPDATE_S)) + 1
        have_last = st.first_node + st.nodes.shape[0] - 1
        if last_needed > have_last:
            n_new = last_needed - have_last
            drive = self.gm_rng.standard_normal((n_new, 3)) * (self.gm_sigma * math.sqrt(1.0 - self.gm_phi**2))
            new = np.empty((n_new, 3))
            kernels.gauss_markov_nodes(np.ascontiguousarray(st.nodes[-1]), drive, self.gm_phi, new)
            st.nodes = np.concatenate([st.nodes, new])
        first_needed = int(math.floor(t_first / GM_UPDATE_S))
        if first_needed > st.first_node:  # forget nodes no later time needs
            st.nodes = np.ascontiguousarray(st.nodes[first_needed - st.first_node :])
            st.first_node = first_needed
        return st.nodes

    def measure(self, x: np.ndarray, first_step: int, out: np.ndarray | None = None) -> np.ndarray:
        """Integer counts (float64, (n, 3)) for the true s-frame increments x
        (n, 3) of steps first_step, first_step + 1, ..., written in out (n, 3)
        if given.  (kernels.triad_counts)"""
        n = x.shape[0]
        counts = np.empty((n, 3)) if out is None else out
        if n == 0:
            return counts
        step = self.step_s
        nodes = self._no_nodes
        if np.any(self.gm_sigma > 0):
            # the sample times are the steps' midpoints, t_mid = (k - 1) T + T / 2
            nodes = self._gm_nodes((first_step - 1) * step + 0.5 * step, (first_step + n - 2) * step + 0.5 * step)
        st = self.state
        st.saturated += kernels.triad_counts(np.ascontiguousarray(x), self._e_counts, self._bias_counts,
                                             self._sigma_counts, self._use_noise, self.noise.state, nodes,
                                             st.first_node, GM_UPDATE_S, self._gm_scale, first_step, step,
                                             st.remainder, float(INT32_MAX), counts)
        return counts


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
