"""Navigation states and their errors in the vocabulary's columns, and the
one summary every run prints (SIL, HIL, replay): position, velocity,
heading and tilt errors.

States come in SI (NavStates); tables go out in the columns' units
(vocabulary.NAVIGATION_COLUMNS, ERROR_COLUMNS).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..sim import earth
from ..sim.rotations import attitude_error_n, dcm_b_n_from_euler, quat_to_dcm
from ..sim.units import ARCMIN, DEG, NMI
from .vocabulary import decimals, shown


@dataclass
class NavStates:
    """Position, velocity and attitude at n instants (SI, ENU, aerospace Euler angles)."""

    latitude_rad: np.ndarray
    longitude_rad: np.ndarray
    height_m: np.ndarray
    velocity_enu_mps: np.ndarray  # (n, 3)
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray
    c_b_n: np.ndarray | None = None  # (n, 3, 3); from the Euler angles when None

    def __post_init__(self) -> None:
        if self.c_b_n is None:
            self.c_b_n = dcm_b_n_from_euler(self.roll_rad, self.pitch_rad, self.yaw_rad)

    @classmethod
    def from_solutions(cls, solutions: np.ndarray) -> NavStates:
        """The core's solutions (core.SOLUTION_DTYPE)."""
        return cls(solutions["latitude_rad"], solutions["longitude_rad"], solutions["height_m"],
                   solutions["velocity_enu_mps"], solutions["roll_rad"], solutions["pitch_rad"], solutions["yaw_rad"],
                   quat_to_dcm(solutions["q_b_n"]))

    @classmethod
    def from_truth(cls, truth) -> NavStates:
        """A trajectory's TruthState."""
        return cls(truth.latitude_rad, truth.longitude_rad, truth.height_m, truth.velocity_enu,
                   truth.roll_rad, truth.pitch_rad, truth.yaw_rad, truth.c_b_n)

    @property
    def dcm(self) -> np.ndarray:
        """C_b_n, (n, 3, 3): given, or made from the Euler angles in __post_init__."""
        assert self.c_b_n is not None
        return self.c_b_n

    def take(self, index) -> NavStates:
        return NavStates(self.latitude_rad[index], self.longitude_rad[index], self.height_m[index],
                         self.velocity_enu_mps[index], self.roll_rad[index], self.pitch_rad[index],
                         self.yaw_rad[index], self.dcm[index])


def wrap_pi(angle_rad):
    """Angles to (-pi, pi]."""
    a = np.asarray(angle_rad, dtype=float)
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def navigation_table(time_s, s: NavStates) -> dict[str, np.ndarray]:
    """vocabulary.NAVIGATION_COLUMNS of the states."""
    v = np.asarray(s.velocity_enu_mps, dtype=float).reshape(-1, 3)
    return {
        "time_s": np.asarray(time_s, dtype=float),
        "lat_deg": np.asarray(s.latitude_rad) / DEG, "lon_deg": np.asarray(s.longitude_rad) / DEG,
        "height_m": np.asarray(s.height_m, dtype=float),
        "ve_mps": v[:, 0], "vn_mps": v[:, 1], "vu_mps": v[:, 2],
        "roll_deg": wrap_pi(s.roll_rad) / DEG, "pitch_deg": np.asarray(s.pitch_rad) / DEG,
        "yaw_deg": wrap_pi(s.yaw_rad) / DEG,
    }


def error_table(time_s, estimate: NavStates, truth: NavStates) -> dict[str, np.ndarray]:
    """vocabulary.ERROR_COLUMNS: estimate - truth in ENU, phi of Eq. 9, heading."""
    pos = earth.position_error_m(estimate.latitude_rad, estimate.longitude_rad, estimate.height_m,
                                 truth.latitude_rad, truth.longitude_rad, truth.height_m).reshape(-1, 3)
    vel = (np.asarray(estimate.velocity_enu_mps) - np.asarray(truth.velocity_enu_mps)).reshape(-1, 3)
    phi = attitude_error_n(estimate.dcm, truth.dcm).reshape(-1, 3) / ARCMIN
    heading = wrap_pi(np.asarray(estimate.yaw_rad) - np.asarray(truth.yaw_rad)).reshape(-1) / ARCMIN
    return {
        "time_s": np.asarray(time_s, dtype=float).reshape(-1),
        "dPe_m": pos[:, 0], "dPn_m": pos[:, 1], "dPu_m": pos[:, 2],
        "dVe_mps": vel[:, 0], "dVn_mps": vel[:, 1], "dVu_mps": vel[:, 2],
        "phi_e_arcmin": phi[:, 0], "phi_n_arcmin": phi[:, 1], "phi_u_arcmin": phi[:, 2],
        "heading_error_arcmin": heading,
    }


# ------------------------------------------------------------------ summary

SUMMARY_KEYS = ("outputs", "duration_s", "dPe_max_m", "dPn_max_m", "dPh_max_m", "dPh_max_nmi", "dPh_end_m",
                "dVe_max_mps", "dVn_max_mps", "dVh_max_mps", "heading_error_max_arcmin", "heading_error_end_arcmin",
                "tilt_error_max_arcmin")


