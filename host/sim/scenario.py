"""Scenarios: TOML files under scenarios/, one per case, validated field by field.

A scenario names the truth trajectory, the turntable scheme and encoder, the
two sensor triads (installation angles and error model) and what the
navigation firmware is told.  Every dimensional value carries its unit
("0.01 deg/h", "2 mGal"); everything is converted to SI here.  A file may
start from another with `base = "other.toml"` and override what it needs.

Loading stops at the first problem with one `ScenarioError` that names the
file, the key and what is allowed, e.g.

    scenarios/x.toml: gyro.bias: '5 mGal': mGal is a unit of acceleration,
    not rate (units: rad/s, deg/s, deg/h, rad/h, arcsec/s)
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from . import units

# ------------------------------------------------------------------ results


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


# ------------------------------------------------------------------- schema


class ScenarioError(ValueError):
    """A scenario file with a problem; the message names the file and the key."""

    def __init__(self, path: str, key: str, problem: str):
        self.path = path
        self.key = key
        self.problem = problem
        super().__init__(f"{path}: {key}: {problem}")


@dataclass(frozen=True)
class Quantity:
    """A quantity of `dimension` within [lo, hi] (SI), shown in `unit`.
    vector=True accepts one value (used for all three axes) or a list of 3."""

    dimension: str
    lo: float
    hi: float
    unit: str
    vector: bool = False
    exclusive_lo: bool = False

    def contains(self, x: float) -> bool:
        return (x > self.lo if self.exclusive_lo else x >= self.lo) and x <= self.hi

    def describe(self) -> str:
        lo = units.to_unit(self.lo, self.dimension, self.unit)
        hi = units.to_unit(self.hi, self.dimension, self.unit)
        bracket = "(" if self.exclusive_lo else "["
        what = f"{bracket}{lo:g}, {hi:g}] {self.unit}"
        if self.vector:
            what += " (one value for all three axes, or a list of three)"
        return what


@dataclass(frozen=True)
class Choice:
    choices: tuple[str, ...]

    def describe(self) -> str:
        return "one of " + ", ".join(f"'{c}'" for c in self.choices)


@dataclass(frozen=True)
class Integer:
    lo: int
    hi: int

    def describe(self) -> str:
        return f"an integer in [{self.lo}, {self.hi}]"


@dataclass(frozen=True)
class Text:
    def describe(self) -> str:
        return "a string"


@dataclass(frozen=True)
class QuantityList:
    dimension: str
    lo: float
    hi: float
    unit: str
    min_len: int
    max_len: int

    def describe(self) -> str:
        lo = units.to_unit(self.lo, self.dimension, self.unit)
        hi = units.to_unit(self.hi, self.dimension, self.unit)
        return f"a list of {self.min_len} to {self.max_len} values in [{lo:g}, {hi:g}] {self.unit}"


@dataclass(frozen=True)
class CalibrationRef:
    """'none', 'perfect' or the path of a calibration file (*.toml)."""

    def describe(self) -> str:
        return "'none', 'perfect', or a calibration file 'NAME.toml' (relative to this scenario file)"


@dataclass(frozen=True)
class Misalignment:
    """One angle for all six off-diagonal entries of dC, or a 3x3 list with a zero diagonal."""

    dimension = "angle"  # (a class attribute, not a field)

    def describe(self) -> str:
        return "an angle in [-0.1, 0.1] rad for all six off-diagonal entries, or a 3x3 list with zeros on the diagonal"


DEG = units.DEG
ANGLE3 = QuantityList("angle", -90 * DEG, 90 * DEG, "deg", 3, 3)
AZIMUTH3 = QuantityList("angle", -360 * DEG, 360 * DEG, "deg", 3, 3)


def _triad_schema(rate_dim: str, rate_unit: str, bias_hi: float, walk_dim: str, walk_unit: str, lsb_dim: str, lsb_unit: str):
    return {
        "alpha": ANGLE3,
        "beta": AZIMUTH3,
        "model": Choice(("physical", "paper")),
        "bias": Quantity(rate_dim, -bias_hi, bias_hi, rate_unit, vector=True),
        "scale_factor": Quantity("ratio", -0.1, 0.1, "ppm", vector=True),
        "misalignment": Misalignment(),
        "noise": Quantity(rate_dim, 0.0, bias_hi, rate_unit, vector=True),
        "random_walk": Quantity(walk_dim, 0.0, 1.0, walk_unit, vector=True),
        "bias_instability": Quantity(rate_dim, 0.0, bias_hi, rate_unit, vector=True),
        "correlation_time": Quantity("time", 10.0, 30 * 86400.0, "s"),
        "lsb": Quantity(lsb_dim, 1e-15, 1.0, lsb_unit, exclusive_lo=False),
    }


SCHEMA: dict[str, Any] = {
    "": {
        "base": Text(),
        "name": Text(),
        "description": Text(),
        "duration": Quantity("time", 0.0, 30 * 86400.0, "h", exclusive_lo=True),
        "rate": Quantity("frequency", 1.0, 2000.0, "Hz"),
        "seed": Integer(0, 2**63 - 1),
    },
    "initial": {
        "latitude": Quantity("angle", -89.9 * DEG, 89.9 * DEG, "deg"),
        "longitude": Quantity("angle", -180 * DEG, 360 * DEG, "deg"),
        "height": Quantity("length", -1000.0, 10000.0, "m"),
        "roll": Quantity("angle", -180 * DEG, 180 * DEG, "deg"),
        "pitch": Quantity("angle", -89 * DEG, 89 * DEG, "deg"),
        "yaw": Quantity("angle", -360 * DEG, 360 * DEG, "deg"),
    },
    "trajectory": {
        "kind": Choice(("stationary", "ship", "moored", "motion")),
        "speed": Quantity("speed", 0.0, 30 * units.NMI / 3600.0, "kn"),
        "course": Quantity("angle", -360 * DEG, 360 * DEG, "deg"),
        "roll_amplitude": Quantity("angle", 0.0, 30 * DEG, "deg"),
        "roll_period": Quantity("time", 1.0, 600.0, "s"),
        "pitch_amplitude": Quantity("angle", 0.0, 15 * DEG, "deg"),
        "pitch_period": Quantity("time", 1.0, 600.0, "s"),
        "yaw_amplitude": Quantity("angle", 0.0, 30 * DEG, "deg"),
        "yaw_period": Quantity("time", 1.0, 600.0, "s"),
        "heave_amplitude": Quantity("length", 0.0, 10.0, "m"),
        "heave_period": Quantity("time", 1.0, 600.0, "s"),
        "surge_amplitude": Quantity("length", 0.0, 20.0, "m"),
        "surge_period": Quantity("time", 1.0, 600.0, "s"),
        "sway_amplitude": Quantity("length", 0.0, 20.0, "m"),
        "sway_period": Quantity("time", 1.0, 600.0, "s"),
        "motion_file": Text(),
    },
    "turntable": {
        "scheme": Choice(("none", "continuous", "reversing", "positions")),
        "rate": Quantity("rate", -60 * DEG, 60 * DEG, "deg/s"),
        "acceleration": Quantity("angular_acceleration", 0.0, 1000 * DEG, "deg/s^2", exclusive_lo=True),
        "turns_per_reversal": Integer(1, 1000),
        "positions": QuantityList("angle", -360 * DEG, 360 * DEG, "deg", 1, 8),
        "dwell": Quantity("time", 0.0, 86400.0, "s"),
        "encoder_bias": Quantity("angle", -1 * DEG, 1 * DEG, "arcmin"),
        "encoder_noise": Quantity("angle", 0.0, 1 * DEG, "arcsec"),
        "encoder_resolution": Quantity("angle", 0.0, 1 * DEG, "arcsec"),
        "encoder_delay": Quantity("time", -0.1, 0.1, "ms"),
    },
    "gyro": _triad_schema("rate", "deg/h", 1.0, "angle_random_walk", "deg/sqrt(h)", "angle", "arcsec"),
    "accel": _triad_schema("acceleration", "mGal", 100.0, "velocity_random_walk", "m/s/sqrt(h)", "speed", "m/s"),
    "navigation": {
        "vertical": Choice(("hold", "free")),
        "calibration": CalibrationRef(),
        "output_rate": Quantity("frequency", 0.001, 1000.0, "Hz"),
    },
    # The ranges are the core's (rins_status.c); the core checks them again.
    "alignment": {
        "mode": Choice(("self-align", "given")),
        "coarse_time": Quantity("time", 10.0, 3600.0, "min"),
        "fine_time": Quantity("time", 0.0, 86400.0, "min"),
        "fine_min_time": Quantity("time", 0.0, 86400.0, "min"),
        "heading_sigma_threshold": Quantity("angle", 0.0, 0.5, "arcmin"),
        "tilt_sigma_threshold": Quantity("angle", 0.0, 0.5, "arcsec"),
        "after": Choice(("free", "damped")),
        "filter_period": Quantity("time", 1e-3, 10.0, "s"),
        "measurement_period": Quantity("time", 1e-3, 600.0, "s"),
        "measurements": Choice(("velocity", "displacement", "both")),
        "velocity_sigma": Quantity("speed", 0.0, 100.0, "mm/s", exclusive_lo=True),
        "displacement_sigma": Quantity("length", 0.0, 1000.0, "m", exclusive_lo=True),
        "initial_tilt_sigma": Quantity("angle", 0.0, 0.5, "deg", exclusive_lo=True),
        "initial_heading_sigma": Quantity("angle", 0.0, 0.5, "deg", exclusive_lo=True),
        "gyro_random_walk": Quantity("angle_random_walk", 0.0, 1e-2, "deg/sqrt(h)", vector=True, exclusive_lo=True),
        "accel_random_walk": Quantity("velocity_random_walk", 0.0, 1.0, "m/s/sqrt(h)", vector=True, exclusive_lo=True),
        "gyro_bias_sigma": Quantity("rate", 0.0, 1.0, "deg/h", vector=True, exclusive_lo=True),
        "accel_bias_sigma": Quantity("acceleration", 0.0, 100.0, "mGal", vector=True, exclusive_lo=True),
        "gyro_bias_instability": Quantity("rate", 0.0, 1.0, "deg/h", vector=True),
        "accel_bias_instability": Quantity("acceleration", 0.0, 100.0, "mGal", vector=True),
        "correlation_time": Quantity("time", 1.0, 1e7, "h"),
    },
}

# ------------------------------------------------------------------ loading


def _check_quantity(spec: Quantity, value: Any, path: str, key: str) -> tuple[float, ...] | float:
    def one(v: Any) -> float:
        try:
            x = units.parse(v, spec.dimension)
        except units.UnitError as exc:
            raise ScenarioError(path, key, str(exc)) from None
        if not spec.contains(x):
            raise ScenarioError(path, key, f"{v!r} is out of range; allowed: {spec.describe()}")
        return x

    if spec.vector:
        if isinstance(value, list):
            if len(value) != 3:
                raise ScenarioError(path, key, f"expected 3 values, got {len(value)}; allowed: {spec.describe()}")
            return tuple(one(v) for v in value)
        x = one(value)
        return (x, x, x)
    if isinstance(value, list):
        raise ScenarioError(path, key, f"expected one value, got a list; allowed: {spec.describe()}")
    return one(value)


def _check(spec: Any, value: Any, path: str, key: str) -> Any:
    if isinstance(spec, Quantity):
        return _check_quantity(spec, value, path, key)
    if isinstance(spec, Choice):
        if value not in spec.choices:
            raise ScenarioError(path, key, f"{value!r} is not allowed; allowed: {spec.describe()}")
        return value
    if isinstance(spec, Integer):
        if isinstance(value, bool) or not isinstance(value, int) or not spec.lo <= value <= spec.hi:
            raise ScenarioError(path, key, f"{value!r} is not allowed; allowed: {spec.describe()}")
        return value
    if isinstance(spec, Text):
        if not isinstance(value, str):
            raise ScenarioError(path, key, f"{value!r} is not allowed; allowed: {spec.describe()}")
        return value
    if isinstance(spec, QuantityList):
        if not isinstance(value, list) or not spec.min_len <= len(value) <= spec.max_len:
            raise ScenarioError(path, key, f"{value!r} is not allowed; allowed: {spec.describe()}")
        inner = Quantity(spec.dimension, spec.lo, spec.hi, spec.unit)
        return tuple(_check_quantity(inner, v, path, f"{key}[{i}]") for i, v in enumerate(value))
    if isinstance(spec, CalibrationRef):
        if not isinstance(value, str) or not (value in ("none", "perfect") or value.endswith(".toml")):
            raise ScenarioError(path, key, f"{value!r} is not allowed; allowed: {spec.describe()}")
        return value
    if isinstance(spec, Misalignment):
        inner = Quantity("angle", -0.1, 0.1, "arcsec")
        if isinstance(value, list):
            if len(value) != 3 or any(not isinstance(row, list) or len(row) != 3 for row in value):
                raise ScenarioError(path, key, f"expected a 3x3 list; allowed: {spec.describe()}")
            rows = []
            for i, row in enumerate(value):
                r = []
                for j, v in enumerate(row):
                    x = _check_quantity(inner, v, path, f"{key}[{i}][{j}]")
                    if i == j and x != 0.0:
                        raise ScenarioError(path, f"{key}[{i}][{j}]", "the diagonal belongs to scale_factor; must be 0")
                    r.append(x)
                rows.append(tuple(r))
            return tuple(rows)
        x = _check_quantity(inner, value, path, key)
        return tuple(tuple(0.0 if i == j else x for j in range(3)) for i in range(3))
    raise AssertionError(spec)


def check_value(spec: Any, value: Any, path: str, key: str) -> Any:
    """A raw TOML value checked against a schema entry (Quantity, Choice, ...):
    the SI value, or ScenarioError naming the file and the key."""
    return _check(spec, value, path, key)


def read_toml(path: Path, kind: str = "scenario") -> dict[str, Any]:
    """A TOML file's contents, or ScenarioError for a missing or malformed
    file; `kind` names the file in the message ("design", "calibration plan")."""
    return _read_toml(path, kind)


_UTF8_BOM = b"\xef\xbb\xbf"


def _read_toml(path: Path, kind: str = "scenario") -> dict[str, Any]:
    """The TOML document of a file.  A UTF-8 byte-order mark (what some Windows
    editors write) is accepted: the rest is still UTF-8 text."""
    if path.is_dir():
        raise ScenarioError(str(path), "(file)", f"is a folder, not a {kind} file")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(str(path), "(file)", f"no such {kind} file") from None
    except OSError as exc:
        raise ScenarioError(str(path), "(file)", f"cannot be read: {exc.strerror}") from None
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM):]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ScenarioError(str(path), "(encoding)",
                            f"not UTF-8 text: byte 0x{data[exc.start]:02x} on line {line}; save the file as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "(syntax)", f"not valid TOML: {exc}") from None


def _merged_raw(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, tuple[Any, str]]:
    """Flat {"section.key": (value, file)} with a base file's values overridden."""
    if path.resolve() in seen:
        raise ScenarioError(str(path), "base", "base files form a cycle")
    doc = _read_toml(path)
    flat: dict[str, tuple[Any, str]] = {}
    base = doc.get("base")
    if base is not None:
        if not isinstance(base, str):
            raise ScenarioError(str(path), "base", "must be a file name relative to this file")
        flat.update(_merged_raw(path.parent / base, seen + (path.resolve(),)))
    for key, value in doc.items():
        if isinstance(value, dict):
            if key not in SCHEMA or key == "":
                raise ScenarioError(str(path), key, f"unknown section; allowed: {', '.join(s for s in SCHEMA if s)}")
            for sub, subvalue in value.items():
                if sub not in SCHEMA[key]:
                    raise ScenarioError(
                        str(path), f"{key}.{sub}", f"unknown key; allowed in [{key}]: {', '.join(SCHEMA[key])}"
                    )
                flat[f"{key}.{sub}"] = (subvalue, str(path))
        else:
            if key not in SCHEMA[""]:
                raise ScenarioError(
                    str(path), key, f"unknown key; allowed at top level: {', '.join(SCHEMA[''])} and sections {', '.join(s for s in SCHEMA if s)}"
                )
            if key != "base":
                flat[key] = (value, str(path))
    return flat


