"""Design studies (`rins sweep`): installation angles x rotation schemes x
error sets, each point a full SIL run of a base scenario.

A design file (TOML, units as in scenarios; docs/sweeps.md):

    name = "angles-lhs"
    base = "../paper/scheme3.toml"   # the scenario every point starts from
    duration = "24 h"                # optional: else the base's
    seeds = 1                        # noise seeds per point: base seed, +1, ...
    triads = "both"                  # the triads that take the angles: both | accel | gyro

    [design]
    kind = "lhs"                     # grid | random | lhs
    points = 20                      # random, lhs: how many angle sets
    seed = 1                         # random, lhs: the design's own seed

    [angles]                         # alpha1..3, beta1..3 (the paper's, per sensor axis)
    alpha1 = "45 deg"                          # fixed
    alpha2 = ["30 deg", "60 deg"]              # grid: levels
    beta1 = { min = "0 deg", max = "90 deg" }  # random, lhs: a range

    [rotation.continuous]            # named rotation schemes: [turntable] keys
    scheme = "continuous"
    rate = "6 deg/s"

    [errors.paper]                   # named error sets: [gyro], [accel] error keys,
    [errors.drift-x2]                # turntable encoder keys, over the base's
    gyro.bias = "0.02 deg/h"

The points are every angle set x every rotation scheme x every error set x
every seed, in that order (the angle set varies slowest); replicate r of
every point has the seed base + r (common random numbers: points differ by
their design, not by their noise).  A point whose installation is
near-singular is invalid: listed and reported, not run.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..batch.runs import RunSpec
from ..sim import scenario as sc
from ..sim import units

ANGLE_NAMES = ("alpha1", "alpha2", "alpha3", "beta1", "beta2", "beta3")
KINDS = ("grid", "random", "lhs")
TRIADS = ("both", "accel", "gyro")
MAX_POINTS = 1_000_000
BASE_NAME = "base"  # the rotation scheme or error set of the base scenario, when the design names none
TRIAD_ERROR_KEYS = ("bias", "scale_factor", "misalignment", "noise", "random_walk", "bias_instability",
                    "correlation_time")
TURNTABLE_ERROR_KEYS = ("encoder_bias", "encoder_noise", "encoder_resolution", "encoder_delay")
TOP_KEYS = ("name", "description", "base", "duration", "seeds", "triads")
SECTIONS = ("design", "angles", "rotation", "errors")
VARIANT = "sweep"


@dataclass(frozen=True)
class Angle:
    """An angle as the scenario gets it (`raw`, a quantity string: a level
    as the design wrote it, a drawn value in degrees) and in degrees for the
    table (to 12 digits when the design wrote it, so "15 deg" shows as 15)."""

    deg: float
    raw: str


@dataclass(frozen=True)
class AngleFactor:
    """One angle: fixed, levels (grid) or a range in degrees (random, lhs)."""

    fixed: Angle | None = None
    levels: tuple[Angle, ...] = ()
    range_deg: tuple[float, float] | None = None


@dataclass
class Design:
    path: Path
    name: str
    description: str
    base: Path
    duration: str | None
    seeds: int
    triads: str
    kind: str
    points: int
    seed: int
    angles: dict[str, AngleFactor]
    rotations: dict[str, dict[str, Any]]  # name -> {"turntable.KEY": raw}
    errors: dict[str, dict[str, Any]]  # name -> {"gyro.bias": raw, ...}


@dataclass
class Point:
    index: int
    angles_deg: dict[str, float]  # the six angles as the scenario has them
    rotation: str
    errors: str
    replicate: int
    seed: int
    spec: RunSpec | None = None  # None: invalid
    invalid: str = ""  # why it cannot run

    @property
    def key(self) -> str:
        return self.spec.key if self.spec is not None else ""


def _error(design: Path, key: str, problem: str) -> sc.ScenarioError:
    return sc.ScenarioError(str(design), key, problem)


def _angle_spec(name: str) -> sc.Quantity:
    whole = sc.SCHEMA["gyro"]["alpha" if name.startswith("alpha") else "beta"]
    return sc.Quantity(whole.dimension, whole.lo, whole.hi, whole.unit)


def _deg(path: Path, spec: sc.Quantity, raw: Any, key: str) -> float:
    return sc.check_value(spec, raw, str(path), key) / units.DEG


def _angle(path: Path, spec: sc.Quantity, raw: Any, key: str) -> Angle:
    return Angle(float(f"{_deg(path, spec, raw, key):.12g}"), raw)


def _angle_factor(path: Path, kind: str, name: str, raw: Any) -> AngleFactor:
    spec = _angle_spec(name)
    key = f"angles.{name}"
    if isinstance(raw, list):
        if kind != "grid":
            raise _error(path, key, f"levels are for kind = 'grid'; allowed with kind = '{kind}': "
                         "one angle, or a range { min = ..., max = ... }")
        if not raw:
            raise _error(path, key, "expected at least one level")
        return AngleFactor(levels=tuple(_angle(path, spec, v, f"{key}[{i}]") for i, v in enumerate(raw)))
    if isinstance(raw, dict):
        if kind == "grid":
            raise _error(path, key, "a range is for kind = 'random' or 'lhs'; allowed with kind = 'grid': "
                         "one angle, or a list of levels")
        if set(raw) != {"min", "max"}:
            raise _error(path, key, f"a range has the keys min and max, got {', '.join(sorted(raw)) or 'none'}")
        lo, hi = _deg(path, spec, raw["min"], f"{key}.min"), _deg(path, spec, raw["max"], f"{key}.max")
        if not lo < hi:
            raise _error(path, key, f"min ({lo:g} deg) must be below max ({hi:g} deg)")
        return AngleFactor(range_deg=(lo, hi))
    return AngleFactor(fixed=_angle(path, spec, raw, key))


def _checked_table(path: Path, where: str, table: Any, section: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    """{"section.key": raw} of one named rotation scheme or error set's section."""
    if not isinstance(table, dict):
        raise _error(path, where, f"expected a table of {section} keys; allowed: {', '.join(allowed)}")
    out = {}
    for key, raw in table.items():
        if key not in allowed:
            raise _error(path, f"{where}.{key}", f"unknown key; allowed: {', '.join(allowed)}")
        sc.check_value(sc.SCHEMA[section][key], raw, str(path), f"{where}.{key}")
        out[f"{section}.{key}"] = raw
    return out


