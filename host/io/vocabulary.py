"""One vocabulary for every table a run writes or reads (docs/outputs.md).

Column names are `<quantity>_<unit suffix>`; the suffix says the unit, and
one suffix means one unit everywhere (SIL, HIL, replay, plots):

    suffix  unit      suffix  unit       suffix  unit
    s       s         rad     rad        radps   rad/s
    m       m         deg     deg        degps   deg/s
    nmi     n mile    arcmin  arcmin     degph   deg/h
    mps     m/s       arcsec  arcsec     count   sensor counts (lsb)
    mps2    m/s^2     g       g          mgal    mGal

Frames: every vector column is ENU (x east, y north, z up), the core's n
frame (docs/frames.md); MAVLink's NED values are converted on the way in
(host/io/mavlink.py).  Attitude is aerospace roll, pitch, yaw (yaw = heading,
clockwise from north).  Errors are estimate - truth; phi is the attitude
error of Eq. 9, C_est = (I - [phi x]) C_true.

Each table has a resolution per column: what the numbers mean (the core's
doubles are good to far below a millimetre, MAVLink carries centimetres per
second and 1e-7 degree).  Files carry values rounded to it, printed
summaries never show more digits than it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim import units


@dataclass(frozen=True)
class Unit:
    suffix: str
    dimension: str | None  # units.py dimension; None for counts
    unit: str  # units.py spelling (or "count")


UNITS: dict[str, Unit] = {u.suffix: u for u in (
    Unit("s", "time", "s"),
    Unit("m", "length", "m"),
    Unit("nmi", "length", "nmi"),
    Unit("mps", "speed", "m/s"),
    Unit("mps2", "acceleration", "m/s^2"),
    Unit("g", "acceleration", "g"),
    Unit("mgal", "acceleration", "mGal"),
    Unit("rad", "angle", "rad"),
    Unit("deg", "angle", "deg"),
    Unit("arcmin", "angle", "arcmin"),
    Unit("arcsec", "angle", "arcsec"),
    Unit("radps", "rate", "rad/s"),
    Unit("degps", "rate", "deg/s"),
    Unit("degph", "rate", "deg/h"),
    Unit("count", None, "count"),
)}

def unit_of(name: str) -> Unit:
    """The unit a column name's suffix declares (the longest suffix that
    matches), or KeyError naming the suffixes allowed."""
    stem, _, suffix = name.rpartition("_")
    if stem and suffix in UNITS:
        return UNITS[suffix]
    raise KeyError(f"column {name!r} has no unit suffix; allowed suffixes: {', '.join('_' + s for s in UNITS)}")


def to_si(name: str, values) -> np.ndarray:
    """A column's values in SI (counts stay counts)."""
    u = unit_of(name)
    x = np.asarray(values, dtype=float)
    return x if u.dimension is None else x * units.UNITS[u.dimension][u.unit]


def from_si(name: str, values_si) -> np.ndarray:
    """SI values in the unit of the column `name`."""
    u = unit_of(name)
    x = np.asarray(values_si, dtype=float)
    return x if u.dimension is None else x / units.UNITS[u.dimension][u.unit]


def decimals(resolution: float) -> int:
    """Decimal places that show a value to `resolution` (0.01 -> 2)."""
    if not resolution > 0:
        return 9
    return max(0, int(math.ceil(-math.log10(resolution) - 1e-9)))


def shown(value: float, resolution: float, significant: int = 4) -> str:
    """A number for people: about `significant` digits, never more decimals
    than its resolution."""
    if not math.isfinite(value):
        return str(value)
    magnitude = int(math.floor(math.log10(abs(value)))) if value != 0 else 0
    places = min(decimals(resolution), max(0, significant - 1 - magnitude))
    return f"{value:.{places}f}"


@dataclass(frozen=True)
class Column:
    name: str
    description: str

    @property
    def unit(self) -> Unit:
        return unit_of(self.name)


FRAME = ("ENU (x east, y north, z up; the core's n frame, docs/frames.md); attitude aerospace roll, pitch, "
         "yaw (yaw = heading clockwise from north); MAVLink NED values converted")
ERROR_DEFINITION = "estimate - truth; phi: C_est = (I - [phi x]) C_true (Eq. 9), in n"

TIME = Column("time_s", "time since the start of the run (t_k = k T)")

ERROR_COLUMNS = (
    TIME,
    Column("dPe_m", "position error east"),
    Column("dPn_m", "position error north"),
    Column("dPu_m", "height error"),
    Column("dVe_mps", "velocity error east"),
    Column("dVn_mps", "velocity error north"),
    Column("dVu_mps", "velocity error up"),
    Column("phi_e_arcmin", "attitude error phi, east"),
    Column("phi_n_arcmin", "attitude error phi, north"),
    Column("phi_u_arcmin", "attitude error phi, up (a positive phi_u is a positive heading error)"),
    Column("heading_error_arcmin", "heading (yaw) estimate - truth, wrapped to (-180, 180] deg"),
)

NAVIGATION_COLUMNS = (
    TIME,
    Column("lat_deg", "latitude (WGS-84)"),
    Column("lon_deg", "longitude"),
    Column("height_m", "ellipsoidal height"),
    Column("ve_mps", "velocity east"),
    Column("vn_mps", "velocity north"),
    Column("vu_mps", "velocity up"),
    Column("roll_deg", "roll"),
    Column("pitch_deg", "pitch"),
    Column("yaw_deg", "yaw (heading, clockwise from north)"),
)

# What the numbers of each source mean (in the column's unit).
SIL_RESOLUTION = {
    "time_s": 1e-4, "dPe_m": 1e-4, "dPn_m": 1e-4, "dPu_m": 1e-4, "dVe_mps": 1e-6, "dVn_mps": 1e-6, "dVu_mps": 1e-6,
    "phi_e_arcmin": 1e-4, "phi_n_arcmin": 1e-4, "phi_u_arcmin": 1e-4, "heading_error_arcmin": 1e-4,
    "lat_deg": 1e-9, "lon_deg": 1e-9, "height_m": 1e-4, "ve_mps": 1e-6, "vn_mps": 1e-6, "vu_mps": 1e-6,
    "roll_deg": 1e-7, "pitch_deg": 1e-7, "yaw_deg": 1e-7,
}
# MAVLink: GLOBAL_POSITION_INT lat/lon 1e-7 deg (1.1 cm), alt mm, velocity
# cm/s; ATTITUDE float32 radians (about 2e-7 rad, 7e-4 arcmin at pi).
MAVLINK_RESOLUTION = {
    "time_s": 1e-3, "dPe_m": 0.01, "dPn_m": 0.01, "dPu_m": 0.001, "dVe_mps": 0.01, "dVn_mps": 0.01, "dVu_mps": 0.01,
    "phi_e_arcmin": 1e-3, "phi_n_arcmin": 1e-3, "phi_u_arcmin": 1e-3, "heading_error_arcmin": 1e-3,
    "lat_deg": 1e-7, "lon_deg": 1e-7, "height_m": 1e-3, "ve_mps": 0.01, "vn_mps": 0.01, "vu_mps": 0.01,
    "roll_deg": 1e-5, "pitch_deg": 1e-5, "yaw_deg": 1e-5,
}
