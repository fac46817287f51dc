"""Where a HIL run's samples come from: the simulator (`rins hil`) or a
recorded log (`rins replay LOG --firmware`).  The lock-step loop (run.py)
asks a source for the IMU_SAMPLE and TT_ENCODER payloads of a block of
samples at a time and does not care which it is.

    SimulatedSamples  the simulator's IMU and turntable; the turntable
                      follows the firmware's TT_COMMANDs (schedule.py), so a
                      block is made only once the commands acting on it are in
    LoggedSamples     a log opened by host/io/imu_log.py: its counts and its
                      encoder readings.  A recorded table cannot move, so the
                      firmware's TT_COMMANDs are not waited for and not
                      applied (the run counts them: host.tt_commands)

A source has follows_commands, initial_encoder_rad (the reading the
firmware's configuration starts from), samples (how many, when known),
counts and notes (for run.json; a log's) and frames(first, n): the
payloads of samples first .. first + n - 1, fewer at the end, none past
it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...io.imu_log import ImuChunk, ImuLog, runs_past_truth
from ...io.navigation import wrap_pi
from ...sim import scenario as sc
from .. import dbc
from .frames import block_frames
from .schedule import CommandSchedule

Frames = tuple[list[bytes], list[bytes]]


def _count_range() -> tuple[int, int]:
    """IMU_SAMPLE's count range, as the DBC gives it (dtheta_1; the six count signals are alike)."""
    signal = dbc.database().get_message_by_name("IMU_SAMPLE").get_signal_by_name("dtheta_1")
    if signal.minimum is None or signal.maximum is None:
        raise RuntimeError("rins.dbc: IMU_SAMPLE.dtheta_1 has no range")
    return int(signal.minimum), int(signal.maximum)


COUNT_MIN, COUNT_MAX = _count_range()


class SampleSource(Protocol):
    follows_commands: bool
    initial_encoder_rad: float
    samples: int | None
    counts: dict[str, int]
    notes: list[str]

    def frames(self, first: int, n: int) -> Frames: ...


class SimulatedSamples:
    """The simulator's samples, its turntable driven by the firmware's commands."""

    follows_commands = True

    def __init__(self, scenario: sc.Scenario, schedule: CommandSchedule, block: int):
        from ...sim.simulation import Simulation

        self.sim = Simulation(scenario, chunk_steps=block, turntable_source=schedule)
        self.samples: int | None = scenario.n_steps
        self.initial_encoder_rad = self.sim.initial_encoder_rad
        self.counts: dict[str, int] = {}
        self.notes: list[str] = []

    def frames(self, first: int, n: int) -> Frames:
        n = min(n, self.sim.n_steps - first + 1)
        if n <= 0:
            return [], []
        return block_frames(self.sim.chunk(first, n), first)


@dataclass
class _Block:
    """What block_frames needs of a block of logged samples."""

    gyro_counts: np.ndarray
    accel_counts: np.ndarray
    encoder_rad: np.ndarray
    table_rate_rad_s: np.ndarray

    @property
    def n(self) -> int:
        return self.encoder_rad.shape[0]


class LoggedSamples:
    """A log's samples as frames.  The log's counts go into IMU_SAMPLE's
    32-bit integers: a log in counts (as the sensors give them, or a CAN
    log) goes through unchanged; fractional counts (a table in SI units)
    are rounded to the nearest and counted (samples_rounded), counts
    beyond the integers' range clipped and counted (samples_clipped).  The
    encoder's rate in TT_ENCODER is the readings' difference over the step
    (the firmware learns its own from the angles).  end_s: the last
    instant a truth covers (the scenario's trajectory), ValueError past it."""

    follows_commands = False

    def __init__(self, log: ImuLog, scenario: sc.Scenario, initial_encoder_rad: float, end_s: float | None = None):
        self.log, self.step_s, self.end_s = log, scenario.step_s, end_s
        self.samples = log.samples
        self.initial_encoder_rad = initial_encoder_rad
        self.counts = {**log.counts, "samples_rounded": 0, "samples_clipped": 0}
        self.notes = log.notes
        self._chunks: Iterator[ImuChunk] = log.chunks()
        self._pending: list[ImuChunk] = []  # chunks (or their rest) not yet sent
        self._last_encoder = initial_encoder_rad

    def frames(self, first: int, n: int) -> Frames:
        parts: list[ImuChunk] = []
        have = 0
        while have < n:
            chunk = self._pending.pop(0) if self._pending else next(self._chunks, None)
            if chunk is None:
                break
            take = min(chunk.n, n - have)
            if take < chunk.n:
                self._pending.insert(0, _rest(chunk, take))
                chunk = _head(chunk, take)
            parts.append(chunk)
            have += take
        if not parts:
            return [], []
        if parts[0].first_step != first:
            raise RuntimeError(f"logged samples asked for out of order: step {first}, the log at {parts[0].first_step}")
        last = first + have - 1
        if self.end_s is not None and last * self.step_s > self.end_s + 1e-9:
            raise ValueError(runs_past_truth(self.log.path, self.end_s))
        gyro = self._integers(np.vstack([c.gyro_counts for c in parts]))
        accel = self._integers(np.vstack([c.accel_counts for c in parts]))
        encoder = np.concatenate([c.encoder_rad for c in parts])
        previous = np.concatenate([[self._last_encoder], encoder[:-1]])
        self._last_encoder = float(encoder[-1])
        rate = wrap_pi(encoder - previous) / self.step_s
        return block_frames(_Block(gyro, accel, encoder, rate), first)

    def _integers(self, counts: np.ndarray) -> np.ndarray:
        whole = np.rint(counts)
        self.counts["samples_rounded"] += int(np.any(whole != counts, axis=1).sum())
        clipped = np.clip(whole, COUNT_MIN, COUNT_MAX)
        self.counts["samples_clipped"] += int(np.any(clipped != whole, axis=1).sum())
        return clipped


def _head(c: ImuChunk, k: int) -> ImuChunk:
    return ImuChunk(c.first_step, c.gyro_counts[:k], c.accel_counts[:k], c.encoder_rad[:k])


def _rest(c: ImuChunk, k: int) -> ImuChunk:
    return ImuChunk(c.first_step + k, c.gyro_counts[k:], c.accel_counts[k:], c.encoder_rad[k:])