def _named(path: Path, doc: dict, section: str) -> dict[str, Any]:
    value = doc.get(section, {})
    if not isinstance(value, dict) or any(not isinstance(v, dict) for v in value.values()):
        raise _error(path, section, f"expected named tables [{section}.NAME]")
    return value


def _integer(path: Path, doc: dict, key: str, lo: int, hi: int, default: int) -> int:
    value = doc.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise _error(path, key, f"{value!r} is not allowed; allowed: an integer in [{lo}, {hi}]")
    return value


def _choice(path: Path, doc: dict, key: str, choices: tuple[str, ...], default: str) -> str:
    value = doc.get(key, default)
    if value not in choices:
        raise _error(path, key, f"{value!r} is not allowed; allowed: one of " + ", ".join(f"'{c}'" for c in choices))
    return value


def load_design(path: str | Path) -> Design:
    """Reads and validates a design file; raises sc.ScenarioError (file, key,
    what is allowed) on the first problem, as scenario files do."""
    path = Path(path)
    doc = sc.read_toml(path, "design")
    for key, value in doc.items():
        if key in SECTIONS:
            if not isinstance(value, dict):
                raise _error(path, key, f"expected a table [{key}]")
        elif key not in TOP_KEYS:
            raise _error(path, key, f"unknown key; allowed at top level: {', '.join(TOP_KEYS)} "
                         f"and tables {', '.join(f'[{s}]' for s in SECTIONS)}")
    if "base" not in doc or not isinstance(doc["base"], str):
        raise _error(path, "base", "required: the scenario file every point starts from, relative to this file")
    base = path.parent / doc["base"]
    base_scenario = sc.load(base)  # its own errors name its own file
    for key in ("name", "description"):
        if key in doc and not isinstance(doc[key], str):
            raise _error(path, key, f"{doc[key]!r} is not allowed; allowed: a string")
    duration = doc.get("duration")
    if duration is not None:
        seconds = sc.check_value(sc.SCHEMA[""]["duration"], duration, str(path), "duration")
        problem = sc.duration_problem(seconds, base_scenario.rate_hz)
        if problem:
            raise _error(path, "duration", f"{duration!r} is {problem}")

    d = doc.get("design", {})
    for key in d:
        if key not in ("kind", "points", "seed"):
            raise _error(path, f"design.{key}", "unknown key; allowed in [design]: kind, points, seed")
    kind = _choice(path, d, "kind", KINDS, "grid")
    if kind != "grid" and "points" not in d:
        raise _error(path, "design.points", f"required with kind = '{kind}': how many angle sets")
    if kind == "grid" and ("points" in d or "seed" in d):
        raise _error(path, "design.points" if "points" in d else "design.seed",
                     "applies to kind = 'random' or 'lhs' only (a grid's points are its levels)")
    n_points = _integer(path, d, "points", 1, MAX_POINTS, 1)
    design_seed = _integer(path, d, "seed", 0, 2**63 - 1, 1)

    angles_doc = doc.get("angles", {})
    for key in angles_doc:
        if key not in ANGLE_NAMES:
            raise _error(path, f"angles.{key}", f"unknown angle; allowed: {', '.join(ANGLE_NAMES)}")
    angles = {name: _angle_factor(path, kind, name, angles_doc[name]) for name in ANGLE_NAMES if name in angles_doc}

    rotations = {}
    for name, table in _named(path, doc, "rotation").items():
        rotations[name] = _checked_table(path, f"rotation.{name}", table, "turntable", tuple(sc.SCHEMA["turntable"]))
        if any(k.startswith("turntable.encoder_") for k in rotations[name]):
            raise _error(path, f"rotation.{name}", "the encoder's errors belong to an error set [errors.NAME]")
    errors = {}
    for name, table in _named(path, doc, "errors").items():
        merged: dict[str, Any] = {}
        for section, sub in table.items():
            where = f"errors.{name}.{section}"
            if section in ("gyro", "accel"):
                merged.update(_checked_table(path, where, sub, section, TRIAD_ERROR_KEYS))
            elif section == "turntable":
                merged.update(_checked_table(path, where, sub, section, TURNTABLE_ERROR_KEYS))
            else:
                raise _error(path, where, "unknown section; allowed in an error set: gyro, accel, turntable")
        errors[name] = merged
    design = Design(path=path, name=doc.get("name", path.stem), description=doc.get("description", ""), base=base,
                    duration=duration, seeds=_integer(path, doc, "seeds", 1, 10_000, 1),
                    triads=_choice(path, doc, "triads", TRIADS, "both"), kind=kind, points=n_points, seed=design_seed,
                    angles=angles, rotations=rotations or {BASE_NAME: {}}, errors=errors or {BASE_NAME: {}})
    total = len(angle_sets(design, base_scenario)) * len(design.rotations) * len(design.errors) * design.seeds
    if total > MAX_POINTS:
        raise _error(path, "design", f"{total} points; allowed: at most {MAX_POINTS} (fewer levels, schemes or seeds)")
    return design