# A dataclass field is named after its key, with the SI unit of the key's
# dimension as a suffix when the plain name is not a field (rate ->
# rate_rad_s, coarse_time -> coarse_time_s): the field map is derived from
# the schema, checked at import against the dataclasses.
_FIELD_SUFFIX = {"angle": "_rad", "time": "_s", "length": "_m", "speed": "_mps", "rate": "_rad_s",
                 "angular_acceleration": "_rad_s2", "frequency": "_hz"}


def _field_map(section: str, cls) -> dict[str, str]:
    names = {f.name for f in fields(cls)}
    out = {}
    for key, spec in SCHEMA[section].items():
        name = key if key in names else key + _FIELD_SUFFIX.get(getattr(spec, "dimension", ""), "")
        if name not in names:
            raise AssertionError(f"schema key [{section}] {key} has no field in {cls.__name__} (looked for {name})")
        out[key] = name
    return out


_SECTION_FIELDS = {
    "initial": _field_map("initial", InitialState),
    "trajectory": _field_map("trajectory", TrajectoryConfig),
    "turntable": _field_map("turntable", TurntableConfig),
    "triad": _field_map("gyro", TriadConfig),
    "navigation": _field_map("navigation", NavigationConfig),
    "alignment": _field_map("alignment", AlignmentConfig),
}
assert _field_map("accel", TriadConfig) == _SECTION_FIELDS["triad"]


