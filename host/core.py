"""Thin ctypes binding of the C navigation core (build/librins.so).

The structs below mirror firmware/include/rins/rins_nav.h field for field;
`load_library` checks their sizes against the library's own sizeof so that a
mismatch is an immediate error, not silent garbage.  The binding does no
validation of its own: the core validates, and `ConfigError` carries the
core's field name and allowed range (rins_status_field / rins_status_range).
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .build_lock import make_lock

REPO_ROOT = Path(__file__).resolve().parent.parent

INSTALLATION_PHYSICAL = 0
INSTALLATION_PAPER_EQ5 = 1
CALIBRATION_ANGLES = 0  # rins_calibration_form_t: alpha/beta + scale factor + misalignment
CALIBRATION_MATRIX = 1  # a full calibrated measurement matrix
VERTICAL_HOLD = 0
VERTICAL_FREE = 1

HEALTH_IMU_SAMPLE_REJECTED = 0x01
HEALTH_ENCODER_INVALID = 0x02
HEALTH_VERTICAL_FREE = 0x04
HEALTH_STATE_INVALID = 0x08  # a step would have left a NaN or diverged state: not committed

STARTUP_GIVEN_ATTITUDE = 0
STARTUP_SELF_ALIGN = 1
AFTER_ALIGN_FREE_INERTIAL = 0
AFTER_ALIGN_DAMPED = 1
PHASE_COARSE = 0
PHASE_FINE = 1
PHASE_NAV = 2
PHASE_NAMES = {PHASE_COARSE: "COARSE", PHASE_FINE: "FINE", PHASE_NAV: "NAV"}
MEASURE_VELOCITY = 1
MEASURE_DISPLACEMENT = 2
ALIGN_FLAG_SELF_ALIGN = 0x01
ALIGN_FLAG_FILTER_RUNNING = 0x02
ALIGN_FLAG_THRESHOLDS_MET = 0x04
ALIGN_FLAG_FINE_TIMEOUT = 0x08
ALIGN_FLAG_COARSE_FAILED = 0x10
ALIGN_FLAG_UPDATE_REJECTED = 0x20

RINS_OK = 0
RINS_ERR_SAMPLE_NOT_FINITE = -60
RINS_ERR_SAMPLE_OUT_OF_RANGE = -61
RINS_ERR_ENCODER_NOT_FINITE = -62
RINS_ERR_ENCODER_OUT_OF_RANGE = -64
RINS_ERR_STATE_INVALID = -65

_c_double3 = ctypes.c_double * 3


class TriadConfig(ctypes.Structure):
    """rins_triad_config_t: installation and calibration of one triad (SI, rad)."""

    _fields_ = [
        ("alpha_rad", _c_double3),
        ("beta_rad", _c_double3),
        ("model", ctypes.c_int),
        ("lsb", _c_double3),
        ("scale_factor_error", _c_double3),
        ("misalignment_rad", _c_double3 * 3),
        ("bias", _c_double3),
        ("form", ctypes.c_int),
        ("measurement_matrix", _c_double3 * 3),
    ]


class NavConfig(ctypes.Structure):
    """rins_nav_config_t."""

    _fields_ = [
        ("step_s", ctypes.c_double),
        ("gyro", TriadConfig),
        ("accel", TriadConfig),
        ("latitude_rad", ctypes.c_double),
        ("longitude_rad", ctypes.c_double),
        ("height_m", ctypes.c_double),
        ("velocity_enu_mps", _c_double3),
        ("roll_rad", ctypes.c_double),
        ("pitch_rad", ctypes.c_double),
        ("yaw_rad", ctypes.c_double),
        ("encoder_angle_rad", ctypes.c_double),
        ("encoder_delay_s", ctypes.c_double),
        ("vertical_mode", ctypes.c_int),
    ]


class SensorSpec(ctypes.Structure):
    """rins_sensor_spec_t: data-sheet errors of a triad, per sensor axis (SI)."""

    _fields_ = [("random_walk", _c_double3), ("bias_sigma", _c_double3), ("bias_instability", _c_double3)]


class AlignmentPlan(ctypes.Structure):
    """rins_alignment_plan_t (SI, rad)."""

    _fields_ = [
        ("coarse_time_s", ctypes.c_double),
        ("fine_time_s", ctypes.c_double),
        ("fine_min_time_s", ctypes.c_double),
        ("heading_sigma_threshold_rad", ctypes.c_double),
        ("tilt_sigma_threshold_rad", ctypes.c_double),
        ("after", ctypes.c_int),
        ("filter_period_s", ctypes.c_double),
        ("measurement_period_s", ctypes.c_double),
        ("measurements", ctypes.c_uint32),
        ("velocity_sigma_mps", ctypes.c_double),
        ("displacement_sigma_m", ctypes.c_double),
        ("initial_tilt_sigma_rad", ctypes.c_double),
        ("initial_heading_sigma_rad", ctypes.c_double),
        ("gyro", SensorSpec),
        ("accel", SensorSpec),
        ("correlation_time_s", ctypes.c_double),
    ]


class InsConfig(ctypes.Structure):
    """rins_ins_config_t: the navigation configuration, start-up mode and alignment plan."""

    _fields_ = [("nav", NavConfig), ("startup", ctypes.c_int), ("alignment", AlignmentPlan)]


class InsStatus(ctypes.Structure):
    """rins_ins_status_t: alignment phase, flags, filter sigmas and bias estimates."""

    _fields_ = [
        ("phase", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("phase_time_s", ctypes.c_double),
        ("time_to_nav_s", ctypes.c_double),
        ("attitude_sigma_rad", _c_double3),
        ("heading_sigma_rad", ctypes.c_double),
        ("tilt_sigma_rad", ctypes.c_double),
        ("velocity_sigma_mps", _c_double3),
        ("position_sigma_m", _c_double3),
        ("gyro_bias_sigma_rad_s", _c_double3),
        ("accel_bias_sigma_m_s2", _c_double3),
        ("gyro_bias_estimate_rad_s", _c_double3),
        ("accel_bias_estimate_m_s2", _c_double3),
        ("attitude_covariance_rad2", _c_double3 * 3),
        ("filter_updates", ctypes.c_uint64),
        ("filter_updates_rejected", ctypes.c_uint64),
        ("velocity_innovation_sigmas", ctypes.c_double),
        ("position_horizontal_innovation_sigmas", ctypes.c_double),
        ("position_vertical_innovation_sigmas", ctypes.c_double),
    ]


class ImuSample(ctypes.Structure):
    """rins_imu_sample_t."""

    _fields_ = [
        ("gyro_counts", _c_double3),
        ("accel_counts", _c_double3),
        ("encoder_angle_rad", ctypes.c_double),
    ]


class Solution(ctypes.Structure):
    """rins_solution_t."""

    _fields_ = [
        ("time_s", ctypes.c_double),
        ("latitude_rad", ctypes.c_double),
        ("longitude_rad", ctypes.c_double),
        ("height_m", ctypes.c_double),
        ("velocity_enu_mps", _c_double3),
        ("q_s_n", ctypes.c_double * 4),
        ("q_b_n", ctypes.c_double * 4),
        ("roll_rad", ctypes.c_double),
        ("pitch_rad", ctypes.c_double),
        ("yaw_rad", ctypes.c_double),
        ("encoder_angle_rad", ctypes.c_double),
        ("encoder_rate_rad_s", ctypes.c_double),
        ("omega_is_s_rad_s", _c_double3),
        ("f_s_m_s2", _c_double3),
        ("health", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("steps", ctypes.c_uint64),
        ("samples_rejected", ctypes.c_uint64),
        ("encoder_rejected", ctypes.c_uint64),
    ]


class SilTally(ctypes.Structure):
    """rins_sil_tally_t."""

    _fields_ = [
        ("steps", ctypes.c_uint64),
        ("samples_rejected", ctypes.c_uint64),
        ("encoder_rejected", ctypes.c_uint64),
        ("outputs", ctypes.c_uint64),
    ]


SOLUTION_DTYPE = np.dtype(Solution)
INS_STATUS_DTYPE = np.dtype(InsStatus)


class ConfigError(ValueError):
    """The core rejected a configuration field.

    Attributes: code (negative rins_status_t), field (e.g. "gyro.alpha_rad"),
    index (axis 0..2 or None), allowed (the accepted range in words)."""

    def __init__(self, code: int, field: str, index: int | None, allowed: str):
        self.code = code
        self.field = field
        self.index = index
        self.allowed = allowed
        where = f"{field}[{index}]" if index is not None else field
        super().__init__(f"invalid navigation configuration: {where} (status {code}); allowed: {allowed}")


def library_path() -> Path:
    """build/librins.so of this checkout, or $RINS_LIB."""
    override = os.environ.get("RINS_LIB")
    return Path(override) if override else REPO_ROOT / "build" / "librins.so"


class LibraryUnavailable(OSError):
    """The navigation core library is missing or older than the core's
    sources, and cannot be (re)built here; the message is one line saying
    what to do.  (An OSError: the command line reports it as an environment
    problem, exit 3.)"""


def core_sources(root: Path = REPO_ROOT) -> list[Path]:
    """The files librins.so is built from (the Makefile's CORE_SRC and CORE_HDR)."""
    return sorted([*root.glob("firmware/src/core/*.c"), *root.glob("firmware/src/core/*.h"),
                   *root.glob("firmware/include/rins/*.h")])


def stale_because(library: Path, root: Path = REPO_ROOT) -> str | None:
    """Why `library` does not reflect the core's sources under `root` (missing,
    or older than the newest source), or None when it is up to date."""
    if not library.exists():
        return f"{library} is missing"
    built = library.stat().st_mtime_ns
    newer = [src for src in core_sources(root) if src.stat().st_mtime_ns > built]
    if newer:
        names = ", ".join(str(p.relative_to(root)) for p in newer[:2]) + (" ..." if len(newer) > 2 else "")
        return f"{library} is older than {names}"
    return None


def ensure_library(path: Path | None = None, root: Path = REPO_ROOT) -> Path:
    """The library, rebuilt first when it is missing or stale: `make lib` when
    this is a checkout with a Makefile and make is on the PATH (under the
    build lock, build_lock.py: one make at a time in the checkout), else
    LibraryUnavailable.  $RINS_LIB names a library used as it is."""
    path = library_path() if path is None else path
    if "RINS_LIB" in os.environ and path == library_path():
        if not path.exists():
            raise LibraryUnavailable(f"RINS_LIB={path}: no such file")
        return path
    reason = stale_because(path, root)
    if reason is None:
        return path
    make = shutil.which("make")
    if not (root / "Makefile").exists() or make is None:
        raise LibraryUnavailable(f"{reason} and cannot be rebuilt here (no {'Makefile' if make else 'make'}): "
                                 "run 'make lib'")
    path.parent.mkdir(parents=True, exist_ok=True)
    with make_lock(root):
        if stale_because(path, root) is not None:  # another process may have built it meanwhile
            done = subprocess.run([make, "-s", "-C", str(root), "lib"], capture_output=True, text=True)
            if done.returncode != 0:
                first = next((line for line in done.stderr.splitlines() if "error" in line),
                             done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "make failed")
                raise LibraryUnavailable(f"{reason}; 'make lib' failed: {first.strip()}")
    reason = stale_because(path, root)
    if reason is not None:
        raise LibraryUnavailable(f"{reason} even after 'make lib'")
    return path


# Every ctypes mirror of a public struct, by its C name (rins_sil_sizeof).
MIRRORS: dict[str, type] = {}


@functools.lru_cache(maxsize=1)
def load_library() -> ctypes.CDLL:
    """Loads the core once, rebuilt first if it is missing or older than the
    core's sources (ensure_library), and checks every struct mirror's size
    against the library's own sizeof."""
    path = ensure_library()
    lib = ctypes.CDLL(str(path))
    _vp, _sz = ctypes.c_void_p, ctypes.c_size_t
    signatures = {
        # name: (argument types, result type)
        "rins_nav_config_default": ([ctypes.POINTER(NavConfig)], None),
        "rins_nav_init": ([_vp, ctypes.POINTER(NavConfig)], ctypes.c_int),
        "rins_nav_step": ([_vp, ctypes.POINTER(ImuSample)], ctypes.c_int),
        "rins_nav_get_solution": ([_vp, ctypes.POINTER(Solution)], None),
        "rins_nav_config_error_index": ([_vp], ctypes.c_int),
        "rins_status_field": ([ctypes.c_int], ctypes.c_char_p),
        "rins_status_range": ([ctypes.c_int], ctypes.c_char_p),
        "rins_sil_run": ([_vp, _vp, _vp, _vp, _sz, _sz, _vp, _sz, ctypes.POINTER(SilTally)], ctypes.c_int),
        "rins_ins_config_default": ([ctypes.POINTER(InsConfig)], None),
        "rins_ins_init": ([_vp, ctypes.POINTER(InsConfig)], ctypes.c_int),
        "rins_ins_step": ([_vp, ctypes.POINTER(ImuSample)], ctypes.c_int),
        "rins_ins_get_solution": ([_vp, ctypes.POINTER(Solution)], None),
        "rins_ins_get_status": ([_vp, ctypes.POINTER(InsStatus)], None),
        "rins_ins_config_error_index": ([_vp], ctypes.c_int),
        "rins_triad_condition_limit": ([], ctypes.c_double),
        "rins_sil_ins_run": ([_vp, _vp, _vp, _vp, _sz, _sz, _vp, _vp, _sz, ctypes.POINTER(SilTally)], ctypes.c_int),
        "rins_sil_sizeof": ([ctypes.c_char_p], ctypes.c_uint32),
        "rins_telemetry_compute": ([_vp, ctypes.POINTER(TelemetryOrigin), _vp], None),
    }
    for name, (argtypes, restype) in signatures.items():
        getattr(lib, name).argtypes = argtypes
        getattr(lib, name).restype = restype
    for name in ("rins_nav_sizeof_state", "rins_ins_sizeof_state"):
        getattr(lib, name).argtypes = []
        getattr(lib, name).restype = ctypes.c_uint32
    for c_name, struct in MIRRORS.items():
        size = lib.rins_sil_sizeof(c_name.encode())
        if ctypes.sizeof(struct) != size:
            raise RuntimeError(f"{struct.__name__} mirror has {ctypes.sizeof(struct)} bytes, the library's "
                               f"{c_name} {size} ({path}; host/core.py and the C header differ)")
    return lib


def condition_limit() -> float:
    """The core's bound on kappa_2 of the matrix a triad inverts (one constant,
    RINS_INSTALLATION_CONDITION_LIMIT, read from the library)."""
    return float(load_library().rins_triad_condition_limit())


def status_field(code: int) -> str:
    return load_library().rins_status_field(code).decode()


def status_range(code: int) -> str:
    return load_library().rins_status_range(code).decode()


def default_config() -> NavConfig:
    """The core's own defaults (the paper's case, orthogonal, at rest)."""
    config = NavConfig()
    load_library().rins_nav_config_default(ctypes.byref(config))
    return config


def default_ins_config() -> InsConfig:
    """The core's INS defaults: the navigation defaults, GIVEN attitude, and
    the default alignment plan (used when the start-up is switched to SELF_ALIGN)."""
    config = InsConfig()
    load_library().rins_ins_config_default(ctypes.byref(config))
    return config


def _batch_arrays(gyro_counts, accel_counts, encoder_angle_rad, output_every: int):
    gyro = np.ascontiguousarray(gyro_counts, dtype=np.float64)
    accel = np.ascontiguousarray(accel_counts, dtype=np.float64)
    encoder = np.ascontiguousarray(encoder_angle_rad, dtype=np.float64)
    n = encoder.shape[0]
    if gyro.shape != (n, 3) or accel.shape != (n, 3):
        raise ValueError(f"expected counts of shape ({n}, 3), got {gyro.shape} and {accel.shape}")
    if output_every < 1:
        raise ValueError("output_every must be >= 1")
    return gyro, accel, encoder, n


@dataclass
class RunResult:
    """Solutions written during a batch call, and what the steps reported."""

    solutions: np.ndarray  # structured, SOLUTION_DTYPE
    steps: int
    samples_rejected: int
    encoder_rejected: int


class _CoreInstance:
    """State storage and the calls common to the core's instances; `_api`
    is the C prefix (rins_nav: the navigation core; rins_ins: the INS)."""

    _api = ""

    def __init__(self, config):
        self._lib = load_library()
        # Eight-byte aligned storage for the C state struct.
        n_words = (getattr(self._lib, f"{self._api}_sizeof_state")() + 7) // 8
        self._state = (ctypes.c_uint64 * n_words)()
        self.config = config
        self.reset()

    def reset(self) -> None:
        """(Re)initialises from self.config; raises ConfigError on a bad field."""
        code = getattr(self._lib, f"{self._api}_init")(self._state, ctypes.byref(self.config))
        if code != RINS_OK:
            index = self._config_error_index()
            raise ConfigError(code, status_field(code), index, status_range(code))

    def _config_error_index(self) -> int | None:
        index = int(getattr(self._lib, f"{self._api}_config_error_index")(self._state))
        return index if index >= 0 else None

    def step(self, gyro_counts, accel_counts, encoder_angle_rad: float) -> int:
        sample = ImuSample(_c_double3(*gyro_counts), _c_double3(*accel_counts), encoder_angle_rad)
        return int(getattr(self._lib, f"{self._api}_step")(self._state, ctypes.byref(sample)))

    def solution(self) -> Solution:
        sol = Solution()
        getattr(self._lib, f"{self._api}_get_solution")(self._state, ctypes.byref(sol))
        return sol


class Navigator(_CoreInstance):
    """One instance of the navigation core (its state lives in this object)."""

    _api = "rins_nav"

    def __init__(self, config: NavConfig):
        super().__init__(config)

    def run(
        self,
        gyro_counts: np.ndarray,
        accel_counts: np.ndarray,
        encoder_angle_rad: np.ndarray,
        output_every: int = 1,
    ) -> RunResult:
        """Steps over n samples (arrays n x 3, n x 3, n) in one C call; returns
        the solutions taken whenever the core's step count is a multiple of
        output_every (so chunked calls line up with one long call)."""
        gyro, accel, encoder, n = _batch_arrays(gyro_counts, accel_counts, encoder_angle_rad, output_every)
        max_out = n // output_every + 1
        out = np.zeros(max_out, dtype=SOLUTION_DTYPE)
        tally = SilTally()
        code = self._lib.rins_sil_run(self._state, gyro.ctypes.data, accel.ctypes.data, encoder.ctypes.data, n,
                                      output_every, out.ctypes.data, max_out, ctypes.byref(tally))
        if code != RINS_OK:
            raise RuntimeError(f"rins_sil_run failed: {status_field(code)} ({code})")
        return RunResult(out[: tally.outputs], int(tally.steps), int(tally.samples_rejected),
                         int(tally.encoder_rejected))


@dataclass
class InsRunResult(RunResult):
    """RunResult with the alignment status at each output."""

    statuses: np.ndarray  # structured, INS_STATUS_DTYPE


class Ins(_CoreInstance):
    """One instance of the INS: start-up modes and alignment around the core."""

    _api = "rins_ins"

    def __init__(self, config: InsConfig):
        super().__init__(config)

    def status(self) -> InsStatus:
        st = InsStatus()
        self._lib.rins_ins_get_status(self._state, ctypes.byref(st))
        return st

    def run(self, gyro_counts: np.ndarray, accel_counts: np.ndarray, encoder_angle_rad: np.ndarray,
            output_every: int = 1) -> InsRunResult:
        """As Navigator.run, with the alignment status beside each solution."""
        gyro, accel, encoder, n = _batch_arrays(gyro_counts, accel_counts, encoder_angle_rad, output_every)
        max_out = n // output_every + 1
        out = np.zeros(max_out, dtype=SOLUTION_DTYPE)
        statuses = np.zeros(max_out, dtype=INS_STATUS_DTYPE)
        tally = SilTally()
        code = self._lib.rins_sil_ins_run(self._state, gyro.ctypes.data, accel.ctypes.data, encoder.ctypes.data, n,
                                          output_every, out.ctypes.data, statuses.ctypes.data, max_out,
                                          ctypes.byref(tally))
        if code != RINS_OK:
            raise RuntimeError(f"rins_sil_ins_run failed: {status_field(code)} ({code})")
        k = int(tally.outputs)
        return InsRunResult(out[:k], int(tally.steps), int(tally.samples_rejected), int(tally.encoder_rejected),
                            statuses[:k])


class TelemetryOrigin(ctypes.Structure):
    """rins_telemetry_origin_t."""

    _fields_ = [("latitude_rad", ctypes.c_double), ("longitude_rad", ctypes.c_double), ("height_m", ctypes.c_double)]


class Telemetry(ctypes.Structure):
    """rins_telemetry_t: a solution in MAVLink's units and frames."""

    _fields_ = [
        ("time_boot_ms", ctypes.c_uint32),
        ("roll_rad", ctypes.c_float),
        ("pitch_rad", ctypes.c_float),
        ("yaw_rad", ctypes.c_float),
        ("roll_rate_rad_s", ctypes.c_float),
        ("pitch_rate_rad_s", ctypes.c_float),
        ("yaw_rate_rad_s", ctypes.c_float),
        ("q_frd_ned", ctypes.c_float * 4),
        ("lat_e7", ctypes.c_int32),
        ("lon_e7", ctypes.c_int32),
        ("alt_mm", ctypes.c_int32),
        ("relative_alt_mm", ctypes.c_int32),
        ("vx_cm_s", ctypes.c_int16),
        ("vy_cm_s", ctypes.c_int16),
        ("vz_cm_s", ctypes.c_int16),
        ("heading_cdeg", ctypes.c_uint16),
        ("x_m", ctypes.c_float),
        ("y_m", ctypes.c_float),
        ("z_m", ctypes.c_float),
        ("vx_m_s", ctypes.c_float),
        ("vy_m_s", ctypes.c_float),
        ("vz_m_s", ctypes.c_float),
        ("acc_frd_m_s2", ctypes.c_float * 3),
        ("gyro_frd_rad_s", ctypes.c_float * 3),
        ("turntable_angle_deg", ctypes.c_float),
        ("turntable_rate_deg_s", ctypes.c_float),
    ]


TELEMETRY_DTYPE = np.dtype(Telemetry)


def telemetry(solutions: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """The core's own conversion (rins_telemetry_compute) of solutions to what
    MAVLink carries, so that SIL results compare bit for bit with the firmware's."""
    fn = load_library().rins_telemetry_compute
    sols = np.ascontiguousarray(solutions, dtype=SOLUTION_DTYPE)
    out = np.zeros(sols.shape[0], dtype=TELEMETRY_DTYPE)
    o = TelemetryOrigin(*origin)
    base_in = sols.ctypes.data
    base_out = out.ctypes.data
    for i in range(sols.shape[0]):
        fn(base_in + i * SOLUTION_DTYPE.itemsize, ctypes.byref(o), base_out + i * TELEMETRY_DTYPE.itemsize)
    return out


MIRRORS.update({
    "rins_triad_config_t": TriadConfig, "rins_nav_config_t": NavConfig, "rins_imu_sample_t": ImuSample,
    "rins_solution_t": Solution, "rins_sensor_spec_t": SensorSpec, "rins_alignment_plan_t": AlignmentPlan,
    "rins_ins_config_t": InsConfig, "rins_ins_status_t": InsStatus, "rins_sil_tally_t": SilTally,
    "rins_telemetry_origin_t": TelemetryOrigin, "rins_telemetry_t": Telemetry,
})
