"""A self-aligned HIL run's alignment result, from what the firmware
reported over MAVLink (ESTIMATOR_STATUS, NAMED_VALUE_FLOAT, ATTITUDE), and
the lines `rins hil` prints of it."""

from __future__ import annotations

import math

import numpy as np

from ...sim import scenario as sc
from ...sim.rotations import attitude_error_n, dcm_b_n_from_euler
from ...sim.trajectory import make_trajectory

ESTIMATOR_ATTITUDE = 1  # ESTIMATOR_STATUS_FLAGS: the attitude estimate is good (the firmware's NAV)


def _named_values_at(stream, time_boot_ms: int) -> dict[str, float]:
    return {m.name: m.value for m in stream.of_type("NAMED_VALUE_FLOAT") if m.time_boot_ms == time_boot_ms}


def alignment_from_telemetry(s: sc.Scenario, stream) -> dict:
    """A self-aligned run's result from what the firmware reported ({} when
    it did not self-align): NAV began at the first ESTIMATOR_STATUS with the
    attitude flag (to the alignment telemetry's period; the firmware's
    STATUSTEXT has it to the step), the coarse result at the first finite
    heading sigma (the filter's start); the vehicle (b-frame) attitude of
    ATTITUDE then against the truth, so the heading error includes the
    encoder's; the filter's sigmas and the bias estimates (s frame) of
    NAMED_VALUE_FLOAT at that instant, beside the residual biases of the truth."""
    from ...analysis.alignment_theory import residual_biases_s

    if not s.self_aligned:
        return {}
    estimator = stream.of_type("ESTIMATOR_STATUS")
    nav = [m for m in estimator if m.flags & ESTIMATOR_ATTITUDE]
    sigmas = [m for m in stream.of_type("NAMED_VALUE_FLOAT") if m.name == "hdg_sig" and math.isfinite(m.value)]
    if not estimator:
        return {}
    attitude = {m.time_boot_ms: m for m in stream.of_type("ATTITUDE")}
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)

    def errors_at(time_boot_ms: int) -> tuple[float, float, float] | None:
        a = attitude.get(time_boot_ms)
        if a is None:
            return None
        truth = traj.state(np.array([time_boot_ms / 1000.0]))
        est = dcm_b_n_from_euler(np.array([a.roll]), np.array([a.pitch]), np.array([a.yaw]))
        phi = attitude_error_n(est, truth.c_b_n)[0]
        return float(phi[0]), float(phi[1]), float(phi[2])

    period_s = (estimator[1].time_usec - estimator[0].time_usec) / 1e6 if len(estimator) > 1 else float("nan")
    out: dict = {"time_to_nav_s": float("nan"), "telemetry_period_s": period_s}
    if sigmas:
        coarse = errors_at(sigmas[0].time_boot_ms)
        out["coarse_end_s"] = sigmas[0].time_boot_ms / 1000.0
        if coarse is not None:
            out["coarse_heading_error_rad"] = coarse[2]
            out["coarse_tilt_error_rad"] = max(abs(coarse[0]), abs(coarse[1]))
    if nav:
        t_ms = int(nav[0].time_usec // 1000)
        out["time_to_nav_s"] = t_ms / 1000.0
        at_nav = errors_at(t_ms)
        if at_nav is not None:
            out["vehicle_tilt_error_rad"] = [at_nav[0], at_nav[1]]
            out["vehicle_heading_error_rad"] = at_nav[2]
        values = _named_values_at(stream, t_ms)
        deg = math.pi / 180.0
        out["heading_sigma_rad"] = values.get("hdg_sig", float("nan")) * deg
        out["tilt_sigma_rad"] = values.get("tilt_sig", float("nan")) * deg
        out["gyro_bias_estimate_rad_s"] = [values.get(f"gbias_{a}", float("nan")) * deg / 3600.0 for a in "xyz"]
        out["accel_bias_estimate_m_s2"] = [values.get(f"abias_{a}", float("nan")) * 1e-5 for a in "xyz"]
    eps, nabla = residual_biases_s(s)
    out["gyro_bias_truth_rad_s"] = [float(x) for x in eps]
    out["accel_bias_truth_m_s2"] = [float(x) for x in nabla]
    return out


def format_alignment_from_telemetry(name: str, a: dict) -> str:
    """The lines `rins hil` prints, in the units of the trade, like `rins sil`'s."""
    arcsec, arcmin, deg_h = math.pi / 180 / 3600, math.pi / 180 / 60, math.pi / 180 / 3600
    lines = [f"alignment of {name!r}: self-aligned (from the telemetry)"]
    t = a.get("time_to_nav_s", float("nan"))
    lines.append(f"  time to NAV          {t / 60:.2f} min (to the telemetry's {a['telemetry_period_s']:g} s)"
                 if math.isfinite(t) else "  time to NAV          not reached in the run")
    if "coarse_heading_error_rad" in a:
        lines.append(f"  coarse (at {a['coarse_end_s']:.0f} s)    vehicle heading error "
                     f"{a['coarse_heading_error_rad'] / arcmin:+.2f} arcmin, tilt error "
                     f"{a['coarse_tilt_error_rad'] / arcsec:.2f} arcsec")
    if "vehicle_heading_error_rad" in a:
        e, n = a["vehicle_tilt_error_rad"]
        lines.append(f"  at NAV: vehicle heading error {a['vehicle_heading_error_rad'] / arcmin:+.3f} arcmin "
                     f"(with the encoder's), filter sigma {a['heading_sigma_rad'] / arcsec:.3f} arcsec")
        lines.append(f"          vehicle tilt error E {e / arcsec:+.3f} N {n / arcsec:+.3f} arcsec, filter sigma "
                     f"{a['tilt_sigma_rad'] / arcsec:.3f} arcsec")
    if "gyro_bias_estimate_rad_s" in a:
        def listed(key: str, unit: float, digits: int) -> str:
            return " ".join(f"{x / unit:+.{digits}f}" for x in a[key])

        lines.append(f"          gyro bias (s) estimate {listed('gyro_bias_estimate_rad_s', deg_h, 5)} "
                     f"truth {listed('gyro_bias_truth_rad_s', deg_h, 5)} deg/h")
        lines.append(f"          accel bias (s) estimate {listed('accel_bias_estimate_m_s2', 1e-5, 3)} "
                     f"truth {listed('accel_bias_truth_m_s2', 1e-5, 3)} mGal")
    return "\n".join(lines)