def load(path: str | Path, overrides: dict[str, tuple[Any, str]] | None = None) -> Scenario:
    """Reads and validates a scenario file; raises ScenarioError on the first problem.
    overrides: {"section.key": (raw TOML value, file that gives it)} over the
    file's own (as a file with `base = path` would), checked the same way."""
    path = Path(path)
    flat = _merged_raw(path)
    for dotted, (raw, origin) in (overrides or {}).items():
        section, _, key = dotted.rpartition(".")
        if section not in SCHEMA or key not in SCHEMA[section]:
            raise ScenarioError(origin, dotted, "unknown scenario key")
        flat[dotted] = (raw, origin)
    values: dict[str, dict[str, Any]] = {section: {} for section in SCHEMA}
    for dotted, (raw, origin) in flat.items():
        section, _, key = dotted.rpartition(".")
        values[section][key] = _check(SCHEMA[section][key], raw, origin, dotted)

    top = values[""]
    scenario = Scenario(
        name=top.get("name", path.stem),
        description=top.get("description", ""),
        path=str(path),
        duration_s=top.get("duration", Scenario.duration_s),
        rate_hz=top.get("rate", Scenario.rate_hz),
        seed=top.get("seed", Scenario.seed),
        initial=InitialState(**{_SECTION_FIELDS["initial"][k]: v for k, v in values["initial"].items()}),
        trajectory=TrajectoryConfig(**{_SECTION_FIELDS["trajectory"][k]: v for k, v in values["trajectory"].items()}),
        turntable=TurntableConfig(**{_SECTION_FIELDS["turntable"][k]: v for k, v in values["turntable"].items()}),
        gyro=TriadConfig(**{_SECTION_FIELDS["triad"][k]: v for k, v in values["gyro"].items()}),
        accel=TriadConfig(**{"lsb": 1e-9, **{_SECTION_FIELDS["triad"][k]: v for k, v in values["accel"].items()}}),
        navigation=NavigationConfig(**{_SECTION_FIELDS["navigation"][k]: v for k, v in values["navigation"].items()}),
        alignment=(AlignmentConfig(**{_SECTION_FIELDS["alignment"][k]: v for k, v in values["alignment"].items()})
                   if values["alignment"] else None),
    )
    scenario = _with_calibration_file(scenario, flat)
    scenario = _with_motion_file(scenario, flat)
    _check_consistency(scenario, path, flat)
    return scenario


