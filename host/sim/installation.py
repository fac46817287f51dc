"""Installation geometry of a non-orthogonal triad (paper, Fig. 1 and Eq. 5).

Axis i has elevation alpha_i above the plane perpendicular to the rotation
axis and azimuth beta_i about it, from the vehicle's forward (roll) axis
towards its right (pitch) axis.  Eq. 5's columns, in the paper's axes
(X forward, Y up = rotation axis, Z right), are

    u_1 = ( cos a1 cos b1, sin a1,  cos a1 sin b1)
    u_i = (-cos ai cos bi, sin ai, -cos ai sin bi),   i = 2, 3

and in our s-frame (x right, y forward, z up; docs/frames.md) the same
vectors read (Z, X, Y).  Two measurement models (docs/installation-analysis.md):

    physical: sensor i measures u_i . x            -> M = rows u_i
    paper:    x = C p with C = [u_1 u_2 u_3] (Eq. 5) -> M = C^-1

This is the host's own implementation (numpy), independent of the C core's.
"""

from __future__ import annotations

import numpy as np

HORIZONTAL_SIGN = np.array([1.0, -1.0, -1.0])  # Eq. 5 negates the horizontal part of axes 2 and 3


def axes_paper_frame(alpha_rad, beta_rad) -> np.ndarray:
    """3x3 array, row i = u_i in the paper's (X forward, Y up, Z right) axes."""
    a = np.asarray(alpha_rad, dtype=float)
    b = np.asarray(beta_rad, dtype=float)
    return np.stack(
        [HORIZONTAL_SIGN * np.cos(a) * np.cos(b), np.sin(a), HORIZONTAL_SIGN * np.cos(a) * np.sin(b)], axis=-1
    )


def axes_s_frame(alpha_rad, beta_rad) -> np.ndarray:
    """3x3 array, row i = u_i in s = (right, forward, up)."""
    p = axes_paper_frame(alpha_rad, beta_rad)
    return p[..., [2, 0, 1]]


def measurement_matrix(alpha_rad, beta_rad, model: str = "physical") -> np.ndarray:
    """M with sensor outputs = M x for a true s-frame vector x."""
    rows_u = axes_s_frame(alpha_rad, beta_rad)
    if model == "physical":
        return rows_u
    if model == "paper":
        c = np.swapaxes(rows_u, -1, -2)  # columns u_i: Eq. 5's matrix
        if abs(np.linalg.det(c)) < 1e-300:
            raise ValueError("singular installation")
        return np.linalg.inv(c)
    raise ValueError(f"unknown installation model {model!r} (allowed: 'physical', 'paper')")


def condition_number(m: np.ndarray) -> float:
    """2-norm condition number; inf for a singular matrix."""
    s = np.linalg.svd(np.asarray(m, dtype=float), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
