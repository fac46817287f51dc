"""Software-in-the-loop: the simulator streams counts into the navigation core
(the shared library), and the errors against the truth are kept at the
output rate.  Memory is bounded by the chunk size whatever the duration.

The simulator runs in a second thread one chunk ahead of the core (its
numba kernels are nogil and the ctypes call releases the GIL), so a run
costs about the larger of the two, not their sum: on two cores the
simulator's chunk k+1 in one, the core's chunk k in the other (the
simulator's own second thread only pays from three cores on).  A batch
worker held to one core runs all of it in its one thread (threads=1).  The
output is the same bits whatever the threads: every chunk is computed in
order, each random stream drawn in sample order.
"""

from __future__ import annotations

import math
import os
import queue
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from . import core
from .io.navigation import wrap_pi
from .sim import earth
from .sim.rotations import attitude_error_n, dcm_b_s, quat_to_dcm
from .sim.scenario import AlignmentConfig, Scenario, TriadConfig, Vector3, vector3
from .sim.simulation import SimChunk, Simulation
from .sim.trajectory import make_trajectory


def _triad_config(triad: TriadConfig, calibration: str, calibrated=None) -> core.TriadConfig:
    """The core's triad configuration: the drawing (the scenario's angles), or
    with a calibration file the full measurement matrix, bias and lsb it gives
    (calfile.TriadCalibration)."""
    c = core.TriadConfig()
    for i in range(3):
        c.alpha_rad[i] = triad.alpha_rad[i]
        c.beta_rad[i] = triad.beta_rad[i]
        c.lsb[i] = triad.lsb
    c.model = core.INSTALLATION_PHYSICAL if triad.model == "physical" else core.INSTALLATION_PAPER_EQ5
    if calibrated is not None:
        c.form = core.CALIBRATION_MATRIX
        for i in range(3):
            c.lsb[i] = calibrated.lsb
            c.bias[i] = calibrated.bias[i]
            for j in range(3):
                c.measurement_matrix[i][j] = calibrated.measurement_matrix[i, j]
        return c
    if calibration == "perfect":
        for i in range(3):
            c.scale_factor_error[i] = triad.scale_factor[i]
            c.bias[i] = triad.bias[i]
            for j in range(3):
                c.misalignment_rad[i][j] = triad.misalignment_rad[i][j]
    return c


def nav_config(scenario: Scenario, initial_encoder_rad: float) -> core.NavConfig:
    """The firmware's configuration for a scenario: the installation and lsb
    it was built with, the calibration it knows ("none": the errors are
    unknown to it, as residual errors are; "perfect": the scenario's errors;
    a calibration file: its measurement matrices and biases), the initial state (the paper's
    case starts from the true position, velocity and attitude) and the
    encoder reading at the start."""
    cfg = core.NavConfig()
    s = scenario
    cfg.step_s = s.step_s
    cal = s.navigation.calibration_file
    cfg.gyro = _triad_config(s.gyro, s.navigation.calibration, cal.gyro if cal is not None else None)
    cfg.accel = _triad_config(s.accel, s.navigation.calibration, cal.accel if cal is not None else None)
    i = s.initial
    cfg.latitude_rad = i.latitude_rad
    cfg.longitude_rad = i.longitude_rad
    cfg.height_m = i.height_m
    if s.trajectory.kind == "ship":
        t = s.trajectory
        cfg.velocity_enu_mps[0] = t.speed_mps * math.sin(t.course_rad)
        cfg.velocity_enu_mps[1] = t.speed_mps * math.cos(t.course_rad)
        cfg.velocity_enu_mps[2] = t.heave_amplitude_m * 2 * math.pi / t.heave_period_s
    elif s.trajectory.kind in ("moored", "motion"):
        v0 = make_trajectory(s.initial, s.trajectory, s.duration_s).state(0.0).velocity_enu
        for k in range(3):
            cfg.velocity_enu_mps[k] = float(v0[k])
    cfg.roll_rad = i.roll_rad
    cfg.pitch_rad = i.pitch_rad
    cfg.yaw_rad = i.yaw_rad
    cfg.encoder_angle_rad = initial_encoder_rad
    cfg.encoder_delay_s = s.turntable.encoder_delay_s
    cfg.vertical_mode = core.VERTICAL_HOLD if s.navigation.vertical == "hold" else core.VERTICAL_FREE
    return cfg


