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

One job a module: model (the dataclasses, SI), schema (each key's allowed
values, and the check of one value), load (a file to a Scenario), checks (the
rules that tie fields together).  Import them from here: rins.sim.scenario.
"""

from __future__ import annotations

from .checks import check_duration, duration_problem
from .load import load, read_toml
from .model import (
    ORTHOGONAL_ALPHA_RAD,
    ORTHOGONAL_BETA_RAD,
    ZERO3,
    AlignmentConfig,
    InitialState,
    NavigationConfig,
    Scenario,
    TrajectoryConfig,
    TriadConfig,
    TurntableConfig,
    Vector3,
    vector3,
)
from .schema import (
    ANGLE3,
    AZIMUTH3,
    DEG,
    SCHEMA,
    CalibrationRef,
    Choice,
    Integer,
    Misalignment,
    Quantity,
    QuantityList,
    ScenarioError,
    Text,
    check_value,
)

__all__ = [
    "ANGLE3", "AZIMUTH3", "DEG", "ORTHOGONAL_ALPHA_RAD", "ORTHOGONAL_BETA_RAD", "SCHEMA", "ZERO3", "AlignmentConfig",
    "CalibrationRef", "Choice", "InitialState", "Integer", "Misalignment", "NavigationConfig", "Quantity",
    "QuantityList", "Scenario", "ScenarioError", "Text", "TrajectoryConfig", "TriadConfig", "TurntableConfig",
    "Vector3", "check_duration", "check_value", "duration_problem", "load", "read_toml", "vector3",
]
