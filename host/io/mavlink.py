"""What the firmware's MAVLink telemetry says, in the vocabulary's frame.

MAVLink is NED/FRD with scaled integers: GLOBAL_POSITION_INT carries lat,
lon in 1e-7 deg, alt in mm (the firmware sends the ellipsoidal height,
rins_telemetry.h), vx north, vy east, vz down in cm/s; ATTITUDE roll, pitch,
yaw in rad (aerospace Euler angles, the same as ours).  Here they become
NavStates in SI and ENU: v_E = vy, v_N = vx, v_U = -vz.
"""

from __future__ import annotations

import numpy as np

from .navigation import NavStates


def telemetry_states(stream) -> tuple[np.ndarray, NavStates] | None:
    """(time_s, states) at every GLOBAL_POSITION_INT with an ATTITUDE of the
    same time_boot_ms, or None when the stream has none."""
    attitude = {m.time_boot_ms: m for m in stream.of_type("ATTITUDE")}
    rows = [(p, attitude[p.time_boot_ms]) for p in stream.of_type("GLOBAL_POSITION_INT") if p.time_boot_ms in attitude]
    if not rows:
        return None
    t = np.array([p.time_boot_ms for p, _ in rows], dtype=float) / 1000.0
    lat = np.radians(np.array([p.lat for p, _ in rows], dtype=float) / 1e7)
    lon = np.radians(np.array([p.lon for p, _ in rows], dtype=float) / 1e7)
    height = np.array([p.alt for p, _ in rows], dtype=float) / 1000.0
    ned = np.array([[p.vx, p.vy, p.vz] for p, _ in rows], dtype=float) / 100.0
    velocity_enu = np.column_stack([ned[:, 1], ned[:, 0], -ned[:, 2]])
    roll = np.array([a.roll for _, a in rows], dtype=float)
    pitch = np.array([a.pitch for _, a in rows], dtype=float)
    yaw = np.array([a.yaw for _, a in rows], dtype=float)
    return t, NavStates(lat, lon, height, velocity_enu, roll, pitch, yaw)
