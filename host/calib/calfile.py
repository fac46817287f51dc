"""Calibration files (TOML): what `rins calibrate` writes and a scenario's
`[navigation] calibration = "calib.toml"` hands to the firmware.

    format = "rins-calibration-1"
    plan = "scenarios/calibration/19-position.toml"   # where it came from
    source = "simulated lab run, seed 20100101"
    [gyro]
    lsb = "2e-05 arcsec"                 # the counts' unit the matrix refers to
    measurement_matrix = [[...], [...], [...]]   # K, dimensionless: row i = sensor axis i,
                                         # column j = s axis j; counts * lsb = K x + bias T
    measurement_matrix_sigma = [["0.3 ppm", ...], ...]
    bias = ["0.1 deg/h", ...]            # per sensor axis
    bias_sigma = [...]
    asymmetry = ["2 ppm", ...]           # estimated, not compensated by the core yet
    asymmetry_sigma = [...]
    [gyro.fit]  residual_rms = [...], chi2, dof
    [accel] ... the same, bias in mGal

A real lab writes the same file from its own estimates: K (or, from
alpha/beta and scale factors, K = diag(1 + k) (I + dC) M(alpha, beta)), the
bias, and the lsb the counts use.  Only format, measurement_matrix, bias and
lsb are needed; the sigmas and the fit are for the record.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from ..sim import units
from ..sim.scenario import ScenarioError, read_toml

FORMAT = "rins-calibration-1"
_UNITS = {"gyro": ("rate", "deg/h", "angle", "arcsec"), "accel": ("acceleration", "mGal", "speed", "m/s")}


@dataclass(frozen=True)
class TriadCalibration:
    """One triad's calibration, SI (bias rad/s or m/s^2, lsb rad or m/s per count)."""

    lsb: float
    measurement_matrix: np.ndarray  # (3, 3)
    bias: np.ndarray  # (3,)
    measurement_matrix_sigma: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    bias_sigma: np.ndarray = field(default_factory=lambda: np.zeros(3))
    asymmetry: np.ndarray = field(default_factory=lambda: np.zeros(3))
    asymmetry_sigma: np.ndarray = field(default_factory=lambda: np.zeros(3))
    residual_rms: np.ndarray = field(default_factory=lambda: np.zeros(3))
    chi2: float = 0.0
    dof: int = 0


@dataclass(frozen=True)
class Calibration:
    gyro: TriadCalibration
    accel: TriadCalibration
    plan: str = ""
    source: str = ""
    path: str = ""


def _quantities(values, dimension: str, unit: str) -> list[str]:
    return [f"{units.to_unit(float(v), dimension, unit)!r} {unit}" for v in np.ravel(values)]


def _to_toml(triad: str, t: TriadCalibration) -> dict[str, Any]:
    dim, unit, lsb_dim, lsb_unit = _UNITS[triad]
    ppm = lambda a: [_quantities(row, "ratio", "ppm") for row in np.atleast_2d(a)]  # noqa: E731
    return {
        "lsb": _quantities([t.lsb], lsb_dim, lsb_unit)[0],
        "measurement_matrix": [[float(x) for x in row] for row in t.measurement_matrix],
        "measurement_matrix_sigma": ppm(t.measurement_matrix_sigma),
        "bias": _quantities(t.bias, dim, unit),
        "bias_sigma": _quantities(t.bias_sigma, dim, unit),
        "asymmetry": ppm(t.asymmetry)[0],
        "asymmetry_sigma": ppm(t.asymmetry_sigma)[0],
        "fit": {"residual_rms": _quantities(t.residual_rms, dim, unit), "chi2": float(t.chi2), "dof": int(t.dof)},
    }


def write(path: str | Path, calibration: Calibration) -> None:
    doc = {
        "format": FORMAT,
        "plan": calibration.plan,
        "source": calibration.source,
        "gyro": _to_toml("gyro", calibration.gyro),
        "accel": _to_toml("accel", calibration.accel),
    }
    header = ("# IMU calibration (rins calibrate).  counts * lsb = K x + bias * T per triad:\n"
              "# K = measurement_matrix (row = sensor axis, column = s axis), docs/calibration.md.\n")
    Path(path).write_text(header + tomli_w.dumps(doc))