# Floors of the data sheet the filter is told when the scenario's error model
# has none of an error (the filter needs a positive noise and prior):
# (random walk, bias sigma) per triad.
_FLOOR = {"gyro": (1e-12, 1e-11), "accel": (1e-9, 1e-7)}


@dataclass(frozen=True)
class TriadSheet:
    """One triad's errors as the firmware's filter is told them, per sensor axis (SI)."""

    random_walk: Vector3
    bias_sigma: Vector3
    bias_instability: Vector3


@dataclass(frozen=True)
class DataSheet:
    """The data sheet the firmware's filter is told (rins_alignment_plan_t's sensor specs)."""

    gyro: TriadSheet
    accel: TriadSheet
    correlation_time_s: float


def data_sheet(scenario: Scenario) -> DataSheet:
    """The sensor errors the firmware is told for its filter, per sensor axis,
    when the [alignment] table does not say: the scenario's own error model
    (white noise as the random walk sigma sqrt(T), combined with the random
    walk; the constant bias magnitude as the turn-on uncertainty, or the
    floor when the calibration knows it; the bias instability as it is)."""
    s = scenario
    a = s.alignment or AlignmentConfig()
    root_t = math.sqrt(s.step_s)
    known = s.navigation.calibration == "perfect"

    def triad_sheet(name: str, t: TriadConfig, random_walk: Vector3 | None, bias_sigma: Vector3 | None,
                    bias_instability: Vector3 | None) -> TriadSheet:
        walk_floor, bias_floor = _FLOOR[name]
        walk = random_walk or vector3(math.hypot(n * root_t, w) for n, w in zip(t.noise, t.random_walk))
        sigma = bias_sigma or vector3(0.0 if known else abs(b) for b in t.bias)
        return TriadSheet(random_walk=vector3(max(v, walk_floor) for v in walk),
                          bias_sigma=vector3(max(v, bias_floor) for v in sigma),
                          bias_instability=bias_instability or t.bias_instability)

    return DataSheet(
        gyro=triad_sheet("gyro", s.gyro, a.gyro_random_walk, a.gyro_bias_sigma, a.gyro_bias_instability),
        accel=triad_sheet("accel", s.accel, a.accel_random_walk, a.accel_bias_sigma, a.accel_bias_instability),
        correlation_time_s=a.correlation_time_s or s.gyro.correlation_time_s,
    )


def alignment_plan(scenario: Scenario) -> core.AlignmentPlan:
    """The core's alignment plan for a scenario's [alignment] table."""
    a = scenario.alignment or AlignmentConfig()
    plan = core.default_ins_config().alignment
    for name in ("coarse_time_s", "fine_time_s", "fine_min_time_s", "heading_sigma_threshold_rad",
                 "tilt_sigma_threshold_rad", "filter_period_s", "measurement_period_s", "velocity_sigma_mps",
                 "displacement_sigma_m", "initial_tilt_sigma_rad", "initial_heading_sigma_rad"):
        setattr(plan, name, getattr(a, name))
    plan.after = core.AFTER_ALIGN_FREE_INERTIAL if a.after == "free" else core.AFTER_ALIGN_DAMPED
    plan.measurements = {"velocity": core.MEASURE_VELOCITY, "displacement": core.MEASURE_DISPLACEMENT,
                         "both": core.MEASURE_VELOCITY | core.MEASURE_DISPLACEMENT}[a.measurements]
    sheet = data_sheet(scenario)
    for spec, triad in ((plan.gyro, sheet.gyro), (plan.accel, sheet.accel)):
        for i in range(3):
            spec.random_walk[i] = triad.random_walk[i]
            spec.bias_sigma[i] = triad.bias_sigma[i]
            spec.bias_instability[i] = triad.bias_instability[i]
    plan.correlation_time_s = sheet.correlation_time_s
    return plan


