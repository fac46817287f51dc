"""The turntable: rotation of the IMU about the vehicle's yaw axis, and its encoder.

The turntable is a discrete-time servo, as real ones are: its angular
acceleration is constant over each IMU step (k-1, k] and changes only at
sample instants.  Between samples the angle is therefore exactly quadratic,
which keeps the quadrature of the ideal increments exact, and the state at
the sample instants follows one recursion that the SIL plan and the HIL
command follower share bit for bit:

    theta_k = theta_{k-1} + omega_{k-1} T + a_k T^2 / 2,    omega_k = omega_{k-1} + a_k T

Schemes (SIL: from the scenario):
  none        at rest;
  continuous  spin up from rest to `rate` with `acceleration`, then hold;
  reversing   +N turns, then -N turns, ..., each leg a rate-limited move;
  positions   stop-and-rotate: dwell, move to the next position, ... cyclic,
              moves following the signed differences between positions.
Every move is planned in whole steps (`plan_move`), never faster than the
rate limit or harder than the acceleration limit.

In HIL the turntable obeys the firmware's commands instead
(`CommandFollower`, modes STOP, RATE, POSITION, MOVE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..link import dbc as _dbc
from . import kernels
from .rng import Sfc64Stream
from .scenario import TurntableConfig

TWO_PI = 2.0 * math.pi

# The command modes are the CAN contract's: TT_COMMAND's mode value table in
# the DBC (the firmware sends them with the generated *_CHOICE macros).
MODE_STOP, MODE_RATE, MODE_POSITION, MODE_MOVE = (
    _dbc.choices("TT_COMMAND", "mode")[name] for name in ("stop", "rate", "position", "move"))


def plan_rate_change(omega_from: float, omega_to: float, accel_limit: float, step_s: float) -> np.ndarray:
    """Per-step accelerations taking the rate from omega_from to omega_to in
    the fewest whole steps at no more than accel_limit."""
    delta = omega_to - omega_from
    if delta == 0.0:
        return np.zeros(0)
    n = max(1, math.ceil(abs(delta) / (accel_limit * step_s) - 1e-9))
    return np.full(n, delta / (n * step_s))


def plan_move(angle: float | np.longdouble, rate_limit: float, accel_limit: float, step_s: float) -> np.ndarray:
    """Per-step accelerations of a rest-to-rest move by `angle` (signed, rad):
    accelerate n_a steps, cruise n_c steps, decelerate n_a steps, with the
    cruise rate lowered just enough that the move ends exactly on a sample
    (the angle covered is omega' T (n_a + n_c), see the module comment).
    The angle may be an np.longdouble (CommandFollower's, from the table's
    extended-precision angle): the plan is then computed in that precision."""
    distance = angle if angle >= 0 else -angle  # abs(angle), written so that mypy keeps the union's type
    if distance == 0.0:
        return np.zeros(0)
    sign = 1.0 if angle > 0 else -1.0
    rate_limit = abs(rate_limit)
    n_a = max(1, math.ceil(rate_limit / (accel_limit * step_s) - 1e-9))
    if distance >= rate_limit * step_s * n_a:
        n_c = max(0, math.ceil(distance / (rate_limit * step_s) - n_a - 1e-9))
    else:
        n_a = max(1, math.ceil(math.sqrt(distance / (accel_limit * step_s * step_s)) - 1e-9))
        n_c = 0
    omega = distance / (step_s * (n_a + n_c))
    a = omega / (n_a * step_s)
    return sign * np.concatenate([np.full(n_a, a), np.zeros(n_c), np.full(n_a, -a)])


@dataclass
class TurntableState:
    """Angle (unwrapped, rad; carried as np.longdouble by propagate) and rate
    at a sample instant."""

    theta_rad: float | np.longdouble = 0.0
    omega_rad_s: float = 0.0


def propagate(state: TurntableState, accelerations: np.ndarray, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Angles and rates at the ends of the steps driven by `accelerations`
    (arrays of the same length), by the recursion in the module comment.

    The angle is summed in extended precision (np.longdouble) and carried in
    `state` at that precision: in double, adding a constant 6 deg/s * 10 ms
    to an angle that has grown to thousands of radians rounds the same way
    every step, and the truth would drift from the sum of the increments the
    gyros report by ~1e-7 rad in 6 h.  The sums run in order, so the result
    equals a step-by-step loop, and any chunking, bit for bit.  Returns the
    angles rounded to double and the rates; updates `state` to the last sample."""
    theta, omega = propagate_from(state, accelerations, step_s)
    return theta[1:], omega[1:]


def propagate_from(state: TurntableState, accelerations: np.ndarray, step_s: float,
                   out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """propagate, with the starting angle (rounded to double) and rate first:
    (n + 1,) each, [k] at the end of step k.  out: arrays to write them in
    (theta and omega (n + 1,), scratch (n,)) instead of fresh ones."""
    a = np.ascontiguousarray(accelerations, dtype=float)
    n = a.size
    theta = np.empty(n + 1) if out is None else out[0]
    theta[0] = float(state.theta_rad)
    if kernels.LONGDOUBLE_IS_X87:
        omega = np.empty(n + 1) if out is None else out[1]
        scratch = np.empty(n) if out is None else out[2]
        extended = np.array([state.theta_rad], dtype=np.longdouble)
        kernels.propagate_steps(extended.view(np.uint8), float(state.omega_rad_s), a, step_s, theta[1:], omega,
                                scratch)
        if n:
            state.theta_rad = extended[0]
            state.omega_rad_s = float(omega[-1])
        return theta, omega
    # (np.longdouble is not x87 extended here: numpy's own sums, in order)
    omega = np.cumsum(np.concatenate([[state.omega_rad_s], a * step_s]), out=None if out is None else out[1])
    increments = omega[:-1] * step_s + 0.5 * a * step_s * step_s
    extended = np.cumsum(np.concatenate([[np.longdouble(state.theta_rad)], increments.astype(np.longdouble)]))
    if n:
        state.theta_rad = extended[-1]
        state.omega_rad_s = float(omega[-1])
    theta[1:] = extended[1:]
    return theta, omega


class SchemePlan:
    """Per-step accelerations of a scheme from the scenario (SIL)."""

    def __init__(self, config: TurntableConfig, step_s: float):
        self.config = config
        self.step_s = step_s
        c = config
        if c.scheme == "none":
            self._head = np.zeros(0)
            self._period = np.zeros(1)
        elif c.scheme == "continuous":
            self._head = plan_rate_change(0.0, c.rate_rad_s, c.acceleration_rad_s2, step_s)
            self._period = np.zeros(1)
        elif c.scheme == "reversing":
            leg = c.turns_per_reversal * TWO_PI * (1.0 if c.rate_rad_s > 0 else -1.0)
            forward = plan_move(leg, c.rate_rad_s, c.acceleration_rad_s2, step_s)
            self._head = np.zeros(0)
            self._period = np.concatenate([forward, -forward])
        elif c.scheme == "positions":
            dwell = np.zeros(int(round(c.dwell_s / step_s)))
            parts = []
            positions = list(c.positions_rad)
            for i, p in enumerate(positions):
                nxt = positions[(i + 1) % len(positions)]
                parts += [dwell, plan_move(nxt - p, c.rate_rad_s, c.acceleration_rad_s2, step_s)]
            self._head = np.zeros(0)
            self._period = np.concatenate(parts) if parts else np.zeros(1)
            if self._period.size == 0:
                self._period = np.zeros(1)
        else:
            raise ValueError(f"unknown turntable scheme {c.scheme!r}")

    @property
    def initial_angle_rad(self) -> float:
        c = self.config
        return float(c.positions_rad[0]) if c.scheme == "positions" else 0.0

    def accelerations(self, first_step: int, n: int) -> np.ndarray:
        """a_k for steps k = first_step .. first_step + n - 1 (step k covers (t_{k-1}, t_k], k >= 1)."""
        out = np.empty(n)
        kernels.scheme_accelerations(self._head, self._period, first_step, out)
        return out


@dataclass
class Command:
    """A turntable command from the firmware (mode, rate, angle)."""

    mode: int
    rate_rad_s: float
    angle_rad: float = 0.0


class CommandFollower:
    """HIL turntable: turns commands into per-step accelerations.

    A command replaces what is left of the previous one.  RATE changes the
    rate with plan_rate_change; STOP is RATE 0; MOVE turns by a relative
    angle and POSITION to an absolute one (in the direction of the rate's
    sign), both with plan_move from rest (a moving table is stopped first)."""

    def __init__(self, config: TurntableConfig, step_s: float, state: TurntableState):
        self.config = config
        self.step_s = step_s
        self.state = state
        self._queue = np.zeros(0)

    def command(self, cmd: Command) -> None:
        c = self.config
        omega = self.state.omega_rad_s
        if cmd.mode == MODE_STOP:
            self._queue = plan_rate_change(omega, 0.0, c.acceleration_rad_s2, self.step_s)
        elif cmd.mode == MODE_RATE:
            self._queue = plan_rate_change(omega, cmd.rate_rad_s, c.acceleration_rad_s2, self.step_s)
        elif cmd.mode in (MODE_MOVE, MODE_POSITION):
            stop = plan_rate_change(omega, 0.0, c.acceleration_rad_s2, self.step_s)
            travelled = propagate(TurntableState(0.0, omega), stop, self.step_s)[0][-1] if stop.size else 0.0
            theta_stop = self.state.theta_rad + float(travelled)
            move: float | np.longdouble  # POSITION: np.longdouble once the table has moved (theta_stop)
            if cmd.mode == MODE_MOVE:
                move = cmd.angle_rad
            else:
                current = theta_stop % TWO_PI
                target = cmd.angle_rad % TWO_PI
                move = (target - current) % TWO_PI if cmd.rate_rad_s >= 0 else -((current - target) % TWO_PI)
            self._queue = np.concatenate(
                [stop, plan_move(move, cmd.rate_rad_s or c.rate_rad_s, c.acceleration_rad_s2, self.step_s)])
        else:
            raise ValueError(f"unknown turntable command mode {cmd.mode}")

    @property
    def busy(self) -> bool:
        """A command is still being carried out."""
        return self._queue.size > 0

    def accelerations(self, n: int) -> np.ndarray:
        """The next n per-step accelerations (zero once the command is done)."""
        take = self._queue[:n]
        self._queue = self._queue[n:]
        if take.size < n:
            take = np.concatenate([take, np.zeros(n - take.size)])
        return take


def angle_at(theta_prev: np.ndarray, omega_prev: np.ndarray, accel: np.ndarray, tau: np.ndarray | float) -> np.ndarray:
    """Angle tau seconds after a sample instant, within the following step."""
    return theta_prev + omega_prev * tau + 0.5 * accel * tau * tau


# The encoder is a 32-bit absolute encoder: 2^32 counts a turn, the
# resolution of the TT_ENCODER message; every reading is a whole count.
ENCODER_COUNTS = 2**32
ENCODER_RAD_PER_COUNT = TWO_PI / ENCODER_COUNTS


class Encoder:
    """Encoder reading: the angle `delay` before the sample instant, plus a
    constant error (bias), white noise, and quantisation to the resolution,
    then to the encoder's own 2^-32 turn; reported in [0, 2 pi) as
    count * 2 pi / 2^32 (the firmware computes the same from the count)."""

    def __init__(self, config: TurntableConfig, step_s: float, rng: np.random.Generator):
        self.config = config
        self.step_s = step_s
        self._stream = Sfc64Stream(rng) if config.encoder_noise_rad > 0.0 else None
        self._no_stream = np.zeros(kernels.STATE_WORDS, dtype=np.uint64)
        self._draws = np.empty(0, dtype=np.float32)  # the kernel's scratch

    def read(self, theta_prev, omega_prev, accel, theta_next, omega_next, accel_next,
             out: np.ndarray | None = None) -> np.ndarray:
        """Readings for samples whose step runs from (theta_prev, omega_prev)
        with acceleration accel to theta_next; accel_next is the following
        step's acceleration (needed when the encoder is latched after the
        sample instant, delay < 0); written in out (n,) if given.
        (kernels.encoder_readings)"""
        c = self.config
        delay = c.encoder_delay_s
        if delay == 0.0:
            at_sample, theta, omega, accel_at, tau = True, theta_next, omega_next, accel_next, 0.0
        elif delay > 0.0:
            at_sample, theta, omega, accel_at, tau = False, theta_prev, omega_prev, accel, self.step_s - delay
        else:
            at_sample, theta, omega, accel_at, tau = False, theta_next, omega_next, accel_next, -delay
        theta = np.ascontiguousarray(theta, dtype=float)
        n = theta.shape[0]
        # single-precision standard normals (drawn by the kernel) times the
        # noise in single precision: plenty for an angle noise
        resolution = c.encoder_resolution_rad
        out = np.empty(n) if out is None else out
        if self._draws.shape[0] < n:
            self._draws = np.empty(n, dtype=np.float32)
        draws = self._draws
        kernels.encoder_readings(at_sample, theta, np.ascontiguousarray(omega, dtype=float),
                                 np.ascontiguousarray(accel_at, dtype=float), tau, c.encoder_bias_rad,
                                 np.float32(c.encoder_noise_rad), self._stream is not None,
                                 self._no_stream if self._stream is None else self._stream.state, resolution,
                                 1.0 / resolution if resolution > 0.0 else 0.0, 1.0 / TWO_PI, TWO_PI,
                                 ENCODER_RAD_PER_COUNT, 1.0 / ENCODER_RAD_PER_COUNT, float(ENCODER_COUNTS), draws, out)
        return out


def encoder_counts(angle_rad: np.ndarray) -> np.ndarray:
    """The integer counts of readings made by Encoder.read (exact inverse)."""
    return np.mod(np.floor(np.asarray(angle_rad) / ENCODER_RAD_PER_COUNT + 0.5), ENCODER_COUNTS).astype(np.uint32)
