"""The simulator's numpy implementation as it was before its loops were
compiled (commit 0ac5e10), frozen: the bit-for-bit reference of the compiled
path (tests/python/test_sim_reference.py) and its speed peer (`make bench`,
sim_imu_speedup_vs_numpy).  Do not change it to follow the simulator: it is
the yardstick the simulator's counts and encoder readings are held to.

One change, versioned (stream 2, docs/simulator.md): the table angle's cos
and sin are the simulator's own functions (table_trig.py, the same
operations as the compiled kernel's), where stream 1 took numpy's np.cos and
np.sin; everything else is as in 0ac5e10.

Only what the compiled path replaced is copied here: the turntable's
per-step plan and propagation, the stationary ideal increments, the triads'
error model and quantisation, the encoder, the chunk loop.  The rest (the
truth trajectories, the moving-vehicle quadrature, the installation) is
numpy in both and imported.  The triad and the encoder are called as the
compiled ones are (imu.SensorTriad.measure, turntable.Encoder.read): the
same arguments and array shapes, the numpy arithmetic of 0ac5e10 inside.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import imu, simulation, turntable
from .imu import _GL_W, _GL_X, GM_UPDATE_S, INT32_MAX, body_rate_and_specific_force, moving_increments
from .scenario import Scenario, TriadConfig, TurntableConfig
from .simulation import SimChunk
from .table_trig import table_cos_sin
from .trajectory import Trajectory
from .turntable import ENCODER_COUNTS, ENCODER_RAD_PER_COUNT, TWO_PI, SchemePlan, TurntableState, angle_at


def scheme_accelerations(plan: SchemePlan, first_step: int, n: int) -> np.ndarray:
    k = np.arange(first_step, first_step + n) - 1  # 0-based step index
    out = np.zeros(n)
    head = plan._head.size
    in_head = k < head
    out[in_head] = plan._head[k[in_head]]
    rest = ~in_head
    out[rest] = plan._period[(k[rest] - head) % plan._period.size]
    return out


def propagate(state: TurntableState, accelerations: np.ndarray, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(accelerations, dtype=float)
    omega = np.cumsum(np.concatenate([[state.omega_rad_s], a * step_s]))
    increments = omega[:-1] * step_s + 0.5 * a * step_s * step_s
    theta = np.cumsum(np.concatenate([[np.longdouble(state.theta_rad)], increments.astype(np.longdouble)]))
    if a.size:
        state.theta_rad = theta[-1]
        state.omega_rad_s = float(omega[-1])
    return theta[1:].astype(np.float64), omega[1:]


def ideal_increments(trajectory: Trajectory, t_start: np.ndarray, step_s: float, theta_prev: np.ndarray,
                     omega_prev: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if not trajectory.stationary:
        return moving_increments(trajectory, t_start, step_s, theta_prev, omega_prev, accel)
    steady = bool(np.all(accel == 0.0)) and bool(np.all(omega_prev == omega_prev[0]))
    table_turn = omega_prev * step_s if steady else omega_prev * step_s + 0.5 * accel * step_s * step_s
    c0, s0 = table_cos_sin(theta_prev)
    omega_b, f_b = body_rate_and_specific_force(trajectory.state(np.zeros(1)))
    omega_b = omega_b[0]
    f_b = f_b[0]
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


class SensorTriad(imu.SensorTriad):
    """The numpy error model: the compiled triad's set-up (unchanged), numpy's
    draws and loops (on the increments sensor-major, (3, n), as 0ac5e10 had them)."""

    def __init__(self, config: TriadConfig, step_s: float, noise_rng: np.random.Generator, gm_rng: np.random.Generator):
        super().__init__(config, step_s, noise_rng, gm_rng)
        self.noise_rng = noise_rng

    def _gm_at(self, t: np.ndarray) -> np.ndarray:
        st = self.state
        last_needed = int(math.floor(t[-1] / GM_UPDATE_S)) + 1
        have_last = st.first_node + st.nodes.shape[0] - 1
        if last_needed > have_last:
            n_new = last_needed - have_last
            drive = self.gm_rng.standard_normal((n_new, 3)) * (self.gm_sigma * math.sqrt(1.0 - self.gm_phi**2))
            new = np.empty((n_new, 3))
            previous = st.nodes[-1]
            for j in range(n_new):
                previous = self.gm_phi * previous + drive[j]
                new[j] = previous
            st.nodes = np.concatenate([st.nodes, new])
        first_needed = int(math.floor(t[0] / GM_UPDATE_S))
        if first_needed > st.first_node:
            st.nodes = st.nodes[first_needed - st.first_node :]
            st.first_node = first_needed
        node_t = (st.first_node + np.arange(st.nodes.shape[0])) * GM_UPDATE_S
        return np.stack([np.interp(t, node_t, st.nodes[:, i]) for i in range(3)])

    def measure(self, x: np.ndarray, first_step: int, out: np.ndarray | None = None) -> np.ndarray:
        """imu.SensorTriad.measure: counts (n, 3) for the increments x (n, 3)."""
        n = x.shape[0]
        steps = np.arange(first_step, first_step + n)
        t_mid = (steps - 1) * self.step_s + 0.5 * self.step_s  # the sample times, the steps' midpoints
        counts = self._measure(np.ascontiguousarray(x.T), t_mid).T
        if out is None:
            return np.ascontiguousarray(counts)
        out[...] = counts
        return out

    def _measure(self, x: np.ndarray, t_mid: np.ndarray) -> np.ndarray:
        e = self.error_matrix / self.config.lsb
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
            draw = self.noise_rng.standard_normal((x.shape[1], 3), dtype=np.float32)
            sigma = self.noise_sigma / self.config.lsb
            for i in range(3):
                row = y[i]
                row += np.multiply(draw[:, i], sigma[i], out=tmp)
        if np.any(self.gm_sigma > 0):
            y += self._gm_at(t_mid) * (self.step_s / self.config.lsb)
        return self._quantise(y)

    def _quantise(self, counts_real: np.ndarray) -> np.ndarray:
        frac, whole = np.modf(counts_real, out=(counts_real, np.empty_like(counts_real)))
        frac[:, 0] += self.state.remainder
        running = np.cumsum(frac, axis=1, out=frac)
        floors = np.floor(running)
        self.state.remainder = running[:, -1] - floors[:, -1]
        whole[:, 1:] += np.subtract(floors[:, 1:], floors[:, :-1], out=running[:, 1:])
        whole[:, 0] += floors[:, 0]
        if max(float(whole.max()), -float(whole.min())) > INT32_MAX:
            over = np.abs(whole) > INT32_MAX
            self.state.saturated += int(np.count_nonzero(np.any(over, axis=0)))
            np.clip(whole, -INT32_MAX, INT32_MAX, out=whole)
        return whole


def make_triads(scenario: Scenario) -> tuple[SensorTriad, SensorTriad, np.random.Generator]:
    streams = np.random.SeedSequence(scenario.seed).spawn(5)
    rng = [np.random.Generator(np.random.SFC64(s)) for s in streams]
    gyro = SensorTriad(scenario.gyro, scenario.step_s, rng[0], rng[1])
    accel = SensorTriad(scenario.accel, scenario.step_s, rng[2], rng[3])
    return gyro, accel, rng[4]


class Encoder(turntable.Encoder):
    """The numpy encoder: numpy's draws from the Generator itself."""

    def __init__(self, config: TurntableConfig, step_s: float, rng: np.random.Generator):
        super().__init__(config, step_s, rng)  # (its stream copies the generator's state, does not advance it)
        self.rng = rng

    def read(self, theta_prev, omega_prev, accel, theta_next, omega_next, accel_next,
             out: np.ndarray | None = None) -> np.ndarray:
        """turntable.Encoder.read: the readings (n,), written in out if given."""
        reading = self._read(theta_prev, omega_prev, accel, theta_next, omega_next, accel_next)
        if out is None:
            return reading
        out[...] = reading
        return out

    def _read(self, theta_prev, omega_prev, accel, theta_next, omega_next, accel_next) -> np.ndarray:
        c = self.config
        delay = c.encoder_delay_s
        if delay == 0.0:
            reading = np.array(theta_next, dtype=float)
        elif delay > 0.0:
            reading = angle_at(theta_prev, omega_prev, accel, self.step_s - delay)
        else:
            reading = angle_at(theta_next, omega_next, accel_next, -delay)
        reading += c.encoder_bias_rad
        if c.encoder_noise_rad > 0.0:
            reading += c.encoder_noise_rad * self.rng.standard_normal(reading.shape, dtype=np.float32)
        if c.encoder_resolution_rad > 0.0:
            reading *= 1.0 / c.encoder_resolution_rad
            reading += 0.5
            np.floor(reading, out=reading)
            reading *= c.encoder_resolution_rad
        turns = np.floor(reading * (1.0 / TWO_PI))
        turns *= TWO_PI
        reading -= turns
        reading *= 1.0 / ENCODER_RAD_PER_COUNT
        reading += 0.5
        np.floor(reading, out=reading)
        reading[reading >= ENCODER_COUNTS] -= ENCODER_COUNTS
        reading[reading < 0.0] += ENCODER_COUNTS
        reading *= ENCODER_RAD_PER_COUNT
        return reading