def _list(raw: Any, path: str, key: str, shape: tuple[int, ...], dimension: str | None) -> np.ndarray:
    from ..sim.scenario import Quantity, check_value

    array = np.asarray(raw, dtype=object) if isinstance(raw, list) else None
    if array is None or array.shape != shape:
        raise ScenarioError(path, key, f"expected {'x'.join(map(str, shape))} values")
    out = np.zeros(shape)
    for index in np.ndindex(shape):
        v = array[index]
        where = key + "".join(f"[{i}]" for i in index)
        if dimension is None:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ScenarioError(path, where, f"{v!r} is not a finite number")
            out[index] = float(v)
        else:
            spec = Quantity(dimension, -np.inf, np.inf, next(iter(units.UNITS[dimension])))
            out[index] = check_value(spec, v, path, where)
    return out


def _triad(doc: dict[str, Any], triad: str, path: str) -> TriadCalibration:
    from ..sim.scenario import Quantity, check_value

    raw = doc.get(triad)
    if not isinstance(raw, dict):
        raise ScenarioError(path, triad, "missing section")
    dim, _, lsb_dim, _ = _UNITS[triad]
    for needed in ("lsb", "measurement_matrix", "bias"):
        if needed not in raw:
            raise ScenarioError(path, f"{triad}.{needed}", "missing")
    lsb = check_value(Quantity(lsb_dim, 0.0, 1.0, _UNITS[triad][3], exclusive_lo=True), raw["lsb"], path,
                      f"{triad}.lsb")

    def optional(key: str, shape, dimension):
        return _list(raw[key], path, f"{triad}.{key}", shape, dimension) if key in raw else np.zeros(shape)

    fit = raw.get("fit", {})
    return TriadCalibration(
        lsb=lsb,
        measurement_matrix=_list(raw["measurement_matrix"], path, f"{triad}.measurement_matrix", (3, 3), None),
        bias=_list(raw["bias"], path, f"{triad}.bias", (3,), dim),
        measurement_matrix_sigma=optional("measurement_matrix_sigma", (3, 3), "ratio"),
        bias_sigma=optional("bias_sigma", (3,), dim),
        asymmetry=optional("asymmetry", (3,), "ratio"),
        asymmetry_sigma=optional("asymmetry_sigma", (3,), "ratio"),
        residual_rms=(_list(fit["residual_rms"], path, f"{triad}.fit.residual_rms", (3,), dim)
                      if isinstance(fit, dict) and "residual_rms" in fit else np.zeros(3)),
        chi2=float(fit.get("chi2", 0.0)) if isinstance(fit, dict) else 0.0,
        dof=int(fit.get("dof", 0)) if isinstance(fit, dict) else 0,
    )


def read(path: str | Path) -> Calibration:
    """Reads and checks a calibration file; ScenarioError names the file and key.
    The condition number of each matrix is checked against the core's own limit."""
    from .. import core

    p = str(path)
    doc = read_toml(Path(path), "calibration")
    if doc.get("format") != FORMAT:
        raise ScenarioError(p, "format", f"{doc.get('format')!r}: expected {FORMAT!r}")
    cal = Calibration(gyro=_triad(doc, "gyro", p), accel=_triad(doc, "accel", p),
                      plan=str(doc.get("plan", "")), source=str(doc.get("source", "")), path=p)
    limit = core.condition_limit()
    for name in ("gyro", "accel"):
        s = np.linalg.svd(getattr(cal, name).measurement_matrix, compute_uv=False)
        kappa = s[0] / s[-1] if s[-1] > 0 else np.inf
        if not kappa <= limit:
            raise ScenarioError(p, f"{name}.measurement_matrix",
                                f"ill-conditioned: condition number {kappa:.3g} > {limit:g} (the core's limit)")
    return cal


def from_estimates(result, plan_path: str, source: str) -> Calibration:
    """A Calibration from estimate.CalibrationResult."""
    triads = {}
    for name in ("gyro", "accel"):
        e = getattr(result, name)
        k_sigma = e.sigma[:9].reshape(3, 3)
        asym, asym_sigma = e.block("asymmetry", (3,))
        triads[name] = TriadCalibration(
            lsb=e.lsb, measurement_matrix=e.measurement_matrix.copy(), bias=e.bias.copy(),
            measurement_matrix_sigma=k_sigma, bias_sigma=e.sigma[9:12].copy(), asymmetry=asym,
            asymmetry_sigma=asym_sigma, residual_rms=np.sqrt(np.mean(e.residuals**2, axis=0)),
            chi2=e.chi2, dof=e.dof,
        )
    return Calibration(triads["gyro"], triads["accel"], plan=plan_path, source=source)
