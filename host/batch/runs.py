"""One run: a scenario, a seed and a variant label, keyed by those inputs.

    spec = RunSpec(scenario, variant="scheme3/paper/non-orthogonal-gyros", seed=4)
    outcome = execute_run(spec)          # here, or on a Dask worker

The key is a hash of everything the run's numbers depend on (the scenario's
physics with the seed, the variant label, what is measured), not of where
or when it runs: the same spec gives the same key and, on a worker with the
same library (fingerprint.py), the same bits.  The scenario's name,
description and file path are labels, not inputs, and are left out.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import socket
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..sim import scenario as sc
from ..sim.units import ARCMIN, NMI
from .fingerprint import Fingerprint, require

KEY_VERSION = 2  # bump when what a run measures changes: old results are then not reused
LABEL_FIELDS = ("name", "description", "path")

# The figures of one run: (column, unit, meaning).  Max |error| over the run
# unless said; horizontal = hypot(east, north).  Units at this edge as in the
# paper's Table 2 (m/s, n mile) and the reports (arcmin).
METRICS = (
    ("dVe_max_mps", "m/s", "max |east velocity error|"),
    ("dVn_max_mps", "m/s", "max |north velocity error|"),
    ("dPe_max_nmi", "n mile", "max |east position error|"),
    ("dPn_max_nmi", "n mile", "max |north position error|"),
    ("dV_h_max_mps", "m/s", "max horizontal velocity error"),
    ("dP_h_max_nmi", "n mile", "max horizontal position error"),
    ("dP_h_end_nmi", "n mile", "horizontal position error at the end"),
    ("heading_error_max_arcmin", "arcmin", "max |vehicle heading error| (yaw estimate - truth; host/io)"),
    ("heading_error_end_arcmin", "arcmin", "vehicle heading error at the end"),
    ("tilt_error_max_arcmin", "arcmin", "max tilt error, hypot(phi_e, phi_n)"),
    ("samples_rejected", "count", "IMU samples the core rejected"),
    ("encoder_rejected", "count", "encoder readings the core rejected"),
    ("saturated_samples", "count", "samples the simulated sensors saturated"),
)
# The attitude figures of every run's summary (host/io/navigation.SUMMARY_KEYS) among the METRICS.
ATTITUDE_KEYS = ("heading_error_max_arcmin", "heading_error_end_arcmin", "tilt_error_max_arcmin")


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    raise TypeError(f"cannot key a {type(value).__name__}")


def scenario_inputs(scenario: sc.Scenario) -> dict:
    """The scenario's physics as plain data (floats exact: JSON writes the
    shortest text that reads back to the same double)."""
    data = dataclasses.asdict(scenario)
    for f in LABEL_FIELDS:
        data.pop(f)
    return data


@dataclass(frozen=True)
class RunSpec:
    """A run: the scenario (with `seed` in place of its own when given), and a
    variant label that groups runs (e.g. "scheme3/mc2", "sweep").  series_every_s
    > 0 also returns the error series decimated to that interval."""

    scenario: sc.Scenario
    variant: str = ""
    seed: int | None = None
    series_every_s: float = 0.0
    key: str = field(init=False, compare=False)

    def __post_init__(self) -> None:
        if self.seed is not None and self.seed != self.scenario.seed:
            object.__setattr__(self, "scenario", replace(self.scenario, seed=self.seed))
        object.__setattr__(self, "seed", self.scenario.seed)
        text = json.dumps({"v": KEY_VERSION, "scenario": scenario_inputs(self.scenario), "variant": self.variant,
                           "series_every_s": self.series_every_s}, sort_keys=True, default=_jsonable)
        object.__setattr__(self, "key", hashlib.sha256(text.encode()).hexdigest()[:24])


@dataclass
class RunOutcome:
    key: str
    variant: str
    metrics: dict[str, float]
    series: dict[str, np.ndarray] | None
    wall_s: float
    cpu_s: float
    worker: str  # host:pid
    alignment: dict | None = None  # self-aligned runs: analysis.alignment.alignment_record


def series_from_result(result, every: int = 1) -> dict[str, np.ndarray]:
    """The error series of a SilResult (decimated by `every` outputs), in the
    output vocabulary's columns (host/io/vocabulary.py: attitude in arcmin)."""
    sl = slice(every - 1, None, every)
    pos = result.position_error_enu_m[sl]
    vel = result.velocity_error_enu_mps[sl]
    att = result.attitude_error_n_rad[sl] / ARCMIN
    return {
        "time_s": result.time_s[sl],
        "dPe_m": pos[:, 0], "dPn_m": pos[:, 1],
        "dVe_mps": vel[:, 0], "dVn_mps": vel[:, 1],
        "phi_e_arcmin": att[:, 0], "phi_n_arcmin": att[:, 1], "phi_u_arcmin": att[:, 2],
        "heading_error_arcmin": result.heading_error_rad[sl] / ARCMIN,
    }


def run_metrics(result) -> dict[str, float]:
    """The METRICS of a SilResult; the attitude ones are those of every run's
    summary (host/io/navigation.summarise, at the SIL's resolution)."""
    from ..io.navigation import summarise
    from ..io.vocabulary import SIL_RESOLUTION

    attitude = summarise(series_from_result(result), SIL_RESOLUTION)
    pos, vel = result.position_error_enu_m, result.velocity_error_enu_mps
    m = result.max_abs()
    dp_h = np.hypot(pos[:, 0], pos[:, 1])
    dv_h = np.hypot(vel[:, 0], vel[:, 1])
    return {
        "dVe_max_mps": m["dVe_max_mps"],
        "dVn_max_mps": m["dVn_max_mps"],
        "dPe_max_nmi": m["dPe_max_m"] / NMI,
        "dPn_max_nmi": m["dPn_max_m"] / NMI,
        "dV_h_max_mps": float(dv_h.max(initial=0.0)),
        "dP_h_max_nmi": float(dp_h.max(initial=0.0)) / NMI,
        "dP_h_end_nmi": float(dp_h[-1]) / NMI if dp_h.size else 0.0,
        **{k: attitude[k] for k in ATTITUDE_KEYS},
        "samples_rejected": int(result.samples_rejected),
        "encoder_rejected": int(result.encoder_rejected),
        "saturated_samples": int(result.saturated_samples),
    }


def execute_run(spec: RunSpec, expected: Fingerprint | None = None, threads: int = 1) -> RunOutcome:
    """Runs one spec through the SIL pipeline (one thread by default: a batch
    worker is one core).  With `expected`, first refuses a process whose
    library or sources differ (fingerprint.FingerprintMismatch)."""
    from ..sil import run_sil

    if expected is not None:
        require(expected)
    t0, c0 = time.perf_counter(), time.process_time()
    result = run_sil(spec.scenario, threads=threads)
    alignment = None
    if spec.scenario.self_aligned:  # its figures, and the errors of the free navigation from NAV on
        from ..analysis.alignment import alignment_record

        alignment, result = alignment_record(result)
        if not math.isfinite(alignment["time_to_nav_s"]):
            # no free navigation to measure: a failed point, not one of zero errors
            raise RuntimeError(f"the self-alignment never reached NAV in the run's {spec.scenario.duration_s:g} s")
    series = None
    if spec.series_every_s > 0:
        every = max(1, int(round(spec.series_every_s * spec.scenario.navigation.output_rate_hz)))
        series = series_from_result(result, every)
    metrics = run_metrics(result)
    return RunOutcome(spec.key, spec.variant, metrics, series, time.perf_counter() - t0, time.process_time() - c0,
                      f"{socket.gethostname()}:{os.getpid()}", alignment)
