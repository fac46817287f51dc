"""What a scenario file may hold: each key's kind of value and its allowed
range (SCHEMA), and the check of one raw TOML value against its entry
(check_value: the SI value, or a ScenarioError naming the file, the key and
what is allowed)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import units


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


def _triad_schema(rate_dim: str, rate_unit: str, bias_hi: float, walk_dim: str, walk_unit: str, lsb_dim: str,
                  lsb_unit: str):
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

# --------------------------------------------------------------- checking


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
