"""cos and sin of the turntable angle, in numpy: the same operations as
kernels.table_cos_sin_into (the simulator's own functions, not the C library's:
see kernels.py), element by element: the numpy reference's, held to the
compiled kernel's bits (the simulator itself calls the kernel)."""

from __future__ import annotations

import numpy as np

from .kernels import (
    COS_0,
    COS_1,
    COS_2,
    COS_3,
    COS_4,
    COS_5,
    PIO2_1,
    PIO2_2,
    PIO2_3,
    PIO2_4,
    SIN_0,
    SIN_1,
    SIN_2,
    SIN_3,
    SIN_4,
    SIN_5,
    TABLE_TRIG_LIMIT_RAD,
    TWO_OVER_PI,
)


def table_cos_sin(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos theta, sin theta), element-wise, as kernels.table_cos_sin_into."""
    x = np.asarray(theta, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):  # (a NaN, an infinity or a huge angle: replaced below)
        k = np.rint(x * TWO_OVER_PI)
        r = (((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3) - k * PIO2_4
        z = r * r
        sin_r = r + (r * z) * (SIN_0 + z * (SIN_1 + z * (SIN_2 + z * (SIN_3 + z * (SIN_4 + z * SIN_5)))))
        cos_r = (1.0 - 0.5 * z) + (z * z) * (COS_0 + z * (COS_1 + z * (COS_2 + z * (COS_3 + z * (COS_4
                                                                                             + z * COS_5)))))
        quadrant = np.where(np.abs(x) < TABLE_TRIG_LIMIT_RAD, k, 0.0).astype(np.int64) & 3
    cos_x = np.choose(quadrant, [cos_r, -sin_r, -cos_r, sin_r])
    sin_x = np.choose(quadrant, [sin_r, cos_r, -sin_r, -cos_r])
    beyond = ~(np.abs(x) < TABLE_TRIG_LIMIT_RAD)
    if np.any(beyond):
        with np.errstate(invalid="ignore"):  # (cos and sin of an infinity are NaN, as the library's)
            cos_x = np.where(beyond, np.cos(x), cos_x)
            sin_x = np.where(beyond, np.sin(x), sin_x)
    return cos_x, sin_x