def ins_config(scenario: Scenario, initial_encoder_rad: float) -> core.InsConfig:
    """The INS configuration: nav_config() and, with an [alignment] table in
    self-align mode, the start-up SELF_ALIGN and its plan (the attitude in
    nav_config is then not used by the core)."""
    cfg = core.InsConfig()
    cfg.nav = nav_config(scenario, initial_encoder_rad)
    cfg.startup = core.STARTUP_SELF_ALIGN if scenario.self_aligned else core.STARTUP_GIVEN_ATTITUDE
    cfg.alignment = alignment_plan(scenario)
    return cfg


@dataclass
class SilResult:
    """Navigation errors against the truth at the output instants (SI)."""

    scenario: Scenario
    time_s: np.ndarray
    position_error_enu_m: np.ndarray  # (n, 3)
    velocity_error_enu_mps: np.ndarray  # (n, 3)
    attitude_error_n_rad: np.ndarray  # (n, 3) vehicle attitude error (phi, ENU)
    imu_attitude_error_n_rad: np.ndarray  # (n, 3) s-frame attitude error
    heading_error_rad: np.ndarray  # (n,) vehicle yaw estimate - truth, wrapped to (-pi, pi] (host/io's heading)
    solutions: np.ndarray  # structured, core.SOLUTION_DTYPE
    samples_rejected: int
    encoder_rejected: int
    saturated_samples: int
    statuses: np.ndarray | None = None  # structured, core.INS_STATUS_DTYPE (alignment phase, sigmas)

    def max_abs(self) -> dict[str, float]:
        """The table entries: max |error| over the run, SI."""
        return {
            "dVe_max_mps": float(np.max(np.abs(self.velocity_error_enu_mps[:, 0]), initial=0.0)),
            "dVn_max_mps": float(np.max(np.abs(self.velocity_error_enu_mps[:, 1]), initial=0.0)),
            "dPe_max_m": float(np.max(np.abs(self.position_error_enu_m[:, 0]), initial=0.0)),
            "dPn_max_m": float(np.max(np.abs(self.position_error_enu_m[:, 1]), initial=0.0)),
        }


def chunk_errors(chunk: SimChunk, solutions: np.ndarray) -> tuple[np.ndarray, ...]:
    """Errors of the solutions taken in one chunk against its truth."""
    tr = chunk.truth
    pos = earth.position_error_m(
        solutions["latitude_rad"], solutions["longitude_rad"], solutions["height_m"],
        tr.latitude_rad, tr.longitude_rad, tr.height_m,
    )
    vel = solutions["velocity_enu_mps"] - tr.velocity_enu
    c_b_n_est = quat_to_dcm(solutions["q_b_n"])
    att = attitude_error_n(c_b_n_est, tr.c_b_n)
    c_s_n_true = tr.c_b_n @ np.swapaxes(dcm_b_s(chunk.theta_rad), -1, -2)
    imu_att = attitude_error_n(quat_to_dcm(solutions["q_s_n"]), c_s_n_true)
    heading = wrap_pi(solutions["yaw_rad"] - tr.yaw_rad)
    return pos, vel, att, imu_att, heading


