"""Calibration plans: TOML files under scenarios/calibration/, validated like scenarios.

A plan says what the lab turntable does (a multi-position static sequence and
rate tests), what the table's errors are (1-sigma specification: each
simulated run draws its own realisation, unknown to the estimator), and which
IMU is on it: the drawing (installation angles, lsb, noise) comes from a
scenario file, the simulated truth from spreads about it.  Units as in
scenarios ("deg", "deg/s", "s", "arcsec", "ppm"); SI inside.

    name = "19-position"
    rate = "100 Hz"
    [lab]      latitude, height, gravity_sigma
    [table]    move_rate, move_acceleration, settle, levelling, azimuth,
               outer_zero, orthogonality, positioning, rate_error
    [static]   dwell, positions = [["outer", "inner"], ...]
    [[rate_test]] axis = "inner" | "outer", outer, inner, rates = [...], turns
    [imu]      scenario = "../paper/scheme3.toml"
    [imu.gyro] installation, scale_factor, asymmetry, bias, g_sensitivity
    [imu.accel] installation, scale_factor, asymmetry, bias
    [estimator] asymmetry = true, g_sensitivity = false

Table geometry (labtable.py): the outer axis is horizontal, nominally
pointing north; the inner axis is perpendicular to it and carries the IMU
with its s_z along the inner axis; at (outer, inner) = (0, 0) the s-frame is
the local ENU frame.  Loading stops at the first problem with a ScenarioError
naming the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import scenario as sc
from . import units

DEG = units.DEG


@dataclass(frozen=True)
class TableSpec:
    """The two-axis lab table: motion limits and 1-sigma errors (SI)."""

    move_rate_rad_s: float = 60.0 * DEG
    move_acceleration_rad_s2: float = 60.0 * DEG
    settle_s: float = 1.0
    levelling_rad: float = 0.0  # outer axis tilted from horizontal (about east)
    azimuth_rad: float = 0.0  # outer axis turned from north (about up)
    outer_zero_rad: float = 0.0  # outer encoder zero (tilts the inner plate about the outer axis)
    orthogonality_rad: float = 0.0  # inner axis not perpendicular to the outer one
    positioning_rad: float = 0.0  # per position and axis, random
    rate_error: float = 0.0  # relative error of a commanded rate (ratio)


@dataclass(frozen=True)
class TriadTruthSpec:
    """1-sigma spreads of the simulated truth about the drawing (SI)."""

    installation_rad: float = 0.0  # each alpha_i, beta_i
    scale_factor: float = 0.0
    asymmetry: float = 0.0
    bias: float = 0.0
    g_sensitivity: float = 0.0  # gyros only: rad/s per m/s^2, each of the nine entries


@dataclass(frozen=True)
class RateTest:
    """Constant-rate turns of one table axis with the other held."""

    axis: str  # "inner" | "outer"
    outer_rad: float
    inner_rad: float
    rates_rad_s: tuple[float, ...]
    turns: int = 1


@dataclass(frozen=True)
class CalibrationPlan:
    name: str = "unnamed"
    description: str = ""
    reference: str = ""
    path: str = ""
    seed: int = 1
    rate_hz: float = 100.0
    latitude_rad: float = 30.0 * DEG
    height_m: float = 0.0
    gravity_sigma: float = 0.0
    table: TableSpec = field(default_factory=TableSpec)
    dwell_s: float = 10.0
    positions_rad: tuple[tuple[float, float], ...] = ()
    rate_tests: tuple[RateTest, ...] = ()
    imu: sc.Scenario = field(default_factory=sc.Scenario)  # the drawing: installation, lsb, noise
    imu_scenario_path: str = ""
    gyro_truth: TriadTruthSpec = field(default_factory=TriadTruthSpec)
    accel_truth: TriadTruthSpec = field(default_factory=TriadTruthSpec)
    estimate_asymmetry: bool = True
    estimate_g_sensitivity: bool = False

    @property
    def step_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class Flag:
    def describe(self) -> str:
        return "true or false"


ANGLE = sc.Quantity("angle", -360 * DEG, 360 * DEG, "deg")
SMALL_ANGLE = sc.Quantity("angle", 0.0, 1 * DEG, "arcsec")

SCHEMA: dict[str, dict[str, Any]] = {
    "": {
        "name": sc.Text(),
        "description": sc.Text(),
        "reference": sc.Text(),
        "seed": sc.Integer(0, 2**63 - 1),
        "rate": sc.Quantity("frequency", 1.0, 2000.0, "Hz"),
    },
    "lab": {
        "latitude": sc.Quantity("angle", -89.9 * DEG, 89.9 * DEG, "deg"),
        "height": sc.Quantity("length", -1000.0, 10000.0, "m"),
        "gravity_sigma": sc.Quantity("acceleration", 0.0, 1.0, "mGal"),
    },
    "table": {
        "move_rate": sc.Quantity("rate", 0.0, 1000 * DEG, "deg/s", exclusive_lo=True),
        "move_acceleration": sc.Quantity("angular_acceleration", 0.0, 10000 * DEG, "deg/s^2", exclusive_lo=True),
        "settle": sc.Quantity("time", 0.0, 600.0, "s"),
        "levelling": SMALL_ANGLE,
        "azimuth": SMALL_ANGLE,
        "outer_zero": SMALL_ANGLE,
        "orthogonality": SMALL_ANGLE,
        "positioning": SMALL_ANGLE,
        "rate_error": sc.Quantity("ratio", 0.0, 0.01, "ppm"),
    },
    "static": {
        "dwell": sc.Quantity("time", 0.0, 86400.0, "s", exclusive_lo=True),
        "positions": None,  # list of [outer, inner] pairs, checked below
    },
    "rate_test": {
        "axis": sc.Choice(("inner", "outer")),
        "outer": ANGLE,
        "inner": ANGLE,
        "rates": sc.QuantityList("rate", -1000 * DEG, 1000 * DEG, "deg/s", 1, 16),
        "turns": sc.Integer(1, 100),
    },
    "imu": {"scenario": sc.Text()},
    "imu.gyro": {
        "installation": sc.Quantity("angle", 0.0, 1 * DEG, "arcmin"),
        "scale_factor": sc.Quantity("ratio", 0.0, 0.01, "ppm"),
        "asymmetry": sc.Quantity("ratio", 0.0, 0.01, "ppm"),
        "bias": sc.Quantity("rate", 0.0, 10 * DEG / 3600, "deg/h"),
        "g_sensitivity": sc.Quantity("g_sensitivity", 0.0, 10 * DEG / 3600 / units.G0, "deg/h/g"),
    },
    "imu.accel": {
        "installation": sc.Quantity("angle", 0.0, 1 * DEG, "arcmin"),
        "scale_factor": sc.Quantity("ratio", 0.0, 0.01, "ppm"),
        "asymmetry": sc.Quantity("ratio", 0.0, 0.01, "ppm"),
        "bias": sc.Quantity("acceleration", 0.0, 0.1, "mGal"),
    },
    "estimator": {"asymmetry": Flag(), "g_sensitivity": Flag()},
}

_FIELDS = {
    "table": {
        "move_rate": "move_rate_rad_s",
        "move_acceleration": "move_acceleration_rad_s2",
        "settle": "settle_s",
        "levelling": "levelling_rad",
        "azimuth": "azimuth_rad",
        "outer_zero": "outer_zero_rad",
        "orthogonality": "orthogonality_rad",
        "positioning": "positioning_rad",
        "rate_error": "rate_error",
    },
    "truth": {
        "installation": "installation_rad",
        "scale_factor": "scale_factor",
        "asymmetry": "asymmetry",
        "bias": "bias",
        "g_sensitivity": "g_sensitivity",
    },
}


def _section(doc: dict[str, Any], name: str, path: str) -> dict[str, Any]:
    """Checked values of one section (dotted names for nested tables)."""
    raw: Any = doc
    for part in name.split("."):
        raw = raw.get(part, {}) if isinstance(raw, dict) else {}
    if not isinstance(raw, dict):
        raise sc.ScenarioError(path, name, "must be a table")
    spec = SCHEMA[name]
    out: dict[str, Any] = {}
    for key, value in raw.items():
        if name == "imu" and key in ("gyro", "accel") and isinstance(value, dict):
            continue  # the nested [imu.gyro] / [imu.accel] tables
        if key not in spec:
            raise sc.ScenarioError(path, f"{name}.{key}" if name else key,
                                   f"unknown key; allowed: {', '.join(spec) if spec else '(none)'}")
        if spec[key] is None:
            out[key] = value
        elif isinstance(spec[key], Flag):
            if not isinstance(value, bool):
                raise sc.ScenarioError(path, f"{name}.{key}", f"{value!r} is not allowed; allowed: true or false")
            out[key] = value
        else:
            out[key] = sc.check_value(spec[key], value, path, f"{name}.{key}" if name else key)
    return out


def _positions(raw: Any, path: str) -> tuple[tuple[float, float], ...]:
    key = "static.positions"
    if not isinstance(raw, list) or not raw:
        raise sc.ScenarioError(path, key,
                               "expected a list of [outer, inner] angle pairs, e.g. [[\"0 deg\", \"90 deg\"]]")
    pairs = []
    for i, pair in enumerate(raw):
        if not isinstance(pair, list) or len(pair) != 2:
            raise sc.ScenarioError(path, f"{key}[{i}]",
                                   f"{pair!r}: expected [outer, inner], e.g. [\"0 deg\", \"90 deg\"]")
        pairs.append(tuple(sc.check_value(ANGLE, v, path, f"{key}[{i}][{j}]") for j, v in enumerate(pair)))
    return tuple(pairs)  # type: ignore[return-value]


def load(path: str | Path) -> CalibrationPlan:
    """Reads and validates a calibration plan; raises ScenarioError on the first problem."""
    path = Path(path)
    p = str(path)
    doc = sc.read_toml(path, "calibration plan")
    known = {"lab", "table", "static", "rate_test", "imu", "estimator"}
    for key, value in doc.items():
        if isinstance(value, (dict, list)) and key not in known:
            raise sc.ScenarioError(p, key, f"unknown section; allowed: {', '.join(sorted(known))}")
        if not isinstance(value, (dict, list)) and key not in SCHEMA[""]:
            raise sc.ScenarioError(p, key, f"unknown key; allowed at top level: {', '.join(SCHEMA[''])}")
    top = {k: sc.check_value(SCHEMA[""][k], v, p, k) for k, v in doc.items() if k in SCHEMA[""]}
    rate_hz = top.get("rate", 100.0)
    lab = _section(doc, "lab", p)
    table = _section(doc, "table", p)
    static = _section(doc, "static", p)
    if "positions" not in static:
        raise sc.ScenarioError(p, "static.positions", "missing: a plan needs its static positions")
    positions = _positions(static["positions"], p)
    rate_tests = []
    raw_rates = doc.get("rate_test", [])
    if not isinstance(raw_rates, list):
        raise sc.ScenarioError(p, "rate_test", "expected [[rate_test]] tables")
    for i, entry in enumerate(raw_rates):
        if not isinstance(entry, dict):
            raise sc.ScenarioError(p, f"rate_test[{i}]", "expected a [[rate_test]] table")
        values = _section({"rate_test": entry}, "rate_test", p)
        for needed in ("axis", "rates"):
            if needed not in values:
                raise sc.ScenarioError(p, f"rate_test[{i}].{needed}", "missing")
        if any(r == 0.0 for r in values["rates"]):
            raise sc.ScenarioError(p, f"rate_test[{i}].rates", "a rate test needs non-zero rates")
        rate_tests.append(RateTest(values["axis"], values.get("outer", 0.0), values.get("inner", 0.0),
                                   tuple(values["rates"]), values.get("turns", 1)))
    imu = _section(doc, "imu", p)
    if "scenario" not in imu:
        raise sc.ScenarioError(p, "imu.scenario",
                               "missing: the scenario file giving the IMU's drawing (installation, lsb, noise)")
    imu_path = path.parent / imu["scenario"]
    try:
        drawing = sc.load(imu_path)
    except sc.ScenarioError as exc:
        raise sc.ScenarioError(p, "imu.scenario", str(exc)) from None
    gyro = _section(doc, "imu.gyro", p)
    accel = _section(doc, "imu.accel", p)
    estimator = _section(doc, "estimator", p)
    plan = CalibrationPlan(
        name=top.get("name", path.stem),
        description=top.get("description", ""),
        reference=top.get("reference", ""),
        path=p,
        seed=top.get("seed", 1),
        rate_hz=rate_hz,
        latitude_rad=lab.get("latitude", CalibrationPlan.latitude_rad),
        height_m=lab.get("height", 0.0),
        gravity_sigma=lab.get("gravity_sigma", 0.0),
        table=TableSpec(**{_FIELDS["table"][k]: v for k, v in table.items()}),
        dwell_s=static.get("dwell", CalibrationPlan.dwell_s),
        positions_rad=positions,
        rate_tests=tuple(rate_tests),
        imu=drawing,
        imu_scenario_path=str(imu_path),
        gyro_truth=TriadTruthSpec(**{_FIELDS["truth"][k]: v for k, v in gyro.items()}),
        accel_truth=TriadTruthSpec(**{_FIELDS["truth"][k]: v for k, v in accel.items()}),
        estimate_asymmetry=estimator.get("asymmetry", True),
        estimate_g_sensitivity=estimator.get("g_sensitivity", False),
    )
    if abs(plan.imu.rate_hz - plan.rate_hz) > 1e-9:
        raise sc.ScenarioError(p, "rate", f"must equal the IMU scenario's rate {plan.imu.rate_hz:g} Hz")
    if plan.estimate_g_sensitivity and not plan.rate_tests:
        raise sc.ScenarioError(p, "estimator.g_sensitivity",
                               "needs rate tests (statics alone cannot tell it from the scale factors)")
    if not math.isfinite(plan.dwell_s * plan.rate_hz) or plan.dwell_s * plan.rate_hz < 2:
        raise sc.ScenarioError(p, "static.dwell", "shorter than two IMU samples")
    return plan
