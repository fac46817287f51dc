"""Truth trajectories of the vehicle, evaluated at arbitrary times.

A trajectory gives, at times t (seconds from the start, any shape):
position (latitude, longitude, ellipsoidal height), ENU velocity and its time
derivative, the vehicle attitude C_b_n and the body rate omega_nb_b, all
analytic (or integrated to round-off), so that the IMU's ideal increments
can be made from them at a higher accuracy than any sensor error modelled.

Four kinds:
  stationary  at rest at the initial position and attitude (the paper's case);
  ship        constant speed over ground and course, with sinusoidal roll,
              pitch, yaw (about the initial attitude) and heave;
  moored      a ship at anchor: no transit, sinusoidal surge (along the mean
              heading), sway (across it) and heave about the initial position,
              and sinusoidal roll, pitch, yaw about the initial attitude;
  motion      the segments of a motion-definition file (host/sim/motion.py):
              constant Euler-angle rates and acceleration along the forward
              axis in each, exact within a segment.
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
        lat = self._hermite(t, self._grid_lat, self._grid_dlat)
        lon = self._hermite(t, self._grid_lon, self._grid_dlon)
        h = self._height(t)
        v_up = c.heave_amplitude_m * self._w_heave * np.cos(self._w_heave * t)
        a_up = -c.heave_amplitude_m * self._w_heave**2 * np.sin(self._w_heave * t)
        velocity = np.stack(np.broadcast_arrays(self.v_east, self.v_north, v_up), axis=-1)
        acceleration = np.stack(np.broadcast_arrays(0.0, 0.0, a_up), axis=-1)

        attitude = _oscillating_attitude(self.initial, c, t)
        return TruthState(latitude_rad=lat, longitude_rad=lon, height_m=h, velocity_enu=velocity,
                          acceleration_enu=acceleration, **attitude)


def _oscillating_attitude(initial: InitialState, c: TrajectoryConfig, t: np.ndarray) -> dict:
    """Sinusoidal roll, pitch and yaw about the initial attitude, with the
    attitude matrix and the body rate (exact, from the Euler-angle rates)."""
    w_roll = 2 * np.pi / c.roll_period_s
    w_pitch = 2 * np.pi / c.pitch_period_s
    w_yaw = 2 * np.pi / c.yaw_period_s
    roll = initial.roll_rad + c.roll_amplitude_rad * np.sin(w_roll * t)
    pitch = initial.pitch_rad + c.pitch_amplitude_rad * np.sin(w_pitch * t)
    yaw = initial.yaw_rad + c.yaw_amplitude_rad * np.sin(w_yaw * t)
    droll = c.roll_amplitude_rad * w_roll * np.cos(w_roll * t)
    dpitch = c.pitch_amplitude_rad * w_pitch * np.cos(w_pitch * t)
    dyaw = c.yaw_amplitude_rad * w_yaw * np.cos(w_yaw * t)
    return _euler_attitude(roll, pitch, yaw, droll, dpitch, dyaw)


def _euler_attitude(roll, pitch, yaw, droll, dpitch, dyaw) -> dict:
    """Attitude matrix and body rate (exact) from Euler angles and their rates."""
    # Body rate from Euler-angle rates (z-y-x), in FRD, then to RFU.
    sr, cr, sp, cp = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
    w_x = droll - dyaw * sp
    w_y = dpitch * cr + dyaw * sr * cp
    w_z = -dpitch * sr + dyaw * cr * cp
    return dict(c_b_n=dcm_b_n_from_euler(roll, pitch, yaw), omega_nb_b=np.stack([w_y, w_x, -w_z], axis=-1),
                roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw)


def _radius_rates(lat):
    """d R_M / d lat and d R_N / d lat (WGS-84)."""
    s, c = np.sin(lat), np.cos(lat)
    w = 1.0 - earth.E2 * s * s
    d_rm = 3.0 * earth.A * (1.0 - earth.E2) * earth.E2 * s * c / w**2.5
    d_rn = earth.A * earth.E2 * s * c / w**1.5
    return d_rm, d_rn


class MooredTrajectory(Trajectory):
    """A ship at anchor: surge, sway and heave about the initial position, roll,
    pitch and yaw about the initial attitude, all sinusoidal (phase 0 at t = 0).

    The position is defined first, as latitude, longitude and height (small
    displacements scaled by the radii at the anchor point); velocity and
    acceleration are its exact time derivatives through the same ellipsoid
    relations the navigation integrates, v_N = lat' (R_M(lat) + h),
    v_E = lon' (R_N(lat) + h) cos lat, v_U = h', so the truth is consistent
    to round-off whatever the amplitudes."""

    def __init__(self, initial: InitialState, config: TrajectoryConfig):
        self.initial = initial
        self.config = config
        heading = initial.yaw_rad
        self._forward = (np.sin(heading), np.cos(heading))   # (east, north) of the mean heading
        self._starboard = (np.cos(heading), -np.sin(heading))
        self._r_m0 = float(earth.radius_meridian(initial.latitude_rad)) + initial.height_m
        self._r_n0 = ((float(earth.radius_prime_vertical(initial.latitude_rad)) + initial.height_m)
                      * np.cos(initial.latitude_rad))

    @staticmethod
    def _sinusoid(amplitude, period, t):
        w = 2 * np.pi / period
        return amplitude * np.sin(w * t), amplitude * w * np.cos(w * t), -amplitude * w * w * np.sin(w * t)

    def state(self, t) -> TruthState:
        t = np.asarray(t, dtype=float)
        c = self.config
        i = self.initial
        surge = self._sinusoid(c.surge_amplitude_m, c.surge_period_s, t)
        sway = self._sinusoid(c.sway_amplitude_m, c.sway_period_s, t)
        heave = self._sinusoid(c.heave_amplitude_m, c.heave_period_s, t)
        # displacement east and north and its first two derivatives
        d_e = [surge[k] * self._forward[0] + sway[k] * self._starboard[0] for k in range(3)]
        d_n = [surge[k] * self._forward[1] + sway[k] * self._starboard[1] for k in range(3)]
        lat = i.latitude_rad + d_n[0] / self._r_m0
        lat_1, lat_2 = d_n[1] / self._r_m0, d_n[2] / self._r_m0
        lon = i.longitude_rad + d_e[0] / self._r_n0
        lon_1, lon_2 = d_e[1] / self._r_n0, d_e[2] / self._r_n0
        h, h_1, h_2 = i.height_m + heave[0], heave[1], heave[2]
        r_m = earth.radius_meridian(lat) + h
        r_n = earth.radius_prime_vertical(lat) + h
        d_rm, d_rn = _radius_rates(lat)
        cl, sl = np.cos(lat), np.sin(lat)
        v_n = lat_1 * r_m
        v_e = lon_1 * r_n * cl
        a_n = lat_2 * r_m + lat_1 * (d_rm * lat_1 + h_1)
        a_e = lon_2 * r_n * cl + lon_1 * ((d_rn * lat_1 + h_1) * cl - r_n * sl * lat_1)
        velocity = np.stack(np.broadcast_arrays(v_e, v_n, h_1), axis=-1)
        acceleration = np.stack(np.broadcast_arrays(a_e, a_n, h_2), axis=-1)
        return TruthState(latitude_rad=lat, longitude_rad=lon, height_m=h, velocity_enu=velocity,
                          acceleration_enu=acceleration, **_oscillating_attitude(i, c, t))


class MotionTrajectory(Trajectory):
    """The segments of a motion-definition file (host/sim/motion.py): in each,
    the Euler angles and the speed along the forward axis are linear in time,

        yaw = yaw_k + r_yaw tau, pitch = pitch_k + r_pitch tau, roll = roll_k + r_roll tau,
        s = s_k + a tau,   v_n = s u,   u = (cos pitch sin yaw, cos pitch cos yaw, sin pitch),

    so the attitude, the body rate (from the Euler rates), the velocity and
    its derivative dv/dt = a u + s (du/dyaw r_yaw + du/dpitch r_pitch) are
    exact at any t.  Position follows from the exact velocity as in
    ShipTrajectory: latitude, longitude and height integrated by RK4 on a grid
    that has every segment boundary as a node (no kink inside an interval)
    and at most 1 s or 0.2 rad of turn apart, cubic Hermite with the exact
    rates in between (well below a millimetre)."""

    MAX_GRID_S = 1.0
    MAX_GRID_TURN_RAD = 0.2

    def __init__(self, initial: InitialState, config: TrajectoryConfig, duration_s: float):
        if not config.segments:
            raise ValueError("a motion trajectory needs its segments (trajectory.motion_file)")
        self.initial = initial
        seg = config.segments
        n = len(seg)
        self._start = np.zeros(n)
        self._y0, self._p0, self._r0, self._s0 = (np.zeros(n) for _ in range(4))
        self._rates = np.array([[x.yaw_rate_rad_s, x.pitch_rate_rad_s, x.roll_rate_rad_s, x.accel_mps2] for x in seg])
        t, y, p, r, v = 0.0, initial.yaw_rad, initial.pitch_rad, initial.roll_rad, config.speed_mps
        for k, x in enumerate(seg):
            self._start[k], self._y0[k], self._p0[k], self._r0[k], self._s0[k] = t, y, p, r, v
            d = x.duration_s
            t, y, p, r, v = t + d, y + x.yaw_rate_rad_s * d, p + x.pitch_rate_rad_s * d, r + x.roll_rate_rad_s * d, \
                v + x.accel_mps2 * d
        self.end_s = t
        self._grid_t = self._grid(max(duration_s, 0.0))
        self._grid_pos = self._integrate(self._grid_t)
        self._grid_rates = self._position_rates(self._grid_t, self._grid_pos)

    def _segment(self, t: np.ndarray) -> np.ndarray:
        """The index of the segment each t falls in (the last one beyond the end)."""
        return np.clip(np.searchsorted(self._start, t, side="right") - 1, 0, len(self._start) - 1)

    def _kinematics(self, t):
        t = np.asarray(t, dtype=float)
        k = self._segment(t)
        tau = t - self._start[k]
        r_yaw, r_pitch, r_roll, accel = (self._rates[k, j] for j in range(4))
        yaw = self._y0[k] + r_yaw * tau
        pitch = self._p0[k] + r_pitch * tau
        roll = self._r0[k] + r_roll * tau
        speed = self._s0[k] + accel * tau
        cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
        u = np.stack([cp * sy, cp * cy, sp], axis=-1)
        du_dyaw = np.stack([cp * cy, -cp * sy, np.zeros_like(sp)], axis=-1)
        du_dpitch = np.stack([-sp * sy, -sp * cy, cp], axis=-1)
        velocity = speed[..., None] * u
        acceleration = (accel[..., None] * u
                        + speed[..., None] * (du_dyaw * r_yaw[..., None] + du_dpitch * r_pitch[..., None]))
        return velocity, acceleration, (roll, pitch, yaw, r_roll, r_pitch, r_yaw)

    def _grid(self, duration_s: float) -> np.ndarray:
        nodes = [np.asarray([0.0])]
        ends = np.append(self._start[1:], max(self.end_s, duration_s) + 2 * self.MAX_GRID_S)
        for k, (a, b) in enumerate(zip(self._start, ends)):
            turn = float(np.max(np.abs(self._rates[k, :3])))
            h = min(self.MAX_GRID_S, self.MAX_GRID_TURN_RAD / turn) if turn > 0 else self.MAX_GRID_S
            m = max(1, int(np.ceil((b - a) / h)))
            nodes.append(a + (b - a) * np.arange(1, m + 1) / m)
        return np.concatenate(nodes)

    def _position_rates(self, t, pos, velocity=None):
        """d(lat, lon, h)/dt at times t for positions pos (..., 3) from the exact velocity."""
        v = self._kinematics(t)[0] if velocity is None else velocity
        lat, h = pos[..., 0], pos[..., 2]
        return np.stack([v[..., 1] / (earth.radius_meridian(lat) + h),
                         v[..., 0] / ((earth.radius_prime_vertical(lat) + h) * np.cos(lat)), v[..., 2]], axis=-1)

    def _integrate(self, grid_t):
        # The velocity is a function of time alone: at the nodes and the
        # midpoints once, vectorised; the loop only turns it into lat, lon, h rates.
        v_node = self._kinematics(grid_t)[0]
        v_mid = self._kinematics(0.5 * (grid_t[:-1] + grid_t[1:]))[0]
        pos = np.empty((grid_t.size, 3))
        pos[0] = (self.initial.latitude_rad, self.initial.longitude_rad, self.initial.height_m)
        for i in range(grid_t.size - 1):  # ~1e5 nodes a day, a second or two
            dt = grid_t[i + 1] - grid_t[i]
            y = pos[i]
            k1 = self._position_rates(None, y, v_node[i])
            k2 = self._position_rates(None, y + dt / 2 * k1, v_mid[i])
            k3 = self._position_rates(None, y + dt / 2 * k2, v_mid[i])
            k4 = self._position_rates(None, y + dt * k3, v_node[i + 1])
            pos[i + 1] = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return pos

    def _hermite(self, t):
        g = self._grid_t
        i = np.clip(np.searchsorted(g, t, side="right") - 1, 0, g.size - 2)
        h = g[i + 1] - g[i]
        x = ((t - g[i]) / h)[..., None]
        h00, h10, h01, h11 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, x**3 - x**2
        hh = h[..., None]
        return (h00 * self._grid_pos[i] + h10 * hh * self._grid_rates[i] + h01 * self._grid_pos[i + 1]
                + h11 * hh * self._grid_rates[i + 1])

    def state(self, t) -> TruthState:
        t = np.asarray(t, dtype=float)
        velocity, acceleration, (roll, pitch, yaw, r_roll, r_pitch, r_yaw) = self._kinematics(t)
        pos = self._hermite(t)
        return TruthState(latitude_rad=pos[..., 0], longitude_rad=pos[..., 1], height_m=pos[..., 2],
                          velocity_enu=velocity, acceleration_enu=acceleration,
                          **_euler_attitude(roll, pitch, yaw, r_roll, r_pitch, r_yaw))


def make_trajectory(initial: InitialState, config: TrajectoryConfig, duration_s: float) -> Trajectory:
    if config.kind == "stationary":
        return StationaryTrajectory(initial)
    if config.kind == "ship":
        return ShipTrajectory(initial, config, duration_s)
    if config.kind == "moored":
        return MooredTrajectory(initial, config)
    if config.kind == "motion":
        return MotionTrajectory(initial, config, duration_s)
    raise ValueError(f"unknown trajectory kind {config.kind!r}")
