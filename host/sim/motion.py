"""Motion-definition files: a vehicle's motion as segments of constant
Euler-angle rates and constant acceleration along its forward axis
(`[trajectory] kind = "motion"`, `motion_file = "turns.csv"`; docs/outputs.md).

    duration_s,yaw_rate_degps,pitch_rate_degps,roll_rate_degps,accel_mps2
    120,0,0,0,0          # (no comments in the file: plain CSV)
    30,0,0,0,0.5         # speed up by 15 m/s
    45,2,0,0,0           # a 90 deg turn to the right
    ...

The vehicle starts at [initial] (position, roll, pitch, yaw) with
[trajectory] speed along its forward axis, and moves along that axis (no
sideslip, no angle of attack): v_n = s (cos pitch sin yaw, cos pitch cos
yaw, sin pitch).  Within a segment the Euler angles and the speed s are
linear in time, so the attitude, body rate, velocity and acceleration are
exact closed forms (host/sim/trajectory.py, MotionTrajectory).

This is gnss-ins-sim's command type 1 (Euler angle rates in deg/s and a
body-frame velocity rate in m/s^2, held for a duration) with the body
velocity along the forward axis only: their row `1, yaw, pitch, roll, vx,
0, 0, duration, gps` is our row `duration, yaw, pitch, roll, vx`; their
initial row (lat, lon, alt, vx_body, yaw, pitch, roll) goes into [initial]
and [trajectory] speed.  Their types 2-5 (targets reached under a
manoeuvre limit) are not read.

Checks (each error names the file, the line and what is allowed): the
header, numbers only, durations of whole IMU steps (a rate or acceleration
that jumps inside a step would make the IMU's increments inexact), rates
and accelerations within bounds, the speed within [0, 2000] m/s and the
pitch within +-89 deg over every segment.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from . import units

COLUMNS = ("duration_s", "yaw_rate_degps", "pitch_rate_degps", "roll_rate_degps", "accel_mps2")
MAX_RATE_RAD_S = 500.0 * units.DEG
MAX_ACCEL_MPS2 = 100.0
MAX_SPEED_MPS = 2000.0  # the core's RINS_LIMIT_SPEED_M_S (test_constants.py holds them equal)
MAX_PITCH_RAD = 89.0 * units.DEG  # the scenario's [initial] pitch range: Euler angles stay regular
MAX_SEGMENTS = 100_000


@dataclass(frozen=True)
class MotionSegment:
    """One segment, SI: rates of yaw, pitch, roll (rad/s), acceleration along the forward axis."""

    duration_s: float
    yaw_rate_rad_s: float
    pitch_rate_rad_s: float
    roll_rate_rad_s: float
    accel_mps2: float


def read_motion_file(path: Path, step_s: float, pitch0_rad: float, speed0_mps: float):
    """The segments of a motion file, checked; ScenarioError names the line."""
    from .scenario import ScenarioError

    path = Path(path)
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ScenarioError(where, "(file)", "no such motion file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(where, "(file)", f"cannot be read as UTF-8 text: {exc}") from None
    rows = [(n, r) for n, r in enumerate(csv.reader(text.splitlines()), start=1) if any(c.strip() for c in r)]
    if not rows:
        raise ScenarioError(where, "(file)", "empty; the first line names the columns: " + ",".join(COLUMNS))
    line, header = rows[0]
    header = [h.strip() for h in header]
    if sorted(header) != sorted(COLUMNS):
        raise ScenarioError(where, f"line {line}", f"header {','.join(header)!r}; expected the columns "
                            + ",".join(COLUMNS) + " (any order)")
    if len(rows) - 1 > MAX_SEGMENTS:
        raise ScenarioError(where, "(file)", f"{len(rows) - 1} segments; at most {MAX_SEGMENTS}")
    if len(rows) == 1:
        raise ScenarioError(where, "(file)", "no segments after the header")
    segments = []
    pitch, speed = pitch0_rad, speed0_mps
    t = 0.0
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ScenarioError(where, f"line {line}", f"{len(row)} values; the header names {len(header)}")
        values = {}
        for name, cell in zip(header, row):
            try:
                x = float(cell)
            except ValueError:
                raise ScenarioError(where, f"line {line}", f"{name}: {cell.strip()!r} is not a number") from None
            if not math.isfinite(x):
                raise ScenarioError(where, f"line {line}", f"{name}: {cell.strip()!r} is not a finite number")
            values[name] = x
        d = values["duration_s"]
        k = d / step_s
        if not d > 0 or abs(k - round(k)) > 1e-9 * max(1.0, k):
            raise ScenarioError(where, f"line {line}", f"duration_s {d:g}: must be a positive whole number of IMU "
                                f"steps ({step_s * 1e3:g} ms), so that no rate jumps inside a step")
        seg = MotionSegment(round(k) * step_s, values["yaw_rate_degps"] * units.DEG,
                            values["pitch_rate_degps"] * units.DEG, values["roll_rate_degps"] * units.DEG,
                            values["accel_mps2"])
        for name, rate in (("yaw_rate_degps", seg.yaw_rate_rad_s), ("pitch_rate_degps", seg.pitch_rate_rad_s),
                           ("roll_rate_degps", seg.roll_rate_rad_s)):
            if abs(rate) > MAX_RATE_RAD_S:
                raise ScenarioError(where, f"line {line}", f"{name} {rate / units.DEG:g}: allowed "
                                    f"[-{MAX_RATE_RAD_S / units.DEG:g}, {MAX_RATE_RAD_S / units.DEG:g}] deg/s")
        if abs(seg.accel_mps2) > MAX_ACCEL_MPS2:
            raise ScenarioError(where, f"line {line}", f"accel_mps2 {seg.accel_mps2:g}: allowed "
                                f"[-{MAX_ACCEL_MPS2:g}, {MAX_ACCEL_MPS2:g}] m/s^2")
        # pitch and speed are linear in a segment: their ends bound them
        pitch += seg.pitch_rate_rad_s * seg.duration_s
        speed += seg.accel_mps2 * seg.duration_s
        t += seg.duration_s
        if abs(pitch) > MAX_PITCH_RAD:
            raise ScenarioError(where, f"line {line}", f"the pitch reaches {pitch / units.DEG:.6g} deg at t = {t:g} s; "
                                f"allowed [-{MAX_PITCH_RAD / units.DEG:g}, {MAX_PITCH_RAD / units.DEG:g}] deg")
        if not -1e-9 <= speed <= MAX_SPEED_MPS * (1 + 1e-12):
            raise ScenarioError(where, f"line {line}", f"the speed reaches {speed:.6g} m/s at t = {t:g} s; allowed "
                                f"[0, {MAX_SPEED_MPS:g}] m/s (the vehicle moves forwards)")
        segments.append(seg)
    return tuple(segments)


def total_duration_s(segments) -> float:
    return float(sum(s.duration_s for s in segments))
