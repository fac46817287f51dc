"""The simulated world as a stream of chunks: IMU counts, encoder readings and
the truth at the output instants, for a scenario, in bounded memory.

Step k (k = 1 .. N) covers (t_{k-1}, t_k], t_k = k T; its sample carries the
counts over the step and the encoder reading latched `encoder_delay` before
t_k.  Outputs (truth, and the navigation solution the SIL run takes) fall on
steps that are multiples of `output_every`.
"""

from __future__ import annotations

import statistics
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .imu import IdealIncrements, make_triads
from .scenario import Scenario
from .trajectory import TruthState, make_trajectory
from .turntable import Encoder, SchemePlan, TurntableState, propagate_from

# Below this many steps a chunk is measured in one thread (handing work to
# the worker costs more than it saves).
PARALLEL_MIN_STEPS = 2048
# The worker's share of the ideal increments, beside the encoder, so that
# both threads end the first phase together: the encoder costs about 0.7
# of the ideal increments a sample (measured: 5.2 against 7.4 ns), so
# (1 - 0.7) / 2.
WORKER_SHARE_OF_IDEAL = 0.15
# Whether two threads pay is measured as the run goes (ThreadChoice): the
# other way is tried every PROBE_EVERY chunks, and the faster over the last
# PROBE_MEMORY chunks of each kept.
PROBE_EVERY = 8
PROBE_MEMORY = 3


class ThreadChoice:
    """Two threads or one for the next chunk, from how long recent chunks
    took each way.

    Two threads are not always faster: on a virtual machine whose two vCPUs
    are at times placed on one physical core (hyperthreads of the host),
    each runs at half speed, and a chunk in two threads took 110 ns a
    sample against 84 in one, where minutes later it took 55.  So each way
    is timed (wall clock a sample), the faster of the two kept, and the
    other tried again every `probe_every` chunks.  The first chunk timed is
    not counted: it pays for loading (or compiling) the kernels.  The counts
    do not depend on any of it (the chunking test runs both ways)."""

    def __init__(self, probe_every: int = PROBE_EVERY, memory: int = PROBE_MEMORY):
        if probe_every < 2:
            raise ValueError(f"probe_every: allowed 2 or more chunks, not {probe_every}")
        self.probe_every = probe_every
        self._recent: dict[bool, deque[float]] = {True: deque(maxlen=memory), False: deque(maxlen=memory)}
        self._asked = 0
        self._warmed_up = False
        self.chunks = {True: 0, False: 0}  # chunks measured each way

    def two_threads_faster(self) -> bool:
        """Whether two threads have the lower median time a sample so far
        (True while either way is untried)."""
        if not self._recent[True] or not self._recent[False]:
            return True
        return statistics.median(self._recent[True]) <= statistics.median(self._recent[False])

    def next(self) -> bool:
        """True: measure the next chunk in two threads."""
        self._asked += 1
        for way in (True, False):  # each way once first
            if not self._recent[way]:
                return way
        best = self.two_threads_faster()
        return (not best) if self._asked % self.probe_every == 0 else best

    def record(self, parallel: bool, seconds_per_sample: float) -> None:
        self.chunks[parallel] += 1
        if not self._warmed_up:
            self._warmed_up = True
            return
        self._recent[parallel].append(seconds_per_sample)


@dataclass
class SimChunk:
    first_step: int  # step number k of the chunk's first sample (1-based)
    gyro_counts: np.ndarray  # (n, 3), integer-valued float64
    accel_counts: np.ndarray  # (n, 3)
    encoder_rad: np.ndarray  # (n,)
    output_steps: np.ndarray  # absolute step numbers of the outputs in this chunk
    truth: TruthState  # at the output instants
    theta_rad: np.ndarray  # true turntable angle at the output instants
    table_rate_rad_s: np.ndarray | None = None  # (n,) true turntable rate at the sample instants
    ideal_dtheta: np.ndarray | None = None  # (n, 3) perfect increments, when asked for
    ideal_dv: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.encoder_rad.shape[0]


class _ChunkArrays:
    """The per-sample arrays of one chunk, made once and written again."""

    def __init__(self, steps: int):
        self.theta = np.empty(steps + 1)
        self.omega = np.empty(steps + 1)
        self.scratch = np.empty(steps)
        self.gyro_counts = np.empty((steps, 3))
        self.accel_counts = np.empty((steps, 3))
        self.encoder_rad = np.empty(steps)


