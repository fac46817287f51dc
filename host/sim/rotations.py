"""Attitude helpers in numpy, vectorised over a leading axis.

Frames (docs/frames.md): n = ENU, b = RFU (x right, y forward, z up); Euler
angles are aerospace (yaw about down, pitch about right, roll about forward;
yaw = heading clockwise from north).  C_a_b maps a-coordinates to b.
"""

from __future__ import annotations

import numpy as np


def dcm_b_n_from_euler(roll, pitch, yaw) -> np.ndarray:
    """C_b_n (RFU -> ENU), shape (..., 3, 3), from aerospace Euler angles.

    The columns are the body's right, forward and up axes in ENU, taken from
    the NED direction cosine matrix of Titterton & Weston (Eq. 3.47)."""
    roll, pitch, yaw = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (roll, pitch, yaw)))
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    # NED components (n, e, d) of the body forward, right and down axes
    fwd = (cp * cy, cp * sy, -sp)
    right = (-cr * sy + sr * sp * cy, cr * cy + sr * sp * sy, sr * cp)
    down = (sr * sy + cr * sp * cy, -sr * cy + cr * sp * sy, cr * cp)
    c = np.empty(roll.shape + (3, 3))
    # ENU = (e, n, -d); RFU columns = right, forward, -down
    for col, (vec, sign) in enumerate(((right, 1.0), (fwd, 1.0), (down, -1.0))):
        c[..., 0, col] = sign * vec[1]
        c[..., 1, col] = sign * vec[0]
        c[..., 2, col] = -sign * vec[2]
    return c


def euler_from_dcm_b_n(c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Aerospace roll, pitch, yaw of C_b_n (RFU -> ENU)."""
    # NED/FRD element (i, j) of C_frd_ned from the ENU/RFU matrix
    c_ned = lambda i, j: _ned_element(c, i, j)  # noqa: E731
    pitch = np.arcsin(np.clip(-c_ned(2, 0), -1.0, 1.0))
    roll = np.arctan2(c_ned(2, 1), c_ned(2, 2))
    yaw = np.arctan2(c_ned(1, 0), c_ned(0, 0))
    return roll, pitch, yaw


_PERM = (1, 0, 2)
_SIGN = (1.0, 1.0, -1.0)


def _ned_element(c: np.ndarray, i: int, j: int) -> np.ndarray:
    return _SIGN[i] * _SIGN[j] * c[..., _PERM[i], _PERM[j]]


def dcm_b_s(theta) -> np.ndarray:
    """C_b_s for encoder angle theta: s is b turned by +theta about z (up)."""
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    m = np.zeros(theta.shape + (3, 3))
    m[..., 0, 0] = c
    m[..., 0, 1] = s
    m[..., 1, 0] = -s
    m[..., 1, 1] = c
    m[..., 2, 2] = 1.0
    return m


def quat_to_dcm(q) -> np.ndarray:
    """DCM of unit quaternions (..., 4), scalar first (Hamilton)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    c = np.empty(q.shape[:-1] + (3, 3))
    c[..., 0, 0] = w * w + x * x - y * y - z * z
    c[..., 0, 1] = 2 * (x * y - w * z)
    c[..., 0, 2] = 2 * (x * z + w * y)
    c[..., 1, 0] = 2 * (x * y + w * z)
    c[..., 1, 1] = w * w - x * x + y * y - z * z
    c[..., 1, 2] = 2 * (y * z - w * x)
    c[..., 2, 0] = 2 * (x * z - w * y)
    c[..., 2, 1] = 2 * (y * z + w * x)
    c[..., 2, 2] = w * w - x * x - y * y + z * z
    return c


def dcm_to_rotation_vector(c: np.ndarray) -> np.ndarray:
    """Rotation vector (..., 3) of DCMs near the identity (small-angle safe)."""
    c = np.asarray(c, dtype=float)
    v = 0.5 * np.stack([c[..., 2, 1] - c[..., 1, 2], c[..., 0, 2] - c[..., 2, 0], c[..., 1, 0] - c[..., 0, 1]], axis=-1)
    s = np.linalg.norm(v, axis=-1)
    cos_angle = np.clip(0.5 * (np.trace(c, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    angle = np.arctan2(s, cos_angle)
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 1.0)
    return v * scale[..., None]


def attitude_error_n(c_b_n_estimate: np.ndarray, c_b_n_truth: np.ndarray) -> np.ndarray:
    """Attitude error phi in n (ENU), rad: C_est = (I - [phi x]) C_truth
    (the psi/phi convention of Eq. 9: a positive phi_U is the estimate's
    frame turned clockwise, i.e. a positive heading error)."""
    delta = c_b_n_truth @ np.swapaxes(c_b_n_estimate, -1, -2)  # = I + [phi x] to first order
    return dcm_to_rotation_vector(delta)


def skew(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    m = np.zeros(v.shape[:-1] + (3, 3))
    m[..., 0, 1] = -v[..., 2]
    m[..., 0, 2] = v[..., 1]
    m[..., 1, 0] = v[..., 2]
    m[..., 1, 2] = -v[..., 0]
    m[..., 2, 0] = -v[..., 1]
    m[..., 2, 1] = v[..., 0]
    return m