def _with_motion_file(s: Scenario, flat: dict[str, tuple[Any, str]]) -> Scenario:
    """Reads the segments of `trajectory.motion_file`, relative to the file that names it."""
    if s.trajectory.kind != "motion" or "trajectory.motion_file" not in flat:
        return s
    from .motion import read_motion_file  # local: the file format lives with the motion

    origin = flat["trajectory.motion_file"][1]
    segments = read_motion_file(Path(origin).parent / s.trajectory.motion_file, s.step_s, s.initial.pitch_rad,
                                s.trajectory.speed_mps)
    return replace(s, trajectory=replace(s.trajectory, segments=segments))


def _with_calibration_file(s: Scenario, flat: dict[str, tuple[Any, str]]) -> Scenario:
    """Reads the calibration file `navigation.calibration` names, relative to
    the file that names it, and checks that its lsb are the scenario's."""
    name = s.navigation.calibration
    if name in ("none", "perfect"):
        return s
    from ..calib import calfile  # local: the file format lives with the calibration

    origin = flat["navigation.calibration"][1]
    cal_path = Path(origin).parent / name
    key = "navigation.calibration"
    try:
        cal = calfile.read(cal_path)
    except ScenarioError as exc:
        raise ScenarioError(origin, key, str(exc)) from None
    for triad_name, triad in (("gyro", s.gyro), ("accel", s.accel)):
        lsb = getattr(cal, triad_name).lsb
        if abs(lsb - triad.lsb) > 1e-12 * triad.lsb:
            raise ScenarioError(origin, key, f"{cal_path}: {triad_name}.lsb {lsb:.6g} differs from the scenario's "
                                f"{triad_name}.lsb {triad.lsb:.6g}: the counts would be misread")
    return replace(s, navigation=replace(s.navigation, calibration_file=cal))