def _max_abs(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else 0.0


def summary_resolution(resolution: Mapping[str, float]) -> dict[str, float]:
    """The resolution of each summary figure, from its columns'."""
    r = resolution
    return {"duration_s": r["time_s"], "dPe_max_m": r["dPe_m"], "dPn_max_m": r["dPn_m"], "dPh_max_m": r["dPe_m"],
            "dPh_max_nmi": r["dPe_m"] / NMI, "dPh_end_m": r["dPe_m"],
            "dVe_max_mps": r["dVe_mps"], "dVn_max_mps": r["dVn_mps"], "dVh_max_mps": r["dVe_mps"],
            "heading_error_max_arcmin": r["heading_error_arcmin"],
            "heading_error_end_arcmin": r["heading_error_arcmin"],
            "tilt_error_max_arcmin": r["phi_e_arcmin"]}


class RunningSummary:
    """summarise()'s figures of an error table that comes in chunks: the
    maxima, the last values and the row count, whatever the table's length
    in constant memory (a 24 h HIL run's summary without its table)."""

    MAXIMA = ("dPe_max_m", "dPn_max_m", "dPh_max_m", "dVe_max_mps", "dVn_max_mps", "dVh_max_mps",
              "heading_error_max_arcmin", "tilt_error_max_arcmin")

    def __init__(self) -> None:
        self.rows = 0
        self.maxima = dict.fromkeys(self.MAXIMA, 0.0)
        self.last = {"duration_s": 0.0, "dPh_end_m": 0.0, "heading_error_end_arcmin": 0.0}

    def add(self, errors: Mapping[str, np.ndarray]) -> RunningSummary:
        """One chunk of rows (the error table's columns), in order."""
        e = errors
        n = len(e["time_s"])
        if n == 0:
            return self
        dp_h = np.hypot(e["dPe_m"], e["dPn_m"])
        chunk = {"dPe_max_m": _max_abs(e["dPe_m"]), "dPn_max_m": _max_abs(e["dPn_m"]), "dPh_max_m": _max_abs(dp_h),
                 "dVe_max_mps": _max_abs(e["dVe_mps"]), "dVn_max_mps": _max_abs(e["dVn_mps"]),
                 "dVh_max_mps": _max_abs(np.hypot(e["dVe_mps"], e["dVn_mps"])),
                 "heading_error_max_arcmin": _max_abs(e["heading_error_arcmin"]),
                 "tilt_error_max_arcmin": _max_abs(np.hypot(e["phi_e_arcmin"], e["phi_n_arcmin"]))}
        # max(), not a comparison: a NaN (a bug upstream) shows in the figures instead of hiding
        self.maxima = {k: float(np.max([self.maxima[k], chunk[k]])) for k in self.MAXIMA}
        self.last = {"duration_s": float(e["time_s"][-1]), "dPh_end_m": float(dp_h[-1]),
                     "heading_error_end_arcmin": float(e["heading_error_arcmin"][-1])}
        self.rows += n
        return self

    def result(self, resolution: Mapping[str, float]) -> dict:
        """The figures (SUMMARY_KEYS), each rounded to its resolution."""
        m = self.maxima
        raw = {"duration_s": self.last["duration_s"], "dPe_max_m": m["dPe_max_m"], "dPn_max_m": m["dPn_max_m"],
               "dPh_max_m": m["dPh_max_m"], "dPh_max_nmi": m["dPh_max_m"] / NMI, "dPh_end_m": self.last["dPh_end_m"],
               "dVe_max_mps": m["dVe_max_mps"], "dVn_max_mps": m["dVn_max_mps"], "dVh_max_mps": m["dVh_max_mps"],
               "heading_error_max_arcmin": m["heading_error_max_arcmin"],
               "heading_error_end_arcmin": self.last["heading_error_end_arcmin"],
               "tilt_error_max_arcmin": m["tilt_error_max_arcmin"]}
        res = summary_resolution(resolution)
        out: dict = {"outputs": self.rows}
        out.update({k: round(v, decimals(res[k])) for k, v in raw.items()})
        return out


def summarise(errors: Mapping[str, np.ndarray], resolution: Mapping[str, float]) -> dict:
    """The figures of a run's error table (max |.| over the run, the horizontal
    ones of the vector, the heading error's max and last value), each rounded
    to its resolution.  The same keys for every kind of run."""
    return RunningSummary().add(errors).result(resolution)


def format_summary(summary: Mapping, resolution: Mapping[str, float]) -> str:
    """The one line of figures every run prints (never more digits than they mean)."""
    r = summary_resolution(resolution)

    def f(key: str) -> str:
        return shown(summary[key], r[key])

    return (f"max |dPe| {f('dPe_max_m')} m, |dPn| {f('dPn_max_m')} m (horizontal {f('dPh_max_m')} m = "
            f"{f('dPh_max_nmi')} n mile); max |dVe| {f('dVe_max_mps')} m/s, |dVn| {f('dVn_max_mps')} m/s; "
            f"heading error max {f('heading_error_max_arcmin')} arcmin (end {f('heading_error_end_arcmin')}), "
            f"tilt max {f('tilt_error_max_arcmin')} arcmin")
