"""The outcome of a self-aligned start-up: errors against the truth, the
filter's own sigmas, the time to NAV (for a `rins sil` summary, and for the
24 h experiment's self-aligned variant).

    result = run_sil(with_self_alignment(scenario))
    summary = summarise_alignment(result)
    print(format_alignment(summary))      # what `rins sil` prints for a scenario with [alignment]

`rins analyze alignment SCENARIO.toml` runs a scenario (its [alignment]
table; one is added if it has none) and prints the summary with the
theoretical limits of docs/alignment.md (alignment_only_scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .. import core
from ..sim import scenario as sc
from ..sim.units import ARCMIN, ARCSEC, DEG, HOUR
from .alignment_theory import residual_biases_s, rotating_limit, static_limit


def with_self_alignment(scenario: sc.Scenario, **plan) -> sc.Scenario:
    """The scenario started by self-alignment (the [alignment] table's
    fields as keywords, SI; unset ones keep their defaults or the scenario's)."""
    base = scenario.alignment or sc.AlignmentConfig()
    return replace(scenario, alignment=replace(base, mode="self-align", **plan))


@dataclass
class AlignmentSummary:
    """Attitude errors are IMU (s-frame) phi angles in n unless said; rad, SI."""

    scenario: str
    self_aligned: bool
    time_to_nav_s: float  # NaN if the run ended before NAV
    flags: int
    coarse_end_s: float
    coarse_heading_error_rad: float
    coarse_tilt_error_rad: float  # the larger of |phi_E|, |phi_N|
    heading_error_rad: float  # at NAV
    tilt_error_rad: tuple[float, float]  # (phi_E, phi_N) at NAV
    vehicle_heading_error_rad: float  # b frame at NAV: adds the encoder's error
    heading_sigma_rad: float
    tilt_sigma_rad: float
    attitude_covariance_rad2: np.ndarray  # (3, 3) at NAV
    attitude_error_rad: np.ndarray  # (3,) at NAV
    gyro_bias_estimate_s: np.ndarray
    gyro_bias_truth_s: np.ndarray
    gyro_bias_sigma_s: np.ndarray
    accel_bias_estimate_s: np.ndarray
    accel_bias_truth_s: np.ndarray
    accel_bias_sigma_s: np.ndarray

    @property
    def nees(self) -> float:
        """Normalised estimation error squared of the attitude at NAV."""
        e = self.attitude_error_rad
        return float(e @ np.linalg.solve(self.attitude_covariance_rad2, e))


def summarise_alignment(result) -> AlignmentSummary:
    """Summary of a SilResult (rins.sil.run_sil) of a self-aligned scenario."""
    st = result.statuses
    s = result.scenario
    phase = st["phase"]
    nan = float("nan")
    after_coarse = np.flatnonzero(phase != core.PHASE_COARSE)
    at_nav = np.flatnonzero(phase == core.PHASE_NAV)
    k = int(at_nav[0]) if at_nav.size else phase.size - 1
    c = int(after_coarse[0]) if after_coarse.size else phase.size - 1
    imu = result.imu_attitude_error_n_rad
    eps_truth, nabla_truth = residual_biases_s(s)
    return AlignmentSummary(
        scenario=s.name,
        self_aligned=s.self_aligned,
        time_to_nav_s=float(st["time_to_nav_s"][k]) if at_nav.size else nan,
        flags=int(st["flags"][k]),
        coarse_end_s=float(result.time_s[c]),
        coarse_heading_error_rad=float(imu[c, 2]),
        coarse_tilt_error_rad=float(np.max(np.abs(imu[c, :2]))),
        heading_error_rad=float(imu[k, 2]),
        tilt_error_rad=(float(imu[k, 0]), float(imu[k, 1])),
        vehicle_heading_error_rad=float(result.attitude_error_n_rad[k, 2]),
        heading_sigma_rad=float(st["heading_sigma_rad"][k]),
        tilt_sigma_rad=float(st["tilt_sigma_rad"][k]),
        attitude_covariance_rad2=np.array(st["attitude_covariance_rad2"][k]),
        attitude_error_rad=np.array(imu[k]),
        gyro_bias_estimate_s=np.array(st["gyro_bias_estimate_rad_s"][k]),
        gyro_bias_truth_s=eps_truth,
        gyro_bias_sigma_s=np.array(st["gyro_bias_sigma_rad_s"][k]),
        accel_bias_estimate_s=np.array(st["accel_bias_estimate_m_s2"][k]),
        accel_bias_truth_s=nabla_truth,
        accel_bias_sigma_s=np.array(st["accel_bias_sigma_m_s2"][k]),
    )


def alignment_json(m: AlignmentSummary) -> dict:
    """The summary as JSON-ready values (SI; arrays as lists, NaN as null)."""
    def plain(v):
        if isinstance(v, np.ndarray):
            return [plain(x) for x in v.tolist()]
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    out = {f.name: plain(getattr(m, f.name)) for f in fields(m)}
    out["nees"] = plain(m.nees) if m.self_aligned else None
    return out


def _flags_text(flags: int) -> str:
    names = [(core.ALIGN_FLAG_THRESHOLDS_MET, "thresholds met"), (core.ALIGN_FLAG_FINE_TIMEOUT, "fine time-out"),
             (core.ALIGN_FLAG_COARSE_FAILED, "COARSE FAILED"), (core.ALIGN_FLAG_UPDATE_REJECTED, "updates rejected"),
             (core.ALIGN_FLAG_FILTER_RUNNING, "filter running (damped)")]
    return ", ".join(n for bit, n in names if flags & bit) or "-"


def format_alignment(m: AlignmentSummary) -> str:
    """A few lines in the units of the trade (arcsec, arcmin, deg/h, mGal)."""
    deg_h = DEG / HOUR
    lines = [f"alignment of {m.scenario!r}: " + ("self-aligned" if m.self_aligned else "attitude given")]
    if not m.self_aligned:
        return lines[0]
    nav = f"{m.time_to_nav_s / 60:.2f} min" if math.isfinite(m.time_to_nav_s) else "not reached in the run"
    lines += [
        f"  time to NAV          {nav}   ({_flags_text(m.flags)})",
        f"  coarse (at {m.coarse_end_s:.0f} s)    heading error {m.coarse_heading_error_rad / ARCMIN:+.2f} arcmin, "
        f"tilt error {m.coarse_tilt_error_rad / ARCSEC:.2f} arcsec",
        f"  at NAV: heading      error {m.heading_error_rad / ARCSEC:+.3f} arcsec, "
        f"filter sigma {m.heading_sigma_rad / ARCSEC:.3f} arcsec "
        f"(vehicle, with the encoder: {m.vehicle_heading_error_rad / ARCMIN:+.3f} arcmin)",
        f"          tilt         error E {m.tilt_error_rad[0] / ARCSEC:+.3f} "
        f"N {m.tilt_error_rad[1] / ARCSEC:+.3f} arcsec, "
        f"filter sigma {m.tilt_sigma_rad / ARCSEC:.3f} arcsec; attitude NEES {m.nees:.2f}",
        "          gyro bias (s) estimate " + " ".join(f"{x / deg_h:+.5f}" for x in m.gyro_bias_estimate_s)
        + " truth " + " ".join(f"{x / deg_h:+.5f}" for x in m.gyro_bias_truth_s)
        + " sigma " + " ".join(f"{x / deg_h:.5f}" for x in m.gyro_bias_sigma_s) + " deg/h",
        "          accel bias (s) estimate " + " ".join(f"{x / 1e-5:+.3f}" for x in m.accel_bias_estimate_s)
        + " truth " + " ".join(f"{x / 1e-5:+.3f}" for x in m.accel_bias_truth_s)
        + " sigma " + " ".join(f"{x / 1e-5:.3f}" for x in m.accel_bias_sigma_s) + " mGal",
    ]
    return "\n".join(lines)


def format_limits(s: sc.Scenario) -> str:
    """The theoretical limits for the scenario (static, and turning over its fine time)."""
    fine = (s.alignment or sc.AlignmentConfig()).fine_time_s
    st = static_limit(s)
    lines = [f"  limits: static gyrocompass heading {st.heading_rad / ARCSEC:+.2f} arcsec, "
             f"tilt E {st.tilt_east_rad / ARCSEC:+.3f} "
             f"N {st.tilt_north_rad / ARCSEC:+.3f} arcsec"]
    if fine > 0:
        r = rotating_limit(s, fine)
        lines.append(f"          turning table, {fine / 60:.0f} min: heading sigma {r.total_rad / ARCSEC:.3f} arcsec "
                     f"(gyro {r.gyro_rad / ARCSEC:.3f} = {r.axis_factor:.1f} x textbook {r.textbook_rad / ARCSEC:.3f}; "
                     f"accel {r.accel_rad / ARCSEC:.3f}); axis bias unestimated would cost "
                     f"{r.axis_bias_heading_rad / ARCSEC:+.2f} arcsec")
    return "\n".join(lines)


def alignment_only_scenario(s: sc.Scenario) -> sc.Scenario:
    """The scenario self-aligned (its plan, or the default one added) and cut
    to the alignment: coarse + fine time and one filter period."""
    if not s.self_aligned:
        s = with_self_alignment(s)
    plan = s.alignment
    assert plan is not None  # a self-aligned scenario has its [alignment] table
    return replace(s, duration_s=plan.coarse_time_s + plan.fine_time_s + plan.filter_period_s)


def alignment_record(result):
    """A self-aligned run: its alignment summary (SI, plain numbers: it
    travels from a batch worker and into JSON; reports convert), and the
    result cut to the free navigation from NAV on."""
    a = summarise_alignment(result)
    record = {
        "time_to_nav_s": a.time_to_nav_s,
        "heading_error_rad": a.heading_error_rad,
        "heading_sigma_rad": a.heading_sigma_rad,
        "vehicle_heading_error_rad": a.vehicle_heading_error_rad,
        "tilt_error_rad": [float(x) for x in a.tilt_error_rad],
        "tilt_sigma_rad": a.tilt_sigma_rad,
    }
    keep = result.time_s >= a.time_to_nav_s  # NaN (never in NAV): nothing kept
    cut = replace(result, time_s=result.time_s[keep], position_error_enu_m=result.position_error_enu_m[keep],
                  velocity_error_enu_mps=result.velocity_error_enu_mps[keep],
                  attitude_error_n_rad=result.attitude_error_n_rad[keep],
                  imu_attitude_error_n_rad=result.imu_attitude_error_n_rad[keep],
                  heading_error_rad=result.heading_error_rad[keep], solutions=result.solutions[keep],
                  statuses=result.statuses[keep] if result.statuses is not None else None)
    return record, cut
