"""The lab turntable: a two-axis rate-and-position table for IMU calibration,
distinct from the single-axis navigation table (turntable.py), with its own
errors, and the IMU under test on it.

Geometry (frames as docs/frames.md; l = the lab's local ENU frame).  The outer
axis is horizontal and points north, the inner axis is perpendicular to it
and carries the IMU with s_z along the inner axis; at (outer, inner) = (0, 0)
the s-frame is l.  With the table's errors

    C_s_l = B R_y(phi_o) N R_z(phi_i),   B = R_z(azimuth) R_x(levelling),  N = R_x(orthogonality)

(R_k active rotations), phi_o = commanded + outer_zero + positioning,
phi_i = commanded + positioning (the inner encoder's zero defines s_x: it is
a rotation of the whole s-frame, the same for every position, and so no
error).  The IMU sits at the centre of rotation (no lever arm), and sees

    omega_is_s = C_l_s omega_ie_l + phi_o' C_l_s B y + phi_i' z,    f_s = C_l_s (0, 0, g).

Every move and spin is planned in whole steps with the same number of steps
whatever the errors (a move's profile is the nominal one scaled to the true
distance), so the windows of a true run and of the nominal plan coincide
sample for sample.  Two implementations of the physics: `ideal_increments`
integrates each step by 3-point Gauss-Legendre (the simulator); `window_means`
gives the exact mean over a static or constant-rate window in closed form
(the estimator's reference, and the Fisher information's forward model).

The IMU's truth (`draw_imu_truth`): the drawing's alpha, beta perturbed by
arcminutes, scale factors, their asymmetry, biases and the gyros'
g-sensitivity, drawn from the plan's spreads.  Its counts come from
host/sim/imu.py's SensorTriad (the simulator's error model, noise and
quantisation); the asymmetry and g-sensitivity, which that model lacks, are
added in sensor-axis space by handing it x + E^-1 e instead of x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import earth
from .calplan import CalibrationPlan, TriadTruthSpec
from .imu import _GL_W, _GL_X, SensorTriad
from .installation import measurement_matrix
from .scenario import TriadConfig, vector3
from .turntable import TurntableState, plan_move, plan_rate_change, propagate

TWO_PI = 2.0 * math.pi
GLOBAL_ERRORS = ("levelling_rad", "azimuth_rad", "outer_zero_rad", "orthogonality_rad", "rate_error", "gravity_error")


# ------------------------------------------------------------- rotations


def rot_x(a):
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a):
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a):
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


# ------------------------------------------------------------ table errors


@dataclass(frozen=True)
class TableErrors:
    """One realisation of the lab's errors (SI): positioning (segments, 2) is
    the (outer, inner) error of each stop; rate_reading (segments,) the error
    of the rate the lab reads off the encoder over a rate window (the angle
    covered over the window's duration; zero for statics)."""

    levelling_rad: float = 0.0
    azimuth_rad: float = 0.0
    outer_zero_rad: float = 0.0
    orthogonality_rad: float = 0.0
    rate_error: float = 0.0
    gravity_error: float = 0.0
    positioning_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    rate_reading_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def positioning(self, k: int) -> tuple[float, float]:
        if self.positioning_rad.shape[0] == 0:
            return 0.0, 0.0
        return float(self.positioning_rad[k, 0]), float(self.positioning_rad[k, 1])

    def rate_reading(self, k: int) -> float:
        return float(self.rate_reading_rad_s[k]) if self.rate_reading_rad_s.shape[0] else 0.0


def error_sigmas(plan: CalibrationPlan) -> np.ndarray:
    """1-sigma of every table error, in the order of errors_from_vector.  An
    encoder reading errs like a stop (positioning), so the rate read over a
    window of duration D errs by sqrt(2) positioning / D."""
    t = plan.table
    segs = segments(plan)
    head = [t.levelling_rad, t.azimuth_rad, t.outer_zero_rad, t.orthogonality_rad, t.rate_error, plan.gravity_sigma]
    reading = [math.sqrt(2.0) * t.positioning_rad / (s.window_steps * plan.step_s) if s.kind == "rate" else 0.0
               for s in segs]
    return np.concatenate([head, np.full(2 * len(segs), t.positioning_rad), reading])


def errors_from_vector(vector: np.ndarray) -> TableErrors:
    head = {name: float(vector[i]) for i, name in enumerate(GLOBAL_ERRORS)}
    rest = np.asarray(vector[len(GLOBAL_ERRORS):], dtype=float)
    n_seg = rest.shape[0] // 3
    return TableErrors(**head, positioning_rad=rest[:2 * n_seg].reshape(-1, 2), rate_reading_rad_s=rest[2 * n_seg:])


def draw_errors(plan: CalibrationPlan, rng: np.random.Generator) -> TableErrors:
    return errors_from_vector(error_sigmas(plan) * rng.standard_normal(error_sigmas(plan).shape[0]))


def true_rates(plan: CalibrationPlan, errors: TableErrors | None = None) -> np.ndarray:
    """The table's actual rate in each segment (commanded x (1 + rate_error); 0 for statics)."""
    e = errors or TableErrors()
    return np.array([s.rate_rad_s * (1.0 + e.rate_error) for s in segments(plan)])


# ---------------------------------------------------------------- segments


@dataclass(frozen=True)
class Segment:
    """A static position or one rate of a rate test: where it starts
    (commanded angles), and its window of samples used for calibration."""

    kind: str  # "static" | "rate"
    outer_rad: float
    inner_rad: float
    axis: str = ""  # "inner" | "outer" for a rate
    rate_rad_s: float = 0.0  # commanded
    window_steps: int = 0


def segments(plan: CalibrationPlan) -> tuple[Segment, ...]:
    """The statics in order, then every rate of every rate test."""
    step = plan.step_s
    out = [Segment("static", o, i, window_steps=int(round(plan.dwell_s / step))) for o, i in plan.positions_rad]
    for test in plan.rate_tests:
        for r in test.rates_rad_s:
            n = int(round(test.turns * TWO_PI / abs(r) / step))
            out.append(Segment("rate", test.outer_rad, test.inner_rad, test.axis, r, n))
    return tuple(out)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % TWO_PI - math.pi


def _displacement(accelerations: np.ndarray, step_s: float) -> float:
    """Angle covered from rest by a profile of per-step accelerations."""
    theta, _ = propagate(TurntableState(0.0, 0.0), accelerations, step_s)
    return float(theta[-1]) if theta.size else 0.0


@dataclass
class Timeline:
    """Per-step accelerations of both axes and the windows (first step index
    0-based, number of steps) of the segments."""

    accel_outer: np.ndarray
    accel_inner: np.ndarray
    windows: tuple[tuple[int, int], ...]
    start_angles_rad: np.ndarray  # (segments, 2): true (outer, inner) at each window start

    @property
    def n_steps(self) -> int:
        return int(self.accel_outer.shape[0])


def _move(nominal: float, true: float, plan: CalibrationPlan) -> np.ndarray:
    """A rest-to-rest move of the nominal length covering the true distance."""
    step = plan.step_s
    if nominal == 0.0:
        # a nudge of two steps: +a, -a covers a T^2
        return np.array([true / step**2, -true / step**2])
    profile = plan_move(nominal, plan.table.move_rate_rad_s, plan.table.move_acceleration_rad_s2, step)
    return profile * (true / nominal)


def build_timeline(plan: CalibrationPlan, errors: TableErrors | None = None) -> Timeline:
    """The table's motion through the plan, with the given errors (None: nominal)."""
    e = errors or TableErrors()
    step = plan.step_s
    settle = np.zeros(int(round(plan.table.settle_s / step)))
    parts_o: list[np.ndarray] = []
    parts_i: list[np.ndarray] = []
    windows = []
    starts = []
    n = 0
    nominal_o = nominal_i = 0.0  # commanded angles where the table stands (unwrapped)
    true_o = true_i = 0.0

    def add(a_o: np.ndarray, a_i: np.ndarray) -> None:
        nonlocal n
        length = max(a_o.shape[0], a_i.shape[0])
        parts_o.append(np.pad(a_o, (0, length - a_o.shape[0])))
        parts_i.append(np.pad(a_i, (0, length - a_i.shape[0])))
        n += length

    for k, seg in enumerate(segments(plan)):
        p_o, p_i = e.positioning(k)
        d_nom_o = _wrap(seg.outer_rad - nominal_o)
        d_nom_i = _wrap(seg.inner_rad - nominal_i)
        d_true_o = nominal_o + d_nom_o + e.outer_zero_rad + p_o - true_o
        d_true_i = nominal_i + d_nom_i + p_i - true_i
        add(_move(d_nom_o, d_true_o, plan), _move(d_nom_i, d_true_i, plan))
        nominal_o += d_nom_o
        nominal_i += d_nom_i
        true_o += d_true_o
        true_i += d_true_i
        add(settle, settle)
        if seg.kind == "static":
            windows.append((n, seg.window_steps))
            starts.append((true_o, true_i))
            add(np.zeros(seg.window_steps), np.zeros(0))
            continue
        spin_up = (plan_rate_change(0.0, seg.rate_rad_s, plan.table.move_acceleration_rad_s2, step)
                   * (1.0 + e.rate_error))
        hold = np.zeros(settle.shape[0] + seg.window_steps)
        spin_down = -spin_up
        profile = np.concatenate([spin_up, hold, spin_down])
        before_window = _displacement(np.concatenate([spin_up, settle]), step)
        travelled = _displacement(profile, step)
        window_start = n + spin_up.shape[0] + settle.shape[0]
        windows.append((window_start, seg.window_steps))
        if seg.axis == "outer":
            starts.append((true_o + before_window, true_i))
            add(profile, np.zeros(0))
            true_o += travelled
            nominal_o += _displacement(profile / (1.0 + e.rate_error), step)
        else:
            starts.append((true_o, true_i + before_window))
            add(np.zeros(0), profile)
            true_i += travelled
            nominal_i += _displacement(profile / (1.0 + e.rate_error), step)
    return Timeline(np.concatenate(parts_o), np.concatenate(parts_i), tuple(windows), np.array(starts, dtype=float))


# ---------------------------------------------------------------- physics


@dataclass(frozen=True)
class LabFrame:
    """The lab's earth rate and specific force in l, and the table's fixed rotations."""

    omega_ie_l: np.ndarray
    f_l: np.ndarray
    base: np.ndarray  # B
    nonorth: np.ndarray  # N


def lab_frame(plan: CalibrationPlan, errors: TableErrors | None = None) -> LabFrame:
    e = errors or TableErrors()
    g = float(earth.normal_gravity(plan.latitude_rad, plan.height_m)) + e.gravity_error
    return LabFrame(
        omega_ie_l=np.asarray(earth.earth_rate_n(plan.latitude_rad), dtype=float),
        f_l=np.array([0.0, 0.0, g]),
        base=rot_z(e.azimuth_rad) @ rot_x(e.levelling_rad),
        nonorth=rot_x(e.orthogonality_rad),
    )


def rates_and_forces(lab: LabFrame, phi_o, rate_o, phi_i, rate_i) -> tuple[np.ndarray, np.ndarray]:
    """omega_is_s and f_s (..., 3) at table angles and rates (arrays)."""
    c_s_l = lab.base @ rot_y(phi_o) @ lab.nonorth @ rot_z(phi_i)
    c_l_s = np.swapaxes(c_s_l, -1, -2)
    outer_axis_l = lab.base[:, 1]
    omega = c_l_s @ lab.omega_ie_l + np.asarray(rate_o)[..., None] * (c_l_s @ outer_axis_l)
    omega[..., 2] += rate_i
    return omega, c_l_s @ lab.f_l


def ideal_increments(plan: CalibrationPlan, timeline: Timeline, errors: TableErrors | None,
                     first: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Perfect gyro and accelerometer increments (3, n) of steps first..first+n-1,
    each step integrated by 3-point Gauss-Legendre (the angle is quadratic
    within a step, see turntable.py)."""
    lab = lab_frame(plan, errors)
    step = plan.step_s
    out_w = np.zeros((n, 3))
    out_f = np.zeros((n, 3))
    axes = []
    for accel in (timeline.accel_outer, timeline.accel_inner):
        state = TurntableState(0.0, 0.0)
        theta_all, omega_all = propagate(state, accel[: first + n], step)
        theta_prev = np.concatenate([[0.0], theta_all[:-1]])[first:]
        omega_prev = np.concatenate([[0.0], omega_all[:-1]])[first:]
        axes.append((theta_prev, omega_prev, accel[first:first + n]))
    (to, wo, ao), (ti, wi, ai) = axes
    for x, w in zip(_GL_X, _GL_W):
        tau = x * step
        omega, force = rates_and_forces(lab, to + wo * tau + 0.5 * ao * tau * tau, wo + ao * tau,
                                        ti + wi * tau + 0.5 * ai * tau * tau, wi + ai * tau)
        out_w += (w * step) * omega
        out_f += (w * step) * force
    return out_w.T, out_f.T


def _mean_rotation_transpose(rot, phi0: float, rate: float, duration: float) -> np.ndarray:
    """Mean over t in [0, duration] of R(phi0 + rate t)^T for R = rot_y or rot_z
    (entries linear in cos and sin, so their means give the exact mean)."""
    if rate == 0.0 or duration == 0.0:
        return rot(phi0).T
    span = rate * duration
    mean_c = (math.sin(phi0 + span) - math.sin(phi0)) / span
    mean_s = (math.cos(phi0) - math.cos(phi0 + span)) / span
    # R(phi) = cos*A + sin*S + P with A, S, P read off rot at 0 and pi/2
    r0 = rot(0.0)
    r90 = rot(math.pi / 2)
    r180 = rot(math.pi)
    p = 0.5 * (r0 + r180)
    a = r0 - p
    s = r90 - p
    return (mean_c * a + mean_s * s + p).T


def window_means(plan: CalibrationPlan, errors: TableErrors | None = None,
                 read_rates: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Exact mean omega_is_s and f_s (segments, 3) over each window, in closed
    form: static windows at fixed angles; rate windows a constant-rate turn
    about an axis fixed in both l and s.  With read_rates (the rates the lab
    read off the encoder, per segment) a window's rate is the read one less
    its reading error; without, the commanded one times (1 + rate_error)."""
    e = errors or TableErrors()
    lab = lab_frame(plan, e)
    step = plan.step_s
    settle = np.zeros(int(round(plan.table.settle_s / step)))
    omegas = []
    forces = []
    for k, seg in enumerate(segments(plan)):
        p_o, p_i = e.positioning(k)
        phi_o = seg.outer_rad + e.outer_zero_rad + p_o
        phi_i = seg.inner_rad + p_i
        rate = seg.rate_rad_s * (1.0 + e.rate_error) if read_rates is None else read_rates[k] - e.rate_reading(k)
        duration = seg.window_steps * step
        if seg.kind == "rate":
            spin_up = (plan_rate_change(0.0, seg.rate_rad_s, plan.table.move_acceleration_rad_s2, step)
                       * (1.0 + e.rate_error))
            before = _displacement(np.concatenate([spin_up, settle]), step)
            if seg.axis == "outer":
                phi_o += before
            else:
                phi_i += before
        b_t = lab.base.T
        n_t = lab.nonorth.T
        if seg.kind == "rate" and seg.axis == "outer":
            mean_ry_t = _mean_rotation_transpose(rot_y, phi_o, rate, duration)
            c_mean = rot_z(phi_i).T @ n_t @ mean_ry_t @ b_t
            omega = c_mean @ lab.omega_ie_l + rate * (rot_z(phi_i).T @ n_t @ np.array([0.0, 1.0, 0.0]))
        elif seg.kind == "rate":
            mean_rz_t = _mean_rotation_transpose(rot_z, phi_i, rate, duration)
            c_mean = mean_rz_t @ n_t @ rot_y(phi_o).T @ b_t
            omega = c_mean @ lab.omega_ie_l + np.array([0.0, 0.0, rate])
        else:
            c_mean = rot_z(phi_i).T @ n_t @ rot_y(phi_o).T @ b_t
            omega = c_mean @ lab.omega_ie_l
        omegas.append(omega)
        forces.append(c_mean @ lab.f_l)
    return np.array(omegas), np.array(forces)


# --------------------------------------------------------------- the IMU


@dataclass(frozen=True)
class TriadTruth:
    """The simulated truth of one triad: its error model (TriadConfig, as the
    navigation simulator takes it) and what that model lacks."""

    config: TriadConfig
    asymmetry: np.ndarray  # (3,) ratio: scale factor (1 + k +- a) for positive / negative input
    g_sensitivity: np.ndarray  # (3, 3) rad/s per m/s^2 (zero for accelerometers)

    @property
    def measurement_matrix(self) -> np.ndarray:
        """E with sensor output = E x (+ bias, asymmetry, ...)."""
        c = self.config
        m = measurement_matrix(c.alpha_rad, c.beta_rad, c.model)
        return np.diag(1.0 + np.asarray(c.scale_factor)) @ (np.eye(3) + np.asarray(c.misalignment_rad)) @ m


@dataclass(frozen=True)
class ImuTruth:
    gyro: TriadTruth
    accel: TriadTruth


def _draw_triad(drawing: TriadConfig, spec: TriadTruthSpec, rng: np.random.Generator, gyro: bool) -> TriadTruth:
    d_alpha, d_beta, k, a, b = (rng.standard_normal(3) for _ in range(5))
    g = rng.standard_normal((3, 3))
    config = replace(
        drawing,
        alpha_rad=vector3(np.asarray(drawing.alpha_rad) + spec.installation_rad * d_alpha),
        beta_rad=vector3(np.asarray(drawing.beta_rad) + spec.installation_rad * d_beta),
        scale_factor=vector3(spec.scale_factor * k),
        misalignment_rad=((0.0,) * 3,) * 3,  # the non-orthogonality is in alpha, beta
        bias=vector3(spec.bias * b),
        bias_instability=(0.0, 0.0, 0.0),  # the LS model assumes white noise (docs/calibration.md)
    )
    return TriadTruth(config, spec.asymmetry * a, spec.g_sensitivity * g if gyro else np.zeros((3, 3)))


def draw_imu_truth(plan: CalibrationPlan, rng: np.random.Generator) -> ImuTruth:
    """The unit under test: the drawing of plan.imu perturbed by the plan's spreads."""
    return ImuTruth(_draw_triad(plan.imu.gyro, plan.gyro_truth, rng, True),
                    _draw_triad(plan.imu.accel, plan.accel_truth, rng, False))


# ------------------------------------------------------------- a lab run


@dataclass
class LabRecord:
    """What a lab run logs: raw counts (n, 3) of both triads at the plan's
    rate and the window of every segment; and, simulated, the truth."""

    plan: CalibrationPlan
    gyro_counts: np.ndarray
    accel_counts: np.ndarray
    windows: tuple[tuple[int, int], ...]
    read_rates_rad_s: np.ndarray  # per segment: the rate read off the encoder over the window (0 for statics)
    table_errors: TableErrors
    truth: ImuTruth


def _measure(triad: SensorTriad, truth: TriadTruth, x: np.ndarray, f_mean: np.ndarray, first_step: int) -> np.ndarray:
    """Counts (n, 3) of increments x (3, n) of steps first_step, first_step + 1, ... (steps count from 1)."""
    e = truth.measurement_matrix
    extra = truth.asymmetry[:, None] * np.abs(e @ x)
    if np.any(truth.g_sensitivity != 0.0):
        extra += (truth.g_sensitivity @ f_mean) * triad.step_s
    if np.any(extra != 0.0):
        x = x + np.linalg.solve(e, extra)
    return triad.measure(np.ascontiguousarray(x.T), first_step)


def simulate(plan: CalibrationPlan, seed: int | None = None, chunk_steps: int = 100_000) -> LabRecord:
    """One lab run of the plan: table errors and IMU truth drawn from the seed
    (default: the plan's), counts from the simulator's sensor model."""
    streams = np.random.SeedSequence(plan.seed if seed is None else seed).spawn(6)
    rng = [np.random.Generator(np.random.SFC64(s)) for s in streams]
    errors = draw_errors(plan, rng[0])
    truth = draw_imu_truth(plan, rng[1])
    timeline = build_timeline(plan, errors)
    step = plan.step_s
    gyro = SensorTriad(truth.gyro.config, step, rng[2], rng[3])
    accel = SensorTriad(truth.accel.config, step, rng[4], rng[5])
    gyro_parts = []
    accel_parts = []
    for first in range(0, timeline.n_steps, chunk_steps):
        n = min(chunk_steps, timeline.n_steps - first)
        dtheta, dv = ideal_increments(plan, timeline, errors, first, n)
        f_mean = dv / step
        gyro_parts.append(_measure(gyro, truth.gyro, dtheta, f_mean, first + 1))
        accel_parts.append(_measure(accel, truth.accel, dv, f_mean, first + 1))
    read = true_rates(plan, errors) + errors.rate_reading_rad_s
    return LabRecord(plan, np.concatenate(gyro_parts), np.concatenate(accel_parts), timeline.windows, read, errors,
                     truth)