# ------------------------------------------------------------------ points


def _base_angles(s: sc.Scenario, triads: str) -> dict[str, Angle]:
    triad = s.gyro if triads == "gyro" else s.accel
    values = {f"alpha{i + 1}": triad.alpha_rad[i] for i in range(3)}
    values.update({f"beta{i + 1}": triad.beta_rad[i] for i in range(3)})
    return {n: Angle(float(f"{v / units.DEG:.12g}"), f"{v!r} rad") for n, v in values.items()}


def _drawn(deg: float) -> Angle:
    return Angle(deg, f"{deg!r} deg")


def angle_sets(design: Design, base: sc.Scenario) -> list[dict[str, Angle]]:
    """The design's angle sets in degrees: the grid's product of levels (alpha1
    slowest), or `points` draws (uniform, or a Latin hypercube: each range cut
    into `points` strata, each stratum drawn once), from the design's seed.
    Angles the design leaves out are the base scenario's."""
    fixed = _base_angles(base, design.triads)
    for name, f in design.angles.items():
        if f.fixed is not None:
            fixed[name] = f.fixed
    if design.kind == "grid":
        varied = [n for n in ANGLE_NAMES if n in design.angles and design.angles[n].levels]
        levels = [design.angles[n].levels for n in varied]
        return [{**fixed, **dict(zip(varied, combo))} for combo in itertools.product(*levels)]
    ranges = {n: r for n in ANGLE_NAMES if n in design.angles and (r := design.angles[n].range_deg) is not None}
    varied = list(ranges)
    if not varied:
        return [dict(fixed)] * design.points
    rng = np.random.default_rng(design.seed)
    if design.kind == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(varied), rng=rng).random(design.points)
    else:
        unit = rng.random((design.points, len(varied)))
    lo = np.array([ranges[n][0] for n in varied])
    hi = np.array([ranges[n][1] for n in varied])
    values = lo + unit * (hi - lo)
    return [{**fixed, **{n: _drawn(float(v)) for n, v in zip(varied, row)}} for row in values]


