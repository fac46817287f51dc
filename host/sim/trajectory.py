"""Truth trajectories of the vehicle, evaluated at arbitrary times.

A trajectory gives, at times t (seconds from the start, any shape):
position (latitude, longitude, ellipsoidal height), ENU velocity and its time
derivative, the vehicle attitude C_b_n and the body rate omega_nb_b, all
analytic (or integrated to round-off), so that the IMU's ideal increments
can be made from them at a higher accuracy than any sensor error modelled.

Two kinds:
  stationary  at rest at the initial position and attitude (the paper's case);
  ship        constant speed over ground and course, with sinusoidal roll,
              pitch, yaw (about the initial attitude) and heave.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import earth
from .rotations import dcm_b_n_from_euler
from .scenario import InitialState, TrajectoryConfig


@dataclass
class TruthState:
    """Truth at a set of times (leading shape of every array = shape of t)."""

    latitude_rad: np.ndarray
    longitude_rad: np.ndarray
    height_m: np.ndarray
    velocity_enu: np.ndarray  # (..., 3)
    acceleration_enu: np.ndarray  # (..., 3), d/dt of the ENU velocity components
    c_b_n: np.ndarray  # (..., 3, 3)
    omega_nb_b: np.ndarray  # (..., 3)
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray


class Trajectory:
    """Base: evaluate the truth at times t."""

    stationary: bool = False

    def state(self, t) -> TruthState:  # pragma: no cover - interface
        raise NotImplementedError


class StationaryTrajectory(Trajectory):
    stationary = True

    def __init__(self, initial: InitialState):
        self.initial = initial
        self._c_b_n = dcm_b_n_from_euler(initial.roll_rad, initial.pitch_rad, initial.yaw_rad)

    def state(self, t) -> TruthState:
        t = np.asarray(t, dtype=float)
        shape = t.shape
        i = self.initial
        return TruthState(
            latitude_rad=np.full(shape, i.latitude_rad),
            longitude_rad=np.full(shape, i.longitude_rad),
            height_m=np.full(shape, i.height_m),
            velocity_enu=np.zeros(shape + (3,)),
            acceleration_enu=np.zeros(shape + (3,)),
            c_b_n=np.broadcast_to(self._c_b_n, shape + (3, 3)),
            omega_nb_b=np.zeros(shape + (3,)),
            roll_rad=np.full(shape, i.roll_rad),
            pitch_rad=np.full(shape, i.pitch_rad),
            yaw_rad=np.full(shape, i.yaw_rad),
        )


class ShipTrajectory(Trajectory):
    """Constant speed and course, sinusoidal attitude and heave.

    Latitude and longitude follow from integrating the velocity over the
    ellipsoid (d lat/dt = v_N / (R_M + h), d lon/dt = v_E / ((R_N + h) cos lat));
    they are integrated once by RK4 on a 1 s grid over the whole duration and
    evaluated between grid points by cubic Hermite interpolation with the
    exact derivatives, which is accurate to well below a millimetre."""

    GRID_S = 1.0

    def __init__(self, initial: InitialState, config: TrajectoryConfig, duration_s: float):
        self.initial = initial
        self.config = config
        self.v_east = config.speed_mps * np.sin(config.course_rad)
        self.v_north = config.speed_mps * np.cos(config.course_rad)
        self._w_roll = 2 * np.pi / config.roll_period_s
        self._w_pitch = 2 * np.pi / config.pitch_period_s
        self._w_yaw = 2 * np.pi / config.yaw_period_s
        self._w_heave = 2 * np.pi / config.heave_period_s
        self._grid_t = np.arange(0.0, duration_s + 2 * self.GRID_S, self.GRID_S)
        self._grid_lat, self._grid_lon = self._integrate_position(self._grid_t)
        self._grid_dlat, self._grid_dlon = self._position_rates(self._grid_t, self._grid_lat)

    def _height(self, t):
        c = self.config
        return self.initial.height_m + c.heave_amplitude_m * np.sin(self._w_heave * t)

    def _position_rates(self, t, lat):
        h = self._height(t)
        dlat = self.v_north / (earth.radius_meridian(lat) + h)
        dlon = self.v_east / ((earth.radius_prime_vertical(lat) + h) * np.cos(lat))
        return dlat, dlon

    def _integrate_position(self, grid_t):
        n = grid_t.size
        lat = np.empty(n)
        lon = np.empty(n)
        lat[0] = self.initial.latitude_rad
        lon[0] = self.initial.longitude_rad
        dt = self.GRID_S
        for k in range(n - 1):  # 1 s grid: ~1e5 steps for a day, a fraction of a second
            t0 = grid_t[k]
            k1 = self._position_rates(t0, lat[k])
            k2 = self._position_rates(t0 + dt / 2, lat[k] + dt / 2 * k1[0])
            k3 = self._position_rates(t0 + dt / 2, lat[k] + dt / 2 * k2[0])
            k4 = self._position_rates(t0 + dt, lat[k] + dt * k3[0])
            lat[k + 1] = lat[k] + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            lon[k + 1] = lon[k] + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return lat, lon

    def _hermite(self, t, values, rates):
        idx = np.clip((t / self.GRID_S).astype(np.int64), 0, self._grid_t.size - 2)
        t0 = self._grid_t[idx]
        h = self.GRID_S
        s = (t - t0) / h
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        return h00 * values[idx] + h10 * h * rates[idx] + h01 * values[idx + 1] + h11 * h * rates[idx + 1]

    def state(self, t) -> TruthState:
        t = np.asarray(t, dtype=float)
        c = self.config
        i = self.initial
        lat = self._hermite(t, self._grid_lat, self._grid_dlat)
        lon = self._hermite(t, self._grid_lon, self._grid_dlon)
        h = self._height(t)
        v_up = c.heave_amplitude_m * self._w_heave * np.cos(self._w_heave * t)
        a_up = -c.heave_amplitude_m * self._w_heave**2 * np.sin(self._w_heave * t)
        velocity = np.stack(np.broadcast_arrays(self.v_east, self.v_north, v_up), axis=-1)
        acceleration = np.stack(np.broadcast_arrays(0.0, 0.0, a_up), axis=-1)

        roll = i.roll_rad + c.roll_amplitude_rad * np.sin(self._w_roll * t)
        pitch = i.pitch_rad + c.pitch_amplitude_rad * np.sin(self._w_pitch * t)
        yaw = i.yaw_rad + c.yaw_amplitude_rad * np.sin(self._w_yaw * t)
        droll = c.roll_amplitude_rad * self._w_roll * np.cos(self._w_roll * t)
        dpitch = c.pitch_amplitude_rad * self._w_pitch * np.cos(self._w_pitch * t)
        dyaw = c.yaw_amplitude_rad * self._w_yaw * np.cos(self._w_yaw * t)
        # Body rate from Euler-angle rates (z-y-x), in FRD, then to RFU.
        sr, cr, sp, cp = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
        w_x = droll - dyaw * sp
        w_y = dpitch * cr + dyaw * sr * cp
        w_z = -dpitch * sr + dyaw * cr * cp
        omega_nb_b = np.stack([w_y, w_x, -w_z], axis=-1)
        return TruthState(
            latitude_rad=lat,
            longitude_rad=lon,
            height_m=h,
            velocity_enu=velocity,
            acceleration_enu=acceleration,
            c_b_n=dcm_b_n_from_euler(roll, pitch, yaw),
            omega_nb_b=omega_nb_b,
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
        )


def make_trajectory(initial: InitialState, config: TrajectoryConfig, duration_s: float) -> Trajectory:
    if config.kind == "stationary":
        return StationaryTrajectory(initial)
    if config.kind == "ship":
        return ShipTrajectory(initial, config, duration_s)
    raise ValueError(f"unknown trajectory kind {config.kind!r}")