class Simulation:
    """Streams a scenario in chunks of `chunk_steps` samples.  parallel=False
    computes every chunk in the calling thread (for a caller that already
    gives the simulator a thread of its own, or a batch worker held to one
    core); parallel=True lets `thread_choice` (a ThreadChoice) take each
    chunk in two threads or one, whichever it measures faster; the counts
    are the same either way.

    recycle = k > 0: the per-sample arrays of a chunk (counts, encoder
    readings, table rates) are written again k chunks later, for a consumer
    that holds at most k chunks at a time (the SIL pipeline).  A fresh
    array of a few MB is a few hundred page faults, which on a virtual
    machine cost as much as the simulation itself; 0 (the default): fresh
    arrays every chunk, which a caller may keep."""

    def __init__(self, scenario: Scenario, chunk_steps: int = 50_000, output_every: int | None = None,
                 keep_ideal: bool = False, turntable_source=None, parallel: bool = True, recycle: int = 0,
                 thread_choice: ThreadChoice | None = None):
        self.scenario = scenario
        self.step_s = scenario.step_s
        self.n_steps = scenario.n_steps
        self.chunk_steps = chunk_steps
        self.output_every = output_every or max(1, int(round(scenario.rate_hz / scenario.navigation.output_rate_hz)))
        self.keep_ideal = keep_ideal
        self.parallel = parallel
        self.thread_choice = thread_choice if thread_choice is not None else ThreadChoice()
        self.trajectory = make_trajectory(scenario.initial, scenario.trajectory, scenario.duration_s)
        self.ideal_increments = IdealIncrements(self.trajectory, self.step_s, reuse=not keep_ideal)
        # Where the table's per-step accelerations come from: the scenario's
        # scheme (SIL), or anything with accelerations(first, n) and
        # initial_angle_rad, such as the HIL command schedule.
        self.plan = turntable_source if turntable_source is not None else SchemePlan(scenario.turntable, self.step_s)
        self.gyro, self.accel, encoder_rng = make_triads(scenario)
        self.encoder = Encoder(scenario.turntable, self.step_s, encoder_rng)
        self.turntable = TurntableState(self.plan.initial_angle_rad, 0.0)
        self._initial_encoder = self._read_initial_encoder()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rins-imu")
        if recycle < 0:
            raise ValueError(f"recycle: allowed 0 or more chunks, not {recycle}")
        self._ring = [_ChunkArrays(chunk_steps) for _ in range(recycle + 1)] if recycle else []
        self._chunks_made = 0

    def _read_initial_encoder(self) -> float:
        """The encoder reading the firmware initialises with (the table at rest
        before t = 0; with a negative delay the reading falls in step 1)."""
        # (only a reading latched after t = 0, delay < 0, depends on step 1's motion)
        a1 = self.plan.accelerations(1, 1) if self.scenario.turntable.encoder_delay_s < 0 else np.zeros(1)
        th = np.array([float(self.turntable.theta_rad)])
        om = np.array([0.0])
        return float(self.encoder.read(th, om, np.zeros(1), th, om, a1)[0])

    @property
    def initial_encoder_rad(self) -> float:
        return self._initial_encoder

    def __iter__(self) -> Iterator[SimChunk]:
        k = 1
        while k <= self.n_steps:
            n = min(self.chunk_steps, self.n_steps - k + 1)
            yield self.chunk(k, n)
            k += n

    def chunk(self, first: int, n: int) -> SimChunk:
        """Steps first .. first + n - 1; chunks must be asked for in order."""
        started = time.perf_counter()
        step = self.step_s
        arrays = None
        if self._ring and n <= self.chunk_steps:
            arrays = self._ring[self._chunks_made % len(self._ring)]
        self._chunks_made += 1
        # one extra: the step after the chunk
        accel_all = np.ascontiguousarray(self.plan.accelerations(first, n + 1), dtype=float)
        accel = accel_all[:n]
        theta, omega = propagate_from(self.turntable, accel, step, None if arrays is None else
                                      (arrays.theta[: n + 1], arrays.omega[: n + 1], arrays.scratch[:n]))
        theta_prev, theta_end = theta[:-1], theta[1:]
        omega_prev, omega_end = omega[:-1], omega[1:]
        # Two threads (the kernels release the GIL), in two phases that each
        # end with both threads done: the encoder and the last
        # WORKER_SHARE_OF_IDEAL of the ideal increments in the worker while this
        # thread does the rest of them; then the accelerometer triad in the
        # worker while this one does the gyros.  The triads and the encoder
        # have random streams of their own, and samples of the ideal
        # increments are independent, so the result does not depend on the
        # threads.  Short chunks (HIL blocks) are cheaper done in one thread;
        # longer ones are timed, for the choice of the next.
        timed = self.parallel and n >= PARALLEL_MIN_STEPS
        parallel = timed and self.thread_choice.next()
        gyro_out = accel_out = encoder_out = None
        if arrays is not None:
            gyro_out, accel_out, encoder_out = arrays.gyro_counts[:n], arrays.accel_counts[:n], arrays.encoder_rad[:n]
        readings: list[np.ndarray] = []

        def read_encoder() -> None:
            readings.append(self.encoder.read(theta_prev, omega_prev, accel, theta_end, omega_end, accel_all[1:],
                                              encoder_out))

        dtheta, dv = self.ideal_increments(first, theta_prev, omega_prev, accel, self._pool if parallel else None,
                                           WORKER_SHARE_OF_IDEAL, read_encoder)
        (encoder,) = readings
        if parallel:
            job = self._pool.submit(self.accel.measure, dv, first, accel_out)
            gyro_counts = self.gyro.measure(dtheta, first, gyro_out)
            accel_counts = job.result()
        else:
            gyro_counts = self.gyro.measure(dtheta, first, gyro_out)
            accel_counts = self.accel.measure(dv, first, accel_out)

        if timed:
            self.thread_choice.record(parallel, (time.perf_counter() - started) / n)
        first_output = -(-first // self.output_every) * self.output_every
        out_steps = np.arange(first_output, first + n, self.output_every)
        truth = self.trajectory.state(out_steps * step)
        return SimChunk(
            first_step=first,
            gyro_counts=gyro_counts,
            accel_counts=accel_counts,
            encoder_rad=encoder,
            output_steps=out_steps,
            truth=truth,
            theta_rad=theta_end[out_steps - first],
            table_rate_rad_s=omega_end,
            ideal_dtheta=dtheta if self.keep_ideal else None,
            ideal_dv=dv if self.keep_ideal else None,
        )