def point_overrides(design: Design, angles: dict[str, Angle], rotation: str, errors: str,
                    duration: str | None) -> dict[str, tuple[Any, str]]:
    """The scenario keys a point sets over the base, each with the file that gives it."""
    origin = str(design.path)
    raw: dict[str, Any] = {}
    alpha = [angles[f"alpha{i}"].raw for i in (1, 2, 3)]
    beta = [angles[f"beta{i}"].raw for i in (1, 2, 3)]
    for triad in ("gyro", "accel"):
        if design.triads in ("both", triad):
            raw[f"{triad}.alpha"] = alpha
            raw[f"{triad}.beta"] = beta
    raw.update(design.rotations[rotation])
    raw.update(design.errors[errors])
    if duration is not None:
        raw["duration"] = duration
    return {k: (v, origin) for k, v in raw.items()}


def build_points(design: Design, duration: str | None = None) -> list[Point]:
    """Every point of the design with its run spec (duration: the command
    line's, over the design's), or the reason it is invalid."""
    base = sc.load(design.base)
    duration = duration if duration is not None else design.duration
    points = []
    index = 0
    scenarios: dict[tuple, sc.Scenario | str] = {}
    for angles in angle_sets(design, base):
        for rotation in design.rotations:
            for errors in design.errors:
                signature = (tuple(angles[n].raw for n in ANGLE_NAMES), rotation, errors)
                if signature not in scenarios:
                    try:
                        scenarios[signature] = sc.load(design.base, point_overrides(design, angles, rotation, errors,
                                                                                    duration))
                    except sc.ScenarioError as exc:
                        scenarios[signature] = f"{exc.key}: {exc.problem}"
                scenario = scenarios[signature]
                for replicate in range(design.seeds):
                    seed = base.seed + replicate
                    p = Point(index, {n: a.deg for n, a in angles.items()}, rotation, errors, replicate, seed)
                    if isinstance(scenario, str):
                        p.invalid = scenario
                    else:
                        named = replace(scenario, name=f"{design.name} #{index}")
                        p.spec = RunSpec(named, VARIANT, seed=seed)
                    points.append(p)
                    index += 1
    return points


def varied_angles(points: list[Point]) -> list[str]:
    """The angles that take more than one value over the points."""
    return [n for n in ANGLE_NAMES if len({p.angles_deg[n] for p in points}) > 1]


def steps_of(points: list[Point]) -> int:
    return sum(p.spec.scenario.n_steps for p in points if p.spec is not None)
