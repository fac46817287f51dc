"""Loading a scenario file: the TOML read (a `base` file first, its values
overridden), every value checked against the schema, the dataclasses built,
the files it names read (calibration, motion) and the rules that tie fields
together checked (rins.sim.scenario.checks)."""

from __future__ import annotations

import tomllib
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from .checks import check_consistency
from .model import (
    AlignmentConfig,
    InitialState,
    NavigationConfig,
    Scenario,
    TrajectoryConfig,
    TriadConfig,
    TurntableConfig,
)
from .schema import SCHEMA, ScenarioError, check_value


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
        raise ScenarioError(str(path), "(encoding)", f"not UTF-8 text: byte 0x{data[exc.start]:02x} on line {line}; "
                            "save the file as UTF-8") from None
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
                    str(path), key,
                    f"unknown key; allowed at top level: {', '.join(SCHEMA[''])} and sections "
                    f"{', '.join(s for s in SCHEMA if s)}"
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
        values[section][key] = check_value(SCHEMA[section][key], raw, origin, dotted)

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
    check_consistency(scenario, path, flat)
    return scenario


def _with_motion_file(s: Scenario, flat: dict[str, tuple[Any, str]]) -> Scenario:
    """Reads the segments of `trajectory.motion_file`, relative to the file that names it."""
    if s.trajectory.kind != "motion" or "trajectory.motion_file" not in flat:
        return s
    from ..motion import read_motion_file  # local: the file format lives with the motion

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
    from ...calib import calfile  # local: the file format lives with the calibration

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
