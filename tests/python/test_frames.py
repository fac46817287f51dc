"""Frame conventions (docs/frames.md), checked against the physical meaning
and between the two implementations (C core and host numpy)."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from rins import core
from rins.sim import installation
from rins.sim.rotations import attitude_error_n, dcm_b_n_from_euler, dcm_b_s, euler_from_dcm_b_n

D = math.pi / 180


class Mat3(ctypes.Structure):
    _fields_ = [("m", (ctypes.c_double * 3) * 3)]


class Vec3(ctypes.Structure):
    _fields_ = [("x", ctypes.c_double), ("y", ctypes.c_double), ("z", ctypes.c_double)]


@pytest.fixture(scope="module")
def lib():
    lib = core.load_library()
    lib.rins_dcm_enu_from_euler.argtypes = [ctypes.c_double] * 3
    lib.rins_dcm_enu_from_euler.restype = Mat3
    lib.rins_installation_axis.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int]
    lib.rins_installation_axis.restype = Vec3
    lib.rins_dcm_swap_enu_ned.argtypes = [ctypes.POINTER(Mat3)]
    lib.rins_dcm_swap_enu_ned.restype = Mat3
    return lib


def test_heading_pitch_roll_mean_what_they_say():
    # b = RFU (x right, y forward, z up), n = ENU
    forward = np.array([0.0, 1.0, 0.0])
    right = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(dcm_b_n_from_euler(0, 0, 90 * D) @ forward, [1, 0, 0], atol=1e-15)  # heading east
    np.testing.assert_allclose(dcm_b_n_from_euler(0, 0, 180 * D) @ forward, [0, -1, 0], atol=1e-15)  # south
    np.testing.assert_allclose(dcm_b_n_from_euler(0, 30 * D, 0) @ forward, [0, math.cos(30 * D), 0.5],
                               atol=1e-15)  # nose up
    np.testing.assert_allclose(dcm_b_n_from_euler(20 * D, 0, 0) @ right, [math.cos(20 * D), 0, -math.sin(20 * D)],
                               atol=1e-15)  # right wing down


def test_c_core_and_host_agree_on_euler(lib):
    rng = np.random.default_rng(7)
    for roll, pitch, yaw in zip(rng.uniform(-math.pi, math.pi, 50), rng.uniform(-1.5, 1.5, 50),
                                rng.uniform(-math.pi, math.pi, 50)):
        c = np.array(lib.rins_dcm_enu_from_euler(roll, pitch, yaw).m)
        np.testing.assert_allclose(c, dcm_b_n_from_euler(roll, pitch, yaw), atol=2e-15)
        r2, p2, y2 = euler_from_dcm_b_n(c)
        assert (r2, p2, y2) == pytest.approx((roll, pitch, yaw), abs=1e-12)


def test_ned_frd_swap_matches_mavlink_convention(lib):
    # In NED/FRD the aerospace DCM has C[2,0] = -sin(pitch) and C[1,0] = cos(pitch) sin(yaw)
    roll, pitch, yaw = 0.1, 0.2, 0.7
    c_enu = lib.rins_dcm_enu_from_euler(roll, pitch, yaw)
    c_ned = np.array(lib.rins_dcm_swap_enu_ned(ctypes.byref(c_enu)).m)
    assert c_ned[2, 0] == pytest.approx(-math.sin(pitch))
    assert c_ned[1, 0] == pytest.approx(math.cos(pitch) * math.sin(yaw))
    assert c_ned[2, 1] == pytest.approx(math.cos(pitch) * math.sin(roll))


def test_installation_axes_c_and_host_agree_and_follow_eq5(lib):
    # Eq. 5 column 1 in the paper's (X forward, Y up, Z right): (cos a cos b, sin a, cos a sin b)
    a, b = 15 * D, 60 * D
    u = installation.axes_s_frame([a, 0, 0], [b, 0, 0])[0]
    np.testing.assert_allclose(u, [math.cos(a) * math.sin(b), math.cos(a) * math.cos(b), math.sin(a)], atol=1e-15)
    rng = np.random.default_rng(1)
    for _ in range(20):
        alpha = rng.uniform(-math.pi / 2, math.pi / 2, 3)
        beta = rng.uniform(-math.pi, math.pi, 3)
        host = installation.axes_s_frame(alpha, beta)
        for i in range(3):
            v = lib.rins_installation_axis(alpha[i], beta[i], i)
            np.testing.assert_allclose([v.x, v.y, v.z], host[i], atol=1e-15)
            assert np.linalg.norm(host[i]) == pytest.approx(1.0)
            assert host[i][2] == pytest.approx(math.sin(alpha[i]))  # elevation above the plane normal to the axis


def test_encoder_angle_turns_s_counter_clockwise_seen_from_above():
    theta = 30 * D
    c_s_b = dcm_b_s(theta).T
    np.testing.assert_allclose(c_s_b @ [1, 0, 0], [math.cos(theta), math.sin(theta), 0], atol=1e-15)
    np.testing.assert_allclose(c_s_b @ [0, 0, 1], [0, 0, 1], atol=1e-15)


def test_attitude_error_sign_is_heading_error():
    truth = dcm_b_n_from_euler(0.05, -0.02, 1.0)
    estimate = dcm_b_n_from_euler(0.05, -0.02, 1.0 + 1e-4)
    phi = attitude_error_n(estimate, truth)
    assert phi[2] == pytest.approx(1e-4, rel=1e-3)
    assert abs(phi[0]) < 1e-6 and abs(phi[1]) < 1e-6
