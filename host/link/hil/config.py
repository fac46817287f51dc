"""The firmware's key = value configuration file for a scenario (the keys
fw_config.h reads; docs/firmware.md lists them).

Written from the very rins_ins_config_t the SIL run gives the core
(rins.sil.ins_config: navigation, start-up mode, alignment plan, and the
calibration in the form the scenario has, angles or a calibration file's
measurement matrices), field by field, every double exact (repr, read back
with strtod), so the firmware starts from the same bits as SIL.  A field the
file cannot carry is refused here, naming it, before the firmware starts.
"""

from __future__ import annotations

import ctypes
import math
from decimal import Decimal

from ... import core
from ...sil import ins_config
from ...sim import scenario as sc

# Enumerations: the words fw_config.c reads, by the field's last name.
_WORDS = {
    "model": {core.INSTALLATION_PHYSICAL: "physical", core.INSTALLATION_PAPER_EQ5: "paper"},
    "form": {core.CALIBRATION_ANGLES: "angles", core.CALIBRATION_MATRIX: "matrix"},
    "vertical_mode": {core.VERTICAL_HOLD: "hold", core.VERTICAL_FREE: "free"},
    "startup": {core.STARTUP_GIVEN_ATTITUDE: "given", core.STARTUP_SELF_ALIGN: "self-align"},
    "after": {core.AFTER_ALIGN_FREE_INERTIAL: "free", core.AFTER_ALIGN_DAMPED: "damped"},
    "measurements": {core.MEASURE_VELOCITY: "velocity", core.MEASURE_DISPLACEMENT: "displacement",
                     core.MEASURE_VELOCITY | core.MEASURE_DISPLACEMENT: "both"},
}
# The data sheet's fields carry their SI unit in the key (the core's field names).
_SPEC_UNITS = {
    "gyro": {"random_walk": "rad_sqrt_s", "bias_sigma": "rad_s", "bias_instability": "rad_s"},
    "accel": {"random_walk": "m_s_sqrt_s", "bias_sigma": "m_s2", "bias_instability": "m_s2"},
}


class ConfigNotPassable(ValueError):
    """A field of the INS configuration the firmware's file has no key for."""


def _fmt(x: float) -> str:
    """x in a form both targets read to the same double: Python's shortest
    repr where it is a decimal the board reads exactly (at most 2^53 as an
    integer of significant digits, exponent in [-22, 22]: fw_number.h),
    else the exact hexadecimal float (C99 %a; glibc's strtod reads it too)."""
    x = float(x)
    text = repr(x)
    if not math.isfinite(x):
        return text
    _, digits, exponent = Decimal(text).as_tuple()
    assert isinstance(exponent, int)  # a finite number's ('n', 'N', 'F': NaN and infinities)
    significand = int("".join(map(str, digits)))
    while significand and significand % 10 == 0:
        significand //= 10
        exponent += 1
    if significand <= 2**53 and (significand == 0 or -22 <= exponent <= 22):
        return text
    return x.hex()


def _flat(value) -> list[float]:
    """A ctypes array (of arrays) row by row."""
    if isinstance(value, ctypes.Array):
        return [x for item in value for x in _flat(item)]
    return [value]


def _key(path: tuple[str, ...]) -> str:
    """The firmware's key of a field of rins_ins_config_t ('nav.gyro.lsb' -> 'gyro.lsb')."""
    if path[0] == "nav":
        path = path[1:]
    if len(path) == 3 and path[0] == "alignment" and path[1] in _SPEC_UNITS:
        return f"alignment.{path[1]}.{path[2]}_{_SPEC_UNITS[path[1]][path[2]]}"
    return ".".join(path)


def _lines(struct: ctypes.Structure, path: tuple[str, ...] = ()) -> list[str]:
    lines = []
    for name, ctype, *_ in struct._fields_:  # (a bit field's width would be a third item: none here)
        value = getattr(struct, name)
        here = (*path, name)
        if isinstance(value, ctypes.Structure):
            lines += _lines(value, here)
            continue
        if name in _WORDS:
            words = _WORDS[name]
            if value not in words:
                raise ConfigNotPassable(f"{'.'.join(here)} = {value}: no word for it in the firmware configuration")
            lines.append(f"{_key(here)} = {words[value]}")
        elif issubclass(ctype, ctypes.Array) or ctype in (ctypes.c_double,):
            lines.append(f"{_key(here)} = " + ", ".join(_fmt(x) for x in _flat(value)))
        else:
            raise ConfigNotPassable(f"{'.'.join(here)}: the firmware configuration has no key for this field")
    return lines


REORDER_CAPACITY = 256  # FW_REORDER_CAPACITY (firmware/src/app/fw_reorder.h; checked by tests/python/test_can_proxy.py)


def firmware_config_text(scenario: sc.Scenario, initial_encoder_rad: float, imu_timeout_s: float,
                         window: int = 128) -> str:
    """The firmware's key = value configuration for a scenario (fw_config.h):
    the same ins_config() the SIL run uses, every double exact (_fmt).  The
    reorder buffer holds the whole lock-step window (up to its capacity):
    then no reordering within the window can make a sample look missing."""
    cfg = ins_config(scenario, initial_encoder_rad)
    lines = [f"# rins-fw configuration for scenario '{scenario.name}' (written by rins hil)"]
    lines += _lines(cfg)
    t = scenario.turntable
    lines.append(f"rotation.scheme = {t.scheme}")
    lines.append(f"rotation.rate_rad_s = {_fmt(t.rate_rad_s if t.rate_rad_s else 0.1)}")
    lines.append(f"rotation.turns_per_reversal = {t.turns_per_reversal}")
    lines.append("rotation.positions_rad = " + ", ".join(_fmt(x) for x in t.positions_rad))
    lines.append(f"rotation.dwell_s = {_fmt(t.dwell_s)}")
    lines.append(f"link.imu_timeout_s = {_fmt(imu_timeout_s)}")
    lines.append(f"link.reorder_depth = {min(window, REORDER_CAPACITY)}")
    return "\n".join(lines) + "\n"
