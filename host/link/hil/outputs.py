"""What a HIL run leaves behind and reports: the firmware's telemetry and the
truth as CSV, and the navigation errors of the telemetry against the truth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...sim import earth
from ...sim import scenario as sc
from ...sim.rotations import attitude_error_n, dcm_b_n_from_euler
from ...sim.trajectory import make_trajectory


def nav_errors_from_telemetry(s: sc.Scenario, stream) -> dict:
    """Max navigation errors of what the firmware reported, against the truth."""
    pos = stream.of_type("GLOBAL_POSITION_INT")
    if not pos:
        return {}
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
    t = np.array([m.time_boot_ms for m in pos]) / 1000.0
    truth = traj.state(t)
    lat = np.radians(np.array([m.lat for m in pos]) / 1e7)
    lon = np.radians(np.array([m.lon for m in pos]) / 1e7)
    err = earth.position_error_m(lat, lon, truth.height_m, truth.latitude_rad, truth.longitude_rad, truth.height_m)
    vel = np.stack([[m.vy / 100.0, m.vx / 100.0, -m.vz / 100.0] for m in pos]) - truth.velocity_enu
    att = stream.of_type("ATTITUDE")
    att_err = 0.0
    if att:
        ta = np.array([m.time_boot_ms for m in att]) / 1000.0
        tr = traj.state(ta)
        est = dcm_b_n_from_euler(np.array([m.roll for m in att]), np.array([m.pitch for m in att]), np.array([m.yaw for m in att]))
        att_err = float(np.max(np.linalg.norm(attitude_error_n(est, tr.c_b_n), axis=1)))
    return {
        "dPe_max_m": float(np.max(np.abs(err[:, 0]))),
        "dPn_max_m": float(np.max(np.abs(err[:, 1]))),
        "dVe_max_mps": float(np.max(np.abs(vel[:, 0]))),
        "dVn_max_mps": float(np.max(np.abs(vel[:, 1]))),
        "attitude_max_arcmin": att_err / (math.pi / 180 / 60),
    }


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

    out: dict = {"time_to_nav_s": float("nan"), "telemetry_period_s": (estimator[1].time_usec - estimator[0].time_usec) / 1e6
                 if len(estimator) > 1 else float("nan")}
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
        lines.append(f"  coarse (at {a['coarse_end_s']:.0f} s)    vehicle heading error {a['coarse_heading_error_rad'] / arcmin:+.2f} "
                     f"arcmin, tilt error {a['coarse_tilt_error_rad'] / arcsec:.2f} arcsec")
    if "vehicle_heading_error_rad" in a:
        e, n = a["vehicle_tilt_error_rad"]
        lines.append(f"  at NAV: vehicle heading error {a['vehicle_heading_error_rad'] / arcmin:+.3f} arcmin (with the encoder's), "
                     f"filter sigma {a['heading_sigma_rad'] / arcsec:.3f} arcsec")
        lines.append(f"          vehicle tilt error E {e / arcsec:+.3f} N {n / arcsec:+.3f} arcsec, filter sigma "
                     f"{a['tilt_sigma_rad'] / arcsec:.3f} arcsec")
    if "gyro_bias_estimate_rad_s" in a:
        lines.append("          gyro bias (s) estimate " + " ".join(f"{x / deg_h:+.5f}" for x in a["gyro_bias_estimate_rad_s"])
                     + " truth " + " ".join(f"{x / deg_h:+.5f}" for x in a["gyro_bias_truth_rad_s"]) + " deg/h")
        lines.append("          accel bias (s) estimate " + " ".join(f"{x / 1e-5:+.3f}" for x in a["accel_bias_estimate_m_s2"])
                     + " truth " + " ".join(f"{x / 1e-5:+.3f}" for x in a["accel_bias_truth_m_s2"]) + " mGal")
    return "\n".join(lines)


def _write_telemetry_csv(path: Path, stream) -> None:
    """One row per GLOBAL_POSITION_INT with the ATTITUDE of the same time."""
    att = {m.time_boot_ms: m for m in stream.of_type("ATTITUDE")}
    with open(path, "w") as f:
        f.write("time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg\n")
        for m in stream.of_type("GLOBAL_POSITION_INT"):
            a = att.get(m.time_boot_ms)
            rpy = (math.degrees(a.roll), math.degrees(a.pitch), math.degrees(a.yaw)) if a else (math.nan,) * 3
            f.write(f"{m.time_boot_ms / 1000:.3f},{m.lat / 1e7:.7f},{m.lon / 1e7:.7f},{m.alt / 1000:.3f},"
                    f"{m.vx / 100:.2f},{m.vy / 100:.2f},{m.vz / 100:.2f},{rpy[0]:.6f},{rpy[1]:.6f},{rpy[2]:.6f}\n")


def _write_truth_csv(path: Path, s: sc.Scenario) -> None:
    """The truth trajectory once a second."""
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
    t = np.arange(0, int(s.duration_s) + 1, 1.0)
    tr = traj.state(t)
    with open(path, "w") as f:
        f.write("time_s,lat_deg,lon_deg,height_m,ve_mps,vn_mps,vu_mps,roll_deg,pitch_deg,yaw_deg\n")
        for i in range(t.size):
            f.write(f"{t[i]:.3f},{math.degrees(tr.latitude_rad[i]):.9f},{math.degrees(tr.longitude_rad[i]):.9f},"
                    f"{tr.height_m[i]:.4f},{tr.velocity_enu[i, 0]:.5f},{tr.velocity_enu[i, 1]:.5f},{tr.velocity_enu[i, 2]:.5f},"
                    f"{math.degrees(tr.roll_rad[i]):.6f},{math.degrees(tr.pitch_rad[i]):.6f},{math.degrees(tr.yaw_rad[i]):.6f}\n")


def write_outputs(out_dir: Path, s: sc.Scenario, stream) -> dict:
    """telemetry.csv and truth.csv in out_dir; returns {what: path}."""
    files = {}
    path = out_dir / "telemetry.csv"
    _write_telemetry_csv(path, stream)
    files["telemetry_csv"] = str(path)
    path = out_dir / "truth.csv"
    _write_truth_csv(path, s)
    files["truth_csv"] = str(path)
    return files