def available_cores() -> int:
    """The cores this process may run on (its affinity, else the machine's)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


# chunks the simulator's thread may hold ready for the consumer
AHEAD_CHUNKS = 2
# so a chunk's recycled arrays are written again only after the consumer is
# done with it: those queued, the one being made and the one being used
RECYCLE_CHUNKS = AHEAD_CHUNKS + 1


def _ahead(sim: Simulation) -> Iterator[SimChunk]:
    """The simulation's chunks, computed in a thread ahead of the consumer;
    an exception in the simulator is raised in the consumer."""
    chunks: queue.Queue = queue.Queue(maxsize=AHEAD_CHUNKS)
    failure: list[BaseException] = []
    stop = threading.Event()

    def produce() -> None:
        try:
            for chunk in sim:
                if stop.is_set():
                    return
                chunks.put(chunk)
        except BaseException as exc:  # re-raised in the consumer
            failure.append(exc)
        finally:
            chunks.put(None)

    producer = threading.Thread(target=produce, name="rins-sim", daemon=True)
    producer.start()
    try:
        while (chunk := chunks.get()) is not None:
            yield chunk
    finally:
        stop.set()
        while producer.is_alive():  # let a blocked put() through, then the thread ends
            try:
                chunks.get(timeout=0.1)
            except queue.Empty:
                pass
        producer.join()
    if failure:
        raise failure[0]


def run_sil(
    scenario: Scenario,
    chunk_steps: int = 50_000,
    progress: Callable[[int], None] | None = None,
    on_chunk: Callable[[SimChunk, np.ndarray], None] | None = None,
    threads: int | None = None,
) -> SilResult:
    """Runs the scenario through the navigation core; progress(n) is called
    with the number of steps done after each chunk.  threads: 1 = all in
    the calling thread; 2 = the simulator in a thread of its own; 3 or more
    = the simulator's triads in two threads too (default: the cores
    available, at most 3).  The result does not depend on it.  on_chunk
    may keep the chunk's outputs and truth, not its per-sample arrays (the
    simulator writes them again, RECYCLE_CHUNKS chunks later)."""
    threads = min(3, available_cores()) if threads is None else threads
    sim = Simulation(scenario, chunk_steps=chunk_steps, parallel=threads >= 3, recycle=RECYCLE_CHUNKS)
    nav = core.Ins(ins_config(scenario, sim.initial_encoder_rad))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "pos", "vel", "att", "imu", "heading", "sol", "status")}
    rejected = 0
    encoder_rejected = 0
    for chunk in (_ahead(sim) if threads >= 2 else sim):
        result = nav.run(chunk.gyro_counts, chunk.accel_counts, chunk.encoder_rad, sim.output_every)
        rejected += result.samples_rejected
        encoder_rejected += result.encoder_rejected
        sol = result.solutions
        if sol.shape[0] != chunk.output_steps.shape[0]:
            raise RuntimeError("core outputs and truth instants are out of step")
        pos, vel, att, imu, heading = chunk_errors(chunk, sol)
        parts["t"].append(chunk.output_steps * scenario.step_s)
        parts["pos"].append(pos)
        parts["vel"].append(vel)
        parts["att"].append(att)
        parts["imu"].append(imu)
        parts["heading"].append(heading)
        parts["sol"].append(sol)
        parts["status"].append(result.statuses)
        if on_chunk is not None:
            on_chunk(chunk, sol)
        if progress is not None:
            progress(chunk.n)

    def cat(key: str, width: int | None = 3) -> np.ndarray:
        if parts[key]:
            return np.concatenate(parts[key])
        return np.zeros((0, width)) if width else np.zeros(0)

    return SilResult(
        scenario=scenario,
        time_s=cat("t", None),
        position_error_enu_m=cat("pos"),
        velocity_error_enu_mps=cat("vel"),
        attitude_error_n_rad=cat("att"),
        imu_attitude_error_n_rad=cat("imu"),
        heading_error_rad=cat("heading", None),
        solutions=np.concatenate(parts["sol"]) if parts["sol"] else np.zeros(0, core.SOLUTION_DTYPE),
        samples_rejected=rejected,
        encoder_rejected=encoder_rejected,
        saturated_samples=sim.gyro.state.saturated + sim.accel.state.saturated,
        statuses=np.concatenate(parts["status"]) if parts["status"] else np.zeros(0, core.INS_STATUS_DTYPE),
    )
