"""The ctypes binding of the navigation core: errors name the field and the
range, bad samples are rejected and counted, batch runs are chunk-invariant."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from rins import core


def test_default_config_is_the_papers_case():
    cfg = core.default_config()
    assert cfg.latitude_rad == pytest.approx(math.radians(30))
    assert cfg.longitude_rad == pytest.approx(math.radians(110))
    assert cfg.roll_rad == pytest.approx(math.radians(5))
    assert cfg.yaw_rad == pytest.approx(math.radians(5))
    assert cfg.step_s == 0.01


@pytest.mark.parametrize(
    "mutate, field, index, words",
    [
        (lambda c: setattr(c, "step_s", 0.0), "step_s", None, "[1e-4, 1] s"),
        (lambda c: c.gyro.alpha_rad.__setitem__(1, 2.0), "gyro.alpha_rad", 1, "[-90, 90] deg"),
        (lambda c: c.accel.lsb.__setitem__(2, -1.0), "accel.lsb", 2, "(0, 1] m/s per count"),
        (lambda c: setattr(c, "latitude_rad", math.radians(89.95)), "latitude_rad", None, "89.9"),
        (lambda c: c.velocity_enu_mps.__setitem__(0, float("nan")), "velocity_enu_mps", 0, "2000"),
        (lambda c: setattr(c, "vertical_mode", 5), "vertical_mode", None, "hold"),
    ],
)
def test_config_error_names_field_and_range(mutate, field, index, words):
    cfg = core.default_config()
    mutate(cfg)
    with pytest.raises(core.ConfigError) as info:
        core.Navigator(cfg)
    err = info.value
    assert err.field == field
    assert err.index == index
    assert words in err.allowed
    assert field in str(err) and words in str(err)


def test_limits_are_inclusive_where_documented():
    # 89.9 deg is allowed, 89.9 deg + a hair is not
    cfg = core.default_config()
    cfg.latitude_rad = math.radians(89.9)
    core.Navigator(cfg)
    cfg.latitude_rad = math.radians(89.9) * (1 + 1e-12)
    with pytest.raises(core.ConfigError):
        core.Navigator(cfg)


def test_near_singular_installation_is_rejected_with_triad_name():
    cfg = core.default_config()
    for i, (a, b) in enumerate(((0.0, 0.0), (0.0, 90.0), (0.2, 45.0))):
        cfg.accel.alpha_rad[i] = math.radians(a)
        cfg.accel.beta_rad[i] = math.radians(b)
    with pytest.raises(core.ConfigError) as info:
        core.Navigator(cfg)
    assert info.value.field == "accel.installation"
    assert "100" in info.value.allowed


def _rest_counts(cfg, n):
    """Counts of the orthogonal default triad at rest, level-ish: gravity on the up axis."""
    gyro = np.zeros((n, 3))
    accel = np.zeros((n, 3))
    accel[:, 1] = 9.79 * cfg.step_s / cfg.accel.lsb[1]
    return gyro, accel, np.zeros(n)


def test_nan_and_inf_samples_are_rejected_and_counted():
    cfg = core.default_config()
    nav = core.Navigator(cfg)
    gyro, accel, enc = _rest_counts(cfg, 100)
    gyro[10, 0] = np.nan
    accel[20, 2] = np.inf
    accel[30, 1] = 1e12  # not an int32 count
    result = nav.run(gyro, accel, enc, output_every=1)
    assert result.samples_rejected == 3
    assert result.steps == 100
    sol = nav.solution()
    assert sol.samples_rejected == 3
    assert all(math.isfinite(x) for x in (sol.latitude_rad, sol.longitude_rad, sol.velocity_enu_mps[0], sol.q_s_n[0]))
    flagged = result.solutions["health"] & core.HEALTH_IMU_SAMPLE_REJECTED
    assert np.flatnonzero(flagged).tolist() == [10, 20, 30]
    assert nav.step([0, 0, float("nan")], [0, 0, 0], 0.0) == core.RINS_ERR_SAMPLE_NOT_FINITE
    assert nav.step([0, 0, 0], [0, 0, 0], float("nan")) == core.RINS_ERR_ENCODER_NOT_FINITE


def test_batch_run_is_chunk_invariant():
    cfg = core.default_config()
    gyro, accel, enc = _rest_counts(cfg, 1000)
    rng = np.random.default_rng(3)
    gyro += np.round(rng.normal(0, 50, gyro.shape))
    accel += np.round(rng.normal(0, 500, accel.shape))
    one = core.Navigator(cfg).run(gyro, accel, enc, output_every=7).solutions
    nav = core.Navigator(cfg)
    parts = [nav.run(gyro[a:b], accel[a:b], enc[a:b], output_every=7).solutions
             for a, b in ((0, 333), (333, 334), (334, 1000))]
    chunked = np.concatenate(parts)
    assert one.shape == chunked.shape == (1000 // 7,)
    assert one.tobytes() == chunked.tobytes()


def test_struct_mirrors_match_the_library():
    lib = core.load_library()
    assert ctypes.sizeof(core.NavConfig) == lib.rins_nav_sizeof_config()
    assert ctypes.sizeof(core.Solution) == lib.rins_nav_sizeof_solution()
    assert ctypes.sizeof(core.InsConfig) == lib.rins_ins_sizeof_config()
    assert ctypes.sizeof(core.InsStatus) == lib.rins_ins_sizeof_status()


def _as_matrix_form(triad) -> None:
    """Rewrites a triad given by angles as the same sensor's full measurement matrix."""
    from rins.sim.installation import measurement_matrix

    k = measurement_matrix(list(triad.alpha_rad), list(triad.beta_rad), "physical")
    triad.form = core.CALIBRATION_MATRIX
    for i in range(3):
        for j in range(3):
            triad.measurement_matrix[i][j] = k[i, j]


