"""The scenario as the rest of rins reads it: frozen dataclasses in SI units
(the results of loading a file, rins.sim.scenario.load; the defaults are a
scenario file's when it leaves a key out)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import Any

from .. import units


@dataclass(frozen=True)
class InitialState:
    latitude_rad: float = 30.0 * units.DEG
    longitude_rad: float = 110.0 * units.DEG
    height_m: float = 0.0
    roll_rad: float = 5.0 * units.DEG
    pitch_rad: float = 0.0
    yaw_rad: float = 5.0 * units.DEG


@dataclass(frozen=True)
class TrajectoryConfig:
    """Truth motion of the vehicle: at rest, a ship under way (constant
    speed and course, sinusoidal roll, pitch, yaw and heave), a ship at
    anchor (sinusoidal surge, sway, heave, roll, pitch, yaw; no transit), or
    the segments of a motion-definition file."""

    kind: str = "stationary"  # stationary | ship | moored | motion
    speed_mps: float = 0.0  # ship: speed over ground; motion: the initial speed
    course_rad: float = 0.0
    roll_amplitude_rad: float = 0.0
    roll_period_s: float = 10.0
    pitch_amplitude_rad: float = 0.0
    pitch_period_s: float = 8.0
    yaw_amplitude_rad: float = 0.0
    yaw_period_s: float = 20.0
    heave_amplitude_m: float = 0.0
    heave_period_s: float = 9.0
    surge_amplitude_m: float = 0.0  # moored: along the mean heading
    surge_period_s: float = 12.0
    sway_amplitude_m: float = 0.0  # moored: across it, positive to starboard
    sway_period_s: float = 10.0
    motion_file: str = ""  # motion: the motion-definition file (host/sim/motion.py), relative to the scenario
    segments: tuple = ()  # motion: its segments (motion.MotionSegment), read at load


@dataclass(frozen=True)
class TurntableConfig:
    """Rotation about the vehicle's yaw axis and the encoder that measures it."""

    scheme: str = "none"  # none | continuous | reversing | positions
    rate_rad_s: float = 6.0 * units.DEG
    acceleration_rad_s2: float = 10.0 * units.DEG
    turns_per_reversal: int = 1
    positions_rad: tuple[float, ...] = (0.0, math.pi)
    dwell_s: float = 300.0
    encoder_bias_rad: float = 0.0
    encoder_noise_rad: float = 0.0
    encoder_resolution_rad: float = 0.0
    encoder_delay_s: float = 0.0


Vector3 = tuple[float, float, float]  # one value per sensor axis (or per x, y, z)


def vector3(values: Iterable[float]) -> Vector3:
    """Three values as a Vector3 (floats); ValueError for another count."""
    v = tuple(float(x) for x in values)
    if len(v) != 3:
        raise ValueError(f"expected 3 values (one per axis), got {len(v)}")
    return v[0], v[1], v[2]


ZERO3: Vector3 = (0.0, 0.0, 0.0)
ORTHOGONAL_ALPHA_RAD: Vector3 = (0.0, 90.0 * units.DEG, 0.0)
ORTHOGONAL_BETA_RAD: Vector3 = (0.0, 0.0, 90.0 * units.DEG)


@dataclass(frozen=True)
class TriadConfig:
    """One sensor triad: installation (paper's alpha, beta; Eq. 5) and its
    error model (Eq. 1 per sensor axis), all SI.  Rates are rad/s for gyros
    and m/s^2 for accelerometers; lsb is rad or m/s per count."""

    alpha_rad: Vector3 = ORTHOGONAL_ALPHA_RAD
    beta_rad: Vector3 = ORTHOGONAL_BETA_RAD
    model: str = "physical"  # physical | paper
    bias: Vector3 = ZERO3
    scale_factor: Vector3 = ZERO3
    misalignment_rad: tuple[Vector3, ...] = (ZERO3,) * 3
    noise: Vector3 = ZERO3  # sigma of the white rate error at the sample rate
    random_walk: Vector3 = ZERO3  # ARW rad/sqrt(s) or VRW m/s/sqrt(s)
    bias_instability: Vector3 = ZERO3  # Gauss-Markov sigma
    correlation_time_s: float = 3600.0
    lsb: float = 1e-10

    @property
    def orthogonal(self) -> bool:
        return self.alpha_rad == ORTHOGONAL_ALPHA_RAD and self.beta_rad == ORTHOGONAL_BETA_RAD


@dataclass(frozen=True)
class NavigationConfig:
    """What the firmware is told and how it reports."""

    vertical: str = "hold"  # hold | free
    # none: errors unknown to the firmware | perfect: it knows them exactly |
    # a calibration file (path relative to the scenario file that names it)
    calibration: str = "none"
    output_rate_hz: float = 1.0
    calibration_file: Any = None  # host/calib/calfile.Calibration when `calibration` names a file


@dataclass(frozen=True)
class AlignmentConfig:
    """Start-up: the system is told only its position and aligns itself
    (the [alignment] table; rins_ins.h).  Sensor-spec fields left None are the
    data sheet taken from the scenario's own [gyro] / [accel] error model
    (sil.alignment_plan says how)."""

    mode: str = "self-align"  # self-align | given
    coarse_time_s: float = 120.0
    fine_time_s: float = 600.0
    fine_min_time_s: float = 60.0
    heading_sigma_threshold_rad: float = 0.0
    tilt_sigma_threshold_rad: float = 0.0
    after: str = "free"  # free (free inertial, filter stopped) | damped (filter keeps running)
    filter_period_s: float = 1.0
    measurement_period_s: float = 1.0
    measurements: str = "velocity"  # velocity | displacement | both
    velocity_sigma_mps: float = 1e-3
    displacement_sigma_m: float = 1.0
    initial_tilt_sigma_rad: float = 0.2 * units.DEG
    initial_heading_sigma_rad: float = 2.0 * units.DEG
    gyro_random_walk: Vector3 | None = None
    accel_random_walk: Vector3 | None = None
    gyro_bias_sigma: Vector3 | None = None
    accel_bias_sigma: Vector3 | None = None
    gyro_bias_instability: Vector3 | None = None
    accel_bias_instability: Vector3 | None = None
    correlation_time_s: float | None = None


@dataclass(frozen=True)
class Scenario:
    name: str = "unnamed"
    description: str = ""
    path: str = ""
    duration_s: float = 3600.0
    rate_hz: float = 100.0
    seed: int = 1
    initial: InitialState = field(default_factory=InitialState)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    turntable: TurntableConfig = field(default_factory=TurntableConfig)
    gyro: TriadConfig = field(default_factory=TriadConfig)
    accel: TriadConfig = field(default_factory=lambda: TriadConfig(lsb=1e-9))
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    alignment: AlignmentConfig | None = None  # None: the initial attitude is given (the paper's case)

    @property
    def self_aligned(self) -> bool:
        return self.alignment is not None and self.alignment.mode == "self-align"

    @property
    def step_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s * self.rate_hz))

    def with_errors_off(self) -> Scenario:
        """The same scenario with perfect sensors and encoder."""
        return replace(
            self,
            gyro=_without_errors(self.gyro),
            accel=_without_errors(self.accel),
            turntable=replace(self.turntable, encoder_bias_rad=0.0, encoder_noise_rad=0.0),
        )


def _without_errors(triad: TriadConfig) -> TriadConfig:
    """The triad with a perfect error model (its installation and lsb kept)."""
    return replace(triad, bias=ZERO3, scale_factor=ZERO3, misalignment_rad=(ZERO3,) * 3, noise=ZERO3,
                   random_walk=ZERO3, bias_instability=ZERO3)
