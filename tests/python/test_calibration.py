"""IMU calibration on the simulated two-axis lab table, checked against the
simulated truth (Monte Carlo), against an independent Cramér-Rao bound, an
analytic special case, the Fisher rank of a single-axis table, and in
navigation (24 h SIL with the calibration, the truth and the drawing)."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rins import core
from rins.calib import calfile, compare, estimate, fisher, lab
from rins.sil import run_sil
from rins.sim import calplan, labtable, units
from rins.sim import scenario as sc

REPO = Path(__file__).resolve().parents[2]
PLANS = REPO / "scenarios" / "calibration"


@pytest.fixture(scope="module")
def plan19() -> calplan.CalibrationPlan:
    return calplan.load(PLANS / "19-position.toml")


def monte_carlo_plan(plan: calplan.CalibrationPlan) -> calplan.CalibrationPlan:
    """The 19 positions with short stops and one-turn rate tests (fast), a
    tactical-grade IMU (its noise matters beside the table's errors) and
    gyro g-sensitivity in the truth and the estimator."""
    tactical = sc.load(REPO / "scenarios" / "examples" / "tactical-grade.toml")
    rates = tuple(replace(r, rates_rad_s=tuple(2 * x for x in r.rates_rad_s[2:]), turns=1) for r in plan.rate_tests)

    def triad(drawing, noisy):
        return replace(noisy, alpha_rad=drawing.alpha_rad, beta_rad=drawing.beta_rad, model=drawing.model)

    return replace(
        plan, dwell_s=1.0, rate_tests=rates,
        imu=replace(plan.imu, gyro=triad(plan.imu.gyro, tactical.gyro), accel=triad(plan.imu.accel, tactical.accel)),
        table=replace(plan.table, move_rate_rad_s=3.0, move_acceleration_rad_s2=6.0, settle_s=0.2),
        gyro_truth=replace(plan.gyro_truth, g_sensitivity=1.0 * units.DEG / 3600 / units.G0),
        estimate_g_sensitivity=True,
    )


# ------------------------------------------------------------------ plans


@pytest.mark.parametrize("path", sorted(PLANS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_plans_load(path):
    plan = calplan.load(path)
    assert plan.positions_rad and plan.imu.gyro.lsb > 0


def test_bad_plan_names_the_key(tmp_path):
    text = (PLANS / "6-position.toml").read_text().replace('levelling = "1 arcsec"', 'levelling = "1 mGal"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('scenario = "../paper/scheme3.toml"',
                                f'scenario = "{REPO}/scenarios/paper/scheme3.toml"'))
    with pytest.raises(sc.ScenarioError) as info:
        calplan.load(bad)
    assert info.value.key == "table.levelling" and "arcsec" in str(info.value)
    bad.write_text(text.replace('[static]', '[statics]'))
    with pytest.raises(sc.ScenarioError) as info:
        calplan.load(bad)
    assert info.value.key == "statics"


def test_up_axis_of_the_table_positions(plan19):
    # Gravity reads +g along the axis the plan's comments say is up: an
    # independent reading of the table geometry.
    _, f = labtable.window_means(plan19)
    g = float(np.linalg.norm(f[0]))
    up = {(0, 0): (0, 0, 1), (180, 0): (0, 0, -1), (90, 0): (-1, 0, 0), (90, 90): (0, 1, 0),
          (90, 180): (1, 0, 0), (90, 270): (0, -1, 0), (-90, 0): (1, 0, 0)}
    segments = labtable.segments(plan19)
    for k, s in enumerate(segments[:16]):
        key = (round(math.degrees(s.outer_rad)), round(math.degrees(s.inner_rad)))
        if key in up:
            np.testing.assert_allclose(f[k] / g, up[key], atol=1e-12)


def test_closed_form_window_means_equal_the_integrated_increments(plan19):
    """Two implementations of the table's physics: per-step Gauss-Legendre
    increments summed over each window vs the closed-form window means, with
    the table's errors on."""
    plan = monte_carlo_plan(plan19)
    errors = labtable.draw_errors(plan, np.random.default_rng(5))
    timeline = labtable.build_timeline(plan, errors)
    dtheta, dv = labtable.ideal_increments(plan, timeline, errors, 0, timeline.n_steps)
    omega, f = labtable.window_means(plan, errors)
    for k, (start, n) in enumerate(timeline.windows):
        duration = n * plan.step_s
        np.testing.assert_allclose(dtheta[:, start:start + n].sum(axis=1) / duration, omega[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv[:, start:start + n].sum(axis=1) / duration, f[k], rtol=0, atol=1e-10)


# ------------------------------------------------- truth and theory


@pytest.fixture(scope="module")
def monte_carlo(plan19):
    plan = monte_carlo_plan(plan19)
    z = {"gyro": [], "accel": []}
    sigma = {"gyro": [], "accel": []}
    for seed in range(200):
        result, record = lab.run_simulated(plan, seed)
        for t in z:
            e = getattr(result, t)
            z[t].append((e.theta - estimate.truth_vector(getattr(record.truth, t), e.names)) / e.sigma)
            sigma[t].append(e.sigma)
    return plan, {t: np.array(v) for t, v in z.items()}, {t: np.array(v) for t, v in sigma.items()}


def test_monte_carlo_estimates_lie_within_their_sigma_of_the_truth(monte_carlo):
    """200 seeds (table errors, IMU truth and noise drawn anew each time):
    normalised errors (estimate - truth) / sigma are unbiased and Gaussian."""
    _, z, _ = monte_carlo
    for t, zt in z.items():
        n = zt.shape[0]
        assert np.all(np.abs(zt.mean(axis=0)) < 4.0 / math.sqrt(n)), t  # MC mean within 4 standard errors
        assert np.mean(np.abs(zt) > 3.0) < 0.01, t  # Gaussian: 0.27 %
        assert np.all(np.abs(zt) < 5.5), t


def test_reported_sigma_is_within_20_percent_of_the_observed_spread(monte_carlo):
    _, z, _ = monte_carlo
    for t, zt in z.items():
        spread = zt.std(axis=0, ddof=1)
        assert np.all((spread > 0.8) & (spread < 1.2)), (t, spread)


def test_estimator_reaches_the_cramer_rao_bound(monte_carlo):
    """The estimator's sigma (its own design, noise estimated from the data)
    against the CRB of the plan's Fisher information (forward model and the
    IMU's noise specification): within 10 % for every parameter."""
    plan, _, sigma = monte_carlo
    for t in ("gyro", "accel"):
        crb = fisher.fisher_information(plan, t).sigma
        ratio = sigma[t].mean(axis=0) / crb
        assert np.all(np.abs(ratio - 1.0) < 0.10), (t, ratio)


def test_paper_grade_unit_reaches_the_bound_too(plan19):
    # The shipped plan with the paper's IMU: the gyro noise is below one lsb
    # per sample, the table's errors dominate; still within 10 %.
    result, _ = lab.run_simulated(plan19, 3)
    for t in ("gyro", "accel"):
        ratio = getattr(result, t).sigma / fisher.fisher_information(plan19, t).sigma
        assert np.all(np.abs(ratio - 1.0) < 0.10), (t, ratio)


def test_crb_of_the_six_position_plan_matches_the_analytic_result():
    """Orthogonal triad, no table errors, white noise only: for an axis along
    an s axis the 6-position plan gives it +g, -g and four zeros, so
    b = mean of the four zeros (var s^2 / 4) and the asymmetry
    a = ((z+ + z-) / 2 - b) / g (var (s^2 / 2 + s^2 / 4) / g^2), s^2 the
    variance of one stop's mean."""
    plan = calplan.load(PLANS / "6-position.toml")
    plan = compare.with_installation(plan, sc.load(REPO / "scenarios" / "paper" / "orthogonal.toml"))
    plan = replace(plan, table=calplan.TableSpec(), gravity_sigma=0.0)
    r = fisher.fisher_information(plan, "accel")
    s = fisher.sample_noise_sigma(plan.imu.accel, plan.step_s)[0] / math.sqrt(plan.dwell_s * plan.rate_hz)
    g = float(labtable.lab_frame(plan).f_l[2])
    for i in range(3):
        assert r.sigma[r.names.index(f"bias[{i}]")] == pytest.approx(s / 2, rel=1e-6)
        assert r.sigma[r.names.index(f"asymmetry[{i}]")] == pytest.approx(math.sqrt(0.75) * s / g, rel=1e-6)


def test_single_axis_table_cannot_observe_the_accelerometers():
    """A table turning about a vertical s_z keeps gravity on s_z: per axis
    only K_iz g + b_i + a_i |K_iz| g is seen (rank 3 of 15); the gyros see
    the turning earth rate and the table rate: all 15 without g-sensitivity,
    and of the nine g-sensitivities only the three on s_z, which merge with
    the biases (rank 15 of 24)."""
    plan = calplan.load(PLANS / "single-axis.toml")
    accel = fisher.fisher_information(plan, "accel")
    assert (accel.rank, len(accel.names)) == (3, 15)
    assert set(accel.null_space) == set(accel.names)
    gyro = fisher.fisher_information(plan, "gyro")
    assert (gyro.rank, len(gyro.names)) == (15, 15)
    with_g = fisher.fisher_information(replace(plan, estimate_g_sensitivity=True), "gyro")
    assert (with_g.rank, len(with_g.names)) == (15, 24)
    two_axis = fisher.fisher_information(replace(calplan.load(PLANS / "19-position.toml"), estimate_g_sensitivity=True),
                                         "gyro")
    assert two_axis.rank == 24


# ------------------------------------------------------- file and scenario


def _calibration(plan, seed=1):
    result, record = lab.run_simulated(plan, seed)
    return lab.calibration_file_from(result, seed), result, record


def test_calibration_file_round_trip(tmp_path, plan19):
    cal, result, _ = _calibration(monte_carlo_plan(plan19))
    path = tmp_path / "calib.toml"
    calfile.write(path, cal)
    back = calfile.read(path)
    for t in ("gyro", "accel"):
        a, b = getattr(cal, t), getattr(back, t)
        np.testing.assert_array_equal(a.measurement_matrix, b.measurement_matrix)
        np.testing.assert_allclose(b.bias, a.bias, rtol=1e-14)
        np.testing.assert_allclose(b.measurement_matrix_sigma, getattr(result, t).sigma[:9].reshape(3, 3), rtol=1e-14)
        assert b.lsb == pytest.approx(a.lsb, rel=1e-15)
    assert "19-position" in back.plan


def test_bad_calibration_files_name_the_field(tmp_path, plan19):
    cal, _, _ = _calibration(monte_carlo_plan(plan19))
    path = tmp_path / "calib.toml"
    calfile.write(path, cal)
    text = path.read_text()
    singular = replace(cal, accel=replace(cal.accel, measurement_matrix=np.array([[1, 0, 0], [0, 1, 0], [1, 0, 1e-4]])))
    calfile.write(path, singular)
    with pytest.raises(sc.ScenarioError) as info:
        calfile.read(path)
    assert info.value.key == "accel.measurement_matrix" and f"{core.condition_limit():g}" in str(info.value)
    path.write_text(text.replace(' deg/h"', ' mGal"', 1))  # the first is gyro.bias[0]
    with pytest.raises(sc.ScenarioError) as info:
        calfile.read(path)
    assert info.value.key == "gyro.bias[0]" and "mGal is a unit of acceleration" in str(info.value)


def test_scenario_loads_a_calibration_relative_to_itself(tmp_path, plan19):
    cal, _, _ = _calibration(monte_carlo_plan(plan19))
    (tmp_path / "cal").mkdir()
    calfile.write(tmp_path / "cal" / "unit7.toml", cal)
    scenario = tmp_path / "field.toml"
    scenario.write_text(f'base = "{REPO}/scenarios/examples/tactical-grade.toml"\n'
                        '[navigation]\ncalibration = "cal/unit7.toml"\n')
    s = sc.load(scenario)
    np.testing.assert_array_equal(s.navigation.calibration_file.gyro.measurement_matrix, cal.gyro.measurement_matrix)
    # nav_config hands the matrices to the core
    from rins.sil import nav_config

    cfg = nav_config(s, 0.0)
    assert cfg.gyro.form == core.CALIBRATION_MATRIX
    assert cfg.accel.measurement_matrix[1][2] == cal.accel.measurement_matrix[1, 2]
    # an lsb the scenario does not use is refused
    scenario.write_text(f'base = "{REPO}/scenarios/examples/tactical-grade.toml"\n[gyro]\nlsb = "1e-4 arcsec"\n'
                        '[navigation]\ncalibration = "cal/unit7.toml"\n')
    with pytest.raises(sc.ScenarioError) as info:
        sc.load(scenario)
    assert info.value.key == "navigation.calibration" and "gyro.lsb" in str(info.value)
    scenario.write_text(f'base = "{REPO}/scenarios/examples/tactical-grade.toml"\n'
                        '[navigation]\ncalibration = "nope.toml"\n')
    with pytest.raises(sc.ScenarioError) as info:
        sc.load(scenario)
    assert info.value.key == "navigation.calibration"


def test_calibration_of_the_truth_navigates_as_the_perfect_one(plan19):
    """The core's MATRIX form told the truth's K and bias gives the same
    navigation as its ANGLES form told the same errors ('perfect')."""
    plan = replace(plan19, gyro_truth=replace(plan19.gyro_truth, asymmetry=0.0),
                   accel_truth=replace(plan19.accel_truth, asymmetry=0.0))
    truth = labtable.draw_imu_truth(plan, np.random.default_rng(2))
    base = replace(sc.load(REPO / "scenarios" / "paper" / "scheme1.toml"), duration_s=1800.0)
    base = base.with_errors_off()
    matrix = run_sil(lab.field_scenario(base, truth, lab.truth_calibration(truth)))
    perfect = lab.field_scenario(base, truth, None)
    perfect = run_sil(replace(perfect, navigation=replace(perfect.navigation, calibration="perfect")))
    np.testing.assert_allclose(matrix.position_error_enu_m, perfect.position_error_enu_m, atol=1e-3)
    assert np.max(np.abs(matrix.position_error_enu_m)) < 1.0  # errors off: only the algorithm's


# ------------------------------------------------------------ end to end


@pytest.mark.slow
def test_calibrated_navigation_is_within_5_percent_of_the_truth(plan19, tmp_path):
    """24 h SIL of each paper installation with its error set (what changes
    from the lab to the field), the unit calibrated on the 19-position plan:
    the firmware told the calibration navigates within 5 % of being told the
    truth; told the drawing, it is lost by orders of magnitude."""
    rows = compare.end_to_end(plan19)
    (tmp_path / "end_to_end.md").write_text(compare.format_end_to_end(rows))
    by = {(r.scheme, r.variant): r.max_horizontal_m for r in rows}
    for scheme in compare.SCHEMES:
        assert by[(scheme, "calibrated")] == pytest.approx(by[(scheme, "truth")], rel=0.05), scheme
        assert by[(scheme, "drawing")] > 10 * by[(scheme, "truth")], scheme


def test_plan_comparison_covers_the_installations():
    rows = compare.compare_plans([PLANS / "6-position.toml", PLANS / "19-position.toml", PLANS / "single-axis.toml"])
    assert len(rows) == 3 * len(compare.SCHEMES)
    by = {(r.plan, r.scheme): r for r in rows}
    # the single-axis table leaves the accelerometers unobserved whatever the installation
    assert all(math.isinf(by[("single-axis", s)].sigma["accel K"]) for s in compare.SCHEMES)
    # more stops, smaller sigma
    for s in compare.SCHEMES:
        assert by[("19-position", s)].sigma["accel bias"] < by[("6-position", s)].sigma["accel bias"]
    # the installation changes what the six positions see: a skewed triad's
    # rows are never along gravity, so its asymmetry is seen differently
    orth = by[("6-position", "orthogonal")].sigma["accel asymmetry"]
    assert any(abs(by[("6-position", s)].sigma["accel asymmetry"] / orth - 1) > 0.1
               for s in ("scheme1", "scheme2", "scheme3"))
    assert "| 19-position | scheme3 |" in compare.format_plan_rows(rows)


def test_cli_writes_a_calibration_and_a_field_scenario(tmp_path):
    plan = tmp_path / "plan.toml"
    text = (PLANS / "6-position.toml").read_text()
    text = text.replace('dwell = "60 s"', 'dwell = "2 s"').replace("turns = 10", "turns = 1")
    plan.write_text(text.replace('scenario = "../paper/scheme3.toml"',
                                 f'scenario = "{REPO}/scenarios/paper/scheme3.toml"'))
    out = tmp_path / "calib.toml"
    field = tmp_path / "field.toml"
    run = subprocess.run([sys.executable, "-m", "rins", "calibrate", str(plan), "--out", str(out),
                          "--scenario-out", str(field)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "chi2/dof" in run.stdout
    assert calfile.read(out).gyro.lsb > 0
    s = sc.load(field)
    assert s.navigation.calibration_file is not None
    bad = subprocess.run([sys.executable, "-m", "rins", "calibrate", str(plan)], capture_output=True, text=True)
    assert bad.returncode == 2 and "--out" in bad.stderr


def test_cli_compare_prints_the_sigma_table():
    run = subprocess.run([sys.executable, "-m", "rins", "calibrate", "--compare", str(PLANS / "single-axis.toml"),
                          "--schemes", "orthogonal", "scheme1"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert lines[0].startswith("| plan | installation |") and len(lines) == 4
    assert "| single-axis | scheme1 |" in run.stdout and "3/15" in run.stdout