def _check_consistency(s: Scenario, path: Path, flat: dict[str, tuple[Any, str]]) -> None:
    """Rules that tie fields together."""

    def origin(key: str) -> str:
        return flat.get(key, (None, str(path)))[1]

    step = s.step_s
    if not abs(s.turntable.encoder_delay_s) < step:
        raise ScenarioError(origin("turntable.encoder_delay"), "turntable.encoder_delay", f"must lie within (-{step * 1e3:g}, {step * 1e3:g}) ms, one IMU step")
    if s.navigation.output_rate_hz > s.rate_hz:
        raise ScenarioError(origin("navigation.output_rate"), "navigation.output_rate", f"must not exceed the IMU rate {s.rate_hz:g} Hz")
    ratio = s.rate_hz / s.navigation.output_rate_hz
    if abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(origin("navigation.output_rate"), "navigation.output_rate", f"must divide the IMU rate {s.rate_hz:g} Hz into whole steps")
    if s.turntable.scheme in ("continuous", "reversing") and s.turntable.rate_rad_s == 0.0:
        raise ScenarioError(origin("turntable.rate"), "turntable.rate", "must be non-zero for a rotating scheme")
    for name, triad in (("gyro", s.gyro), ("accel", s.accel)):
        gm_update_s = 1.0
        if any(b > 0 for b in triad.bias_instability) and triad.correlation_time_s < 10 * gm_update_s:
            raise ScenarioError(origin(f"{name}.correlation_time"), f"{name}.correlation_time", "must be >= 10 s (the Gauss-Markov process is updated at 1 Hz)")
    from .. import core  # local: the limit is the core's own constant
    from .installation import condition_number, measurement_matrix  # local: avoid an import cycle

    limit = core.condition_limit()
    for name, triad in (("gyro", s.gyro), ("accel", s.accel)):
        try:
            kappa = condition_number(measurement_matrix(triad.alpha_rad, triad.beta_rad, triad.model))
        except ValueError:
            kappa = math.inf
        if not kappa <= limit:
            raise ScenarioError(origin(f"{name}.alpha"), f"{name}.alpha/beta", f"installation is near-singular: condition number {kappa:.3g} > {limit:g} (axes nearly coplanar)")
    if s.duration_s * s.rate_hz < 1:
        problem = duration_problem(s.duration_s, s.rate_hz)
        assert problem is not None  # duration_problem reports any run shorter than one step
        raise ScenarioError(origin("duration"), "duration", problem)
    _check_trajectory_keys(s, flat, origin)
    if s.alignment is not None:
        _check_alignment(s, s.alignment, origin)
    check_duration(s, origin("duration"))


