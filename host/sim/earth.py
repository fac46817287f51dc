"""WGS-84 earth model in numpy (the host's own, independent of the C core).

Frames: n = ENU.  Normal gravity by Somigliana's closed form in its
textbook shape (a g_e cos^2 L + b g_p sin^2 L) / sqrt(a^2 cos^2 L + b^2 sin^2 L)
with the second-order height correction of NIMA TR8350.2 Eq. 4-3.
"""

from __future__ import annotations

import numpy as np

A = 6378137.0
F = 1.0 / 298.257223563
B = A * (1.0 - F)
E2 = F * (2.0 - F)
OMEGA_IE = 7.292115e-5
GM = 3.986004418e14
GAMMA_EQUATOR = 9.7803253359
GAMMA_POLE = 9.8321849378
M_RATIO = OMEGA_IE**2 * A**2 * B / GM


def radius_meridian(lat):
    s = np.sin(lat)
    w = 1.0 - E2 * s * s
    return A * (1.0 - E2) / (w * np.sqrt(w))


def radius_prime_vertical(lat):
    s = np.sin(lat)
    return A / np.sqrt(1.0 - E2 * s * s)


def normal_gravity(lat, h=0.0):
    c2 = np.cos(lat) ** 2
    s2 = np.sin(lat) ** 2
    g0 = (A * GAMMA_EQUATOR * c2 + B * GAMMA_POLE * s2) / np.sqrt(A * A * c2 + B * B * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


def earth_rate_n(lat):
    """(..., 3) earth rate in ENU."""
    lat = np.asarray(lat, dtype=float)
    return np.stack([np.zeros_like(lat), OMEGA_IE * np.cos(lat), OMEGA_IE * np.sin(lat)], axis=-1)


def transport_rate_n(lat, h, v_enu):
    """(..., 3) transport rate in ENU for ENU velocity (..., 3)."""
    v = np.asarray(v_enu, dtype=float)
    rm = radius_meridian(lat) + h
    rn = radius_prime_vertical(lat) + h
    return np.stack([-v[..., 1] / rm, v[..., 0] / rn, v[..., 0] * np.tan(lat) / rn], axis=-1)


def position_error_m(lat, lon, h, lat_ref, lon_ref, h_ref):
    """(east, north, up) metres of (lat, lon, h) relative to the reference, for
    small differences (local radii at the reference)."""
    dlon = (np.asarray(lon) - np.asarray(lon_ref) + np.pi) % (2 * np.pi) - np.pi
    east = dlon * (radius_prime_vertical(lat_ref) + h_ref) * np.cos(lat_ref)
    north = (np.asarray(lat) - np.asarray(lat_ref)) * (radius_meridian(lat_ref) + h_ref)
    return np.stack([east, north, np.asarray(h) - np.asarray(h_ref)], axis=-1)