class Simulation(simulation.Simulation):
    """The numpy Simulation: the compiled one's set-up, with the numpy triads,
    encoder and chunk loop on streams from the same seed."""

    def __init__(self, scenario: Scenario, chunk_steps: int = 50_000, output_every: int | None = None,
                 keep_ideal: bool = False, turntable_source=None):
        super().__init__(scenario, chunk_steps, output_every, keep_ideal, turntable_source)
        self.gyro, self.accel, encoder_rng = make_triads(scenario)
        self.encoder = Encoder(scenario.turntable, self.step_s, encoder_rng)
        self.turntable = TurntableState(self.plan.initial_angle_rad, 0.0)
        a1 = self._accelerations(1, 1) if self.scenario.turntable.encoder_delay_s < 0 else np.zeros(1)
        th = np.array([float(self.turntable.theta_rad)])
        om = np.array([0.0])
        self._initial_encoder = float(self.encoder.read(th, om, np.zeros(1), th, om, a1)[0])
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rins-imu-ref")

    def _accelerations(self, first: int, n: int) -> np.ndarray:
        if isinstance(self.plan, SchemePlan):
            return scheme_accelerations(self.plan, first, n)
        return self.plan.accelerations(first, n)

    def chunk(self, first: int, n: int) -> SimChunk:
        step = self.step_s
        accel_all = self._accelerations(first, n + 1)
        accel = accel_all[:n]
        theta_prev0 = float(self.turntable.theta_rad)
        omega_prev0 = self.turntable.omega_rad_s
        theta_end, omega_end = propagate(self.turntable, accel, step)
        theta_prev = np.concatenate([[theta_prev0], theta_end[:-1]])
        omega_prev = np.concatenate([[omega_prev0], omega_end[:-1]])
        steps = np.arange(first, first + n)
        t_start = (steps - 1) * step
        dtheta, dv = ideal_increments(self.trajectory, t_start, step, theta_prev, omega_prev, accel)

        def accel_and_encoder():
            counts = self.accel.measure(dv.T, first)
            return counts, self.encoder.read(theta_prev, omega_prev, accel, theta_end, omega_end, accel_all[1:])

        job = self._pool.submit(accel_and_encoder)
        gyro_counts = self.gyro.measure(dtheta.T, first)
        accel_counts, encoder = job.result()
        out_mask = steps % self.output_every == 0
        out_steps = steps[out_mask]
        truth = self.trajectory.state(out_steps * step)
        return SimChunk(first_step=first, gyro_counts=gyro_counts, accel_counts=accel_counts, encoder_rad=encoder,
                        output_steps=out_steps, truth=truth, theta_rad=theta_end[out_mask], table_rate_rad_s=omega_end,
                        ideal_dtheta=dtheta.T.copy() if self.keep_ideal else None,
                        ideal_dv=dv.T.copy() if self.keep_ideal else None)