_OSCILLATION = ("roll_amplitude", "roll_period", "pitch_amplitude", "pitch_period", "yaw_amplitude", "yaw_period",
                "heave_amplitude", "heave_period")
# The trajectory keys that belong to some kinds only (any other key applies to every kind).
_KIND_KEYS = {
    "speed": ("ship", "motion"),
    "course": ("ship",),
    **{k: ("moored",) for k in ("surge_amplitude", "surge_period", "sway_amplitude", "sway_period")},
    **{k: ("ship", "moored") for k in _OSCILLATION},
    "motion_file": ("motion",),
}


def _check_trajectory_keys(s: Scenario, flat: dict[str, tuple[Any, str]], origin: Callable[[str], str]) -> None:
    """Keys that belong to one trajectory kind are an error with another."""
    for key, kinds in _KIND_KEYS.items():
        dotted = f"trajectory.{key}"
        if dotted in flat and s.trajectory.kind not in kinds:
            raise ScenarioError(origin(dotted), dotted,
                                f"applies to kind = {' or '.join(repr(k) for k in kinds)} only "
                                f"(this trajectory is '{s.trajectory.kind}')")
    if s.trajectory.kind == "motion":
        if not s.trajectory.motion_file:
            raise ScenarioError(origin("trajectory.kind"), "trajectory.motion_file",
                                "kind = 'motion' needs a motion file, e.g. motion_file = \"turns.csv\" "
                                "(relative to the scenario file; docs/outputs.md)")