def test_matrix_form_of_the_same_sensor_navigates_bit_for_bit_alike():
    # The orthogonal triad's K has entries 0 and +-1, so both forms invert the
    # same matrix exactly: the solutions must agree to the last bit.
    angles = core.default_config()
    matrix = core.default_config()
    _as_matrix_form(matrix.gyro)
    _as_matrix_form(matrix.accel)
    gyro, accel, enc = _rest_counts(angles, 500)
    gyro += 37.0
    one = core.Navigator(angles).run(gyro, accel, enc, output_every=10).solutions
    two = core.Navigator(matrix).run(gyro, accel, enc, output_every=10).solutions
    assert one.tobytes() == two.tobytes()


def test_ill_conditioned_calibration_matrix_is_refused_naming_the_field():
    limit = core.condition_limit()
    assert limit > 1.0
    cfg = core.default_config()
    _as_matrix_form(cfg.gyro)
    for j in range(3):  # third row nearly the first
        cfg.gyro.measurement_matrix[2][j] = cfg.gyro.measurement_matrix[0][j] + (1e-4 if j == 2 else 0.0)
    with pytest.raises(core.ConfigError) as info:
        core.Navigator(cfg)
    assert info.value.field == "gyro.measurement_matrix"
    assert f"{limit:g}" in info.value.allowed
    cfg = core.default_config()
    _as_matrix_form(cfg.accel)
    cfg.accel.measurement_matrix[1][0] = float("nan")
    with pytest.raises(core.ConfigError) as info:
        core.Navigator(cfg)
    assert (info.value.field, info.value.index) == ("accel.measurement_matrix", 1)


@pytest.mark.parametrize(
    "mutate, field, index, words",
    [
        (lambda c: setattr(c, "startup", 3), "startup", None, "self-align"),
        (lambda c: setattr(c.alignment, "coarse_time_s", 5.0), "alignment.coarse_time_s", None, "[10, 3600] s"),
        (lambda c: setattr(c.alignment, "filter_period_s", 0.015), "alignment.filter_period_s", None,
         "whole number of steps"),
        (lambda c: c.alignment.gyro.random_walk.__setitem__(2, -1.0), "alignment.gyro.random_walk_rad_sqrt_s", 2,
         "rad/sqrt(s)"),
        (lambda c: setattr(c.alignment, "measurements", 4), "alignment.measurements", None, "zero displacement"),
    ],
)
def test_ins_config_error_names_field_and_range(mutate, field, index, words):
    cfg = core.default_ins_config()
    cfg.startup = core.STARTUP_SELF_ALIGN
    mutate(cfg)
    with pytest.raises(core.ConfigError) as info:
        core.Ins(cfg)
    assert (info.value.field, info.value.index) == (field, index)
    assert words in info.value.allowed


def test_ins_with_given_attitude_steps_like_the_navigation_core():
    cfg = core.default_ins_config()
    gyro, accel, enc = _rest_counts(cfg.nav, 500)
    a = core.Ins(cfg).run(gyro, accel, enc, output_every=10)
    b = core.Navigator(cfg.nav).run(gyro, accel, enc, output_every=10)
    assert a.solutions.tobytes() == b.solutions.tobytes()
    assert np.all(a.statuses["phase"] == core.PHASE_NAV) and np.all(np.isnan(a.statuses["heading_sigma_rad"]))