def check_duration(s: Scenario, where: str | None = None) -> None:
    """The run fits its trajectory (a motion file's segments cover it) and
    holds a self-alignment's coarse phase; ScenarioError otherwise.  Called
    again when --duration replaces the scenario's duration."""
    a = s.alignment
    if a is not None and a.mode == "self-align" and s.duration_s < a.coarse_time_s:
        raise ScenarioError(where or s.path, "duration",
                            f"{s.duration_s:g} s is shorter than the coarse alignment ({a.coarse_time_s / 60:g} min)")
    if s.trajectory.kind != "motion":
        return
    from .motion import total_duration_s

    covered = total_duration_s(s.trajectory.segments)
    if s.duration_s > covered + 1e-9:
        raise ScenarioError(where or s.path, "duration", f"{s.duration_s:g} s runs past the motion file's "
                            f"{covered:g} s ({s.trajectory.motion_file}): add segments or shorten the run")


def _whole_multiple(period: float, unit: float) -> bool:
    k = period / unit
    return round(k) >= 1 and abs(k - round(k)) <= 1e-9 * round(k)


def _check_alignment(s: Scenario, a: AlignmentConfig, origin: Callable[[str], str]) -> None:
    """The [alignment] table `a` of scenario `s` against its other fields."""
    if a.fine_min_time_s > a.fine_time_s:
        raise ScenarioError(origin("alignment.fine_min_time"), "alignment.fine_min_time",
                            f"must not exceed alignment.fine_time ({a.fine_time_s / 60:g} min)")
    if not _whole_multiple(a.filter_period_s, s.step_s):
        raise ScenarioError(origin("alignment.filter_period"), "alignment.filter_period",
                            f"must be a whole number of IMU steps ({s.step_s * 1e3:g} ms)")
    if not (a.measurement_period_s >= a.filter_period_s and _whole_multiple(a.measurement_period_s, a.filter_period_s)):
        raise ScenarioError(origin("alignment.measurement_period"), "alignment.measurement_period",
                            f"must be a whole number of filter periods ({a.filter_period_s:g} s)")
    if a.mode == "self-align" and s.trajectory.kind not in ("stationary", "moored"):
        raise ScenarioError(origin("alignment.mode"), "alignment.mode",
                            "self-alignment needs a base with no net motion: trajectory kind 'stationary' or 'moored'")


def duration_problem(duration_s: float, rate_hz: float, unit: str = "h") -> str | None:
    """What is wrong with a run length at an IMU rate (the range allowed in
    scenario files, and at least one step), or None; ranges shown in `unit`."""
    spec = replace(SCHEMA[""]["duration"], unit=unit)
    if not spec.contains(duration_s):
        return f"out of range; allowed: {spec.describe()}"
    if duration_s * rate_hz < 1:
        return f"shorter than one IMU step ({1e3 / rate_hz:g} ms at {rate_hz:g} Hz)"
    return None
