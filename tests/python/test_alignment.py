"""Self-alignment (issue 11) against independent truths, at 30 deg N with the
paper's error set:

(a) a static alignment (table not turning) reaches the gyrocompass limit
    (tan L nabla_E / g - eps_E / (Omega cos L) for the orthogonal triad),
    within 20 %;
(b) with the table turning, the 10 min heading error is within 1.5x of the
    noise limit, and beats the static alignment by the factor the theory
    predicts;
(c) Monte Carlo: the attitude NEES lies in the 95 % chi-square band;
(d) the coarse alignment converges on a moored ship from 8 headings.
(e), the covariance staying symmetric positive definite for 24 h, is in
tests/c/test_align.c.  The limits are computed from the scenario's sensor
errors, never from the filter's output.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from rins import core
from rins.analysis.alignment import format_alignment, summarise_alignment, with_self_alignment
from rins.analysis.alignment_theory import alignment_bound, rotating_limit, static_limit
from rins.sil import run_sil
from rins.sim import scenario as sc
from rins.sim.paper_schemes import SCHEMES
from rins.sim.units import ARCMIN, ARCSEC, DEG, HOUR

REPO = Path(__file__).resolve().parents[2]
ALIGNMENT = REPO / "scenarios" / "alignment"


def paper(scheme: str = "orthogonal", scale_factors: bool = True) -> sc.Scenario:
    """The paper-rotating self-alignment scenario with a scheme's triads."""
    s = sc.load(ALIGNMENT / "paper-rotating.toml")
    p = sc.load(REPO / "scenarios" / "paper" / f"{scheme}.toml")
    gyro, accel = p.gyro, p.accel
    if not scale_factors:
        gyro, accel = replace(gyro, scale_factor=(0.0,) * 3), replace(accel, scale_factor=(0.0,) * 3)
    return replace(s, name=f"{s.name} ({scheme})", gyro=gyro, accel=accel)


def static(s: sc.Scenario) -> sc.Scenario:
    return replace(s, turntable=replace(s.turntable, scheme="none"))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_static_alignment_reaches_the_gyrocompass_limit(scheme):
    """The limit is alignment_bound's noise-free error after the fine time
    (its own model and estimator; for the orthogonal triad it is the textbook
    formula).  The measured error is the mean over 8 noise seeds: a
    non-orthogonal triad's M^-1 amplifies the noise enough to matter."""
    s = static(paper(scheme))
    runs = [summarise_alignment(run_sil(replace(s, seed=seed))) for seed in range(1, 9)]
    errors = np.array([m.heading_error_rad for m in runs])
    mean, spread = float(errors.mean()), float(errors.std(ddof=1) / math.sqrt(errors.size))
    limit = alignment_bound(s, s.alignment.fine_time_s)
    textbook = static_limit(s)
    print(format_alignment(runs[0]))
    print(f"{scheme}: static heading error {mean / ARCSEC:+.2f} +- {spread / ARCSEC:.2f} arcsec (8 seeds); limit "
          f"{limit.heading_error_rad / ARCSEC:+.2f}; textbook tan L nabla_E/g - eps_E/(Omega cos L) "
          f"{textbook.classic_heading_rad / ARCSEC:+.2f}, with the installation's bias correlations "
          f"{textbook.heading_rad / ARCSEC:+.2f}")
    assert all(m.time_to_nav_s == pytest.approx(12 * 60) for m in runs)
    assert abs(mean - limit.heading_error_rad) <= 0.2 * abs(limit.heading_error_rad) + 2 * spread
    if scheme == "orthogonal":
        assert limit.heading_error_rad == pytest.approx(textbook.classic_heading_rad, rel=0.01)
        m = runs[0]
        assert m.tilt_error_rad[0] == pytest.approx(textbook.tilt_east_rad, rel=0.2)
        assert m.tilt_error_rad[1] == pytest.approx(textbook.tilt_north_rad, rel=0.2)


def test_b_turning_table_reaches_the_noise_limit_and_beats_the_gyrocompass():
    # the noise limit is a limit of noise: the scale factors (deterministic,
    # not in the filter's model; docs/alignment.md) are off here
    s = paper(scale_factors=False)
    errors = np.array([summarise_alignment(run_sil(replace(s, seed=seed))).heading_error_rad for seed in range(1, 33)])
    rms = float(np.sqrt(np.mean(errors**2)))
    bound = alignment_bound(s, s.alignment.fine_time_s)
    limit = math.hypot(bound.heading_sigma_rad, bound.heading_error_rad)
    closed = rotating_limit(s, s.alignment.fine_time_s)
    print(f"turning, 10 min: RMS heading error {rms / ARCSEC:.3f} arcsec over 32 seeds; noise limit "
          f"{bound.heading_sigma_rad / ARCSEC:.3f} (biases leave {bound.heading_error_rad / ARCSEC:+.3f}; closed form "
          f"{closed.total_rad / ARCSEC:.3f}: gyro {closed.gyro_rad / ARCSEC:.3f} = {closed.axis_factor:.1f} "
          f"x the textbook {closed.textbook_rad / ARCSEC:.3f}, accel {closed.accel_rad / ARCSEC:.3f})")
    assert limit / 1.5 <= rms <= 1.5 * limit
    # the closed form and the numerical limit agree for this isotropic triad
    assert closed.total_rad == pytest.approx(bound.heading_sigma_rad, rel=0.15)

    # against the static alignment of the same sensors: the turn removes the
    # bias limit, leaving the noise limit
    st = static(s)
    static_error = float(np.mean([summarise_alignment(run_sil(replace(st, seed=seed))).heading_error_rad
                                  for seed in (1, 2)]))
    static_bound = alignment_bound(st, st.alignment.fine_time_s).heading_error_rad
    predicted = abs(static_bound) / limit
    measured = abs(static_error) / rms
    by_modulation = abs(static_bound / closed.axis_bias_heading_rad)
    print(f"static {static_error / ARCSEC:+.2f} arcsec: improvement {measured:.0f}x; predicted {predicted:.0f}x "
          f"(by modulation alone, the axis bias not estimated: {by_modulation:.1f}x)")
    assert measured >= predicted / 1.5
    assert measured >= by_modulation


@pytest.mark.parametrize("scheme", SCHEMES[1:])
def test_b_non_orthogonal_triads_reach_their_own_noise_limit(scheme):
    """Non-orthogonal triads: M^-1 makes the noise in s anisotropic and
    correlated; the filter (which models that) reaches the numerical limit."""
    s = paper(scheme, scale_factors=False)
    m = summarise_alignment(run_sil(s))
    bound = alignment_bound(s, s.alignment.fine_time_s)
    print(f"{scheme}: heading error {m.heading_error_rad / ARCSEC:+.3f}, "
          f"filter sigma {m.heading_sigma_rad / ARCSEC:.3f}, "
          f"noise limit {bound.heading_sigma_rad / ARCSEC:.3f} arcsec")
    assert m.heading_sigma_rad == pytest.approx(bound.heading_sigma_rad, rel=0.15)
    assert abs(m.heading_error_rad) <= 3.0 * bound.heading_sigma_rad


def test_c_monte_carlo_attitude_nees_is_in_the_chi_square_band():
    """50 runs: random headings, biases drawn from the filter's prior, noise
    seeds; 2 min coarse + 5 min fine.  The scale factors, which the filter
    does not model, are off."""
    base = paper(scale_factors=False)
    gyro_sigma, accel_sigma = 0.01 * DEG / HOUR, 2e-5
    plan = replace(base.alignment, fine_time_s=300.0, gyro_bias_sigma=(gyro_sigma,) * 3,
                   accel_bias_sigma=(accel_sigma,) * 3)
    nees = []
    for run in range(50):
        rng = np.random.default_rng(1000 + run)
        s = replace(base, seed=run + 1, duration_s=420.0, alignment=plan,
                    initial=replace(base.initial, yaw_rad=float(rng.uniform(0.0, 2 * math.pi))),
                    gyro=replace(base.gyro, bias=tuple(rng.normal(0.0, gyro_sigma, 3))),
                    accel=replace(base.accel, bias=tuple(rng.normal(0.0, accel_sigma, 3))))
        nees.append(summarise_alignment(run_sil(s)).nees)
    mean = float(np.mean(nees))
    lo, hi = stats.chi2.ppf([0.025, 0.975], 3 * len(nees)) / len(nees)
    print(f"attitude NEES over {len(nees)} runs: {mean:.3f}, 95 % band [{lo:.3f}, {hi:.3f}]")
    assert lo <= mean <= hi


@pytest.mark.parametrize("heading_deg", range(0, 360, 45))
def test_d_coarse_alignment_converges_on_a_moored_ship(heading_deg):
    s = sc.load(ALIGNMENT / "moored.toml")
    s = replace(s, duration_s=s.alignment.coarse_time_s + 1.0, initial=replace(s.initial, yaw_rad=heading_deg * DEG),
                alignment=replace(s.alignment, fine_time_s=0.0, fine_min_time_s=0.0))
    m = summarise_alignment(run_sil(s))
    print(f"moored, heading {heading_deg:3d}: coarse heading error {m.coarse_heading_error_rad / ARCMIN:+.2f} arcmin, "
          f"tilt {m.coarse_tilt_error_rad / ARCSEC:.2f} arcsec, NAV at {m.time_to_nav_s:.0f} s")
    assert m.time_to_nav_s == pytest.approx(120.0)
    assert abs(m.coarse_heading_error_rad) < 1.0 * DEG
    assert m.coarse_tilt_error_rad < 3.0 * ARCMIN


def test_moored_fine_alignment_and_damped_navigation():
    s = sc.load(ALIGNMENT / "moored.toml")
    r = run_sil(s)
    m = summarise_alignment(r)
    print(format_alignment(m))
    assert m.flags & core.ALIGN_FLAG_FILTER_RUNNING  # damped: the filter keeps running in NAV
    assert abs(m.heading_error_rad) <= 3.0 * m.heading_sigma_rad
    assert m.heading_sigma_rad < 1.0 * ARCMIN
    assert r.statuses["filter_updates"][-1] > r.statuses["filter_updates"][int(m.time_to_nav_s) - 1]


def test_with_self_alignment_turns_any_stationary_scenario_into_an_aligned_start_up():
    s = with_self_alignment(sc.load(REPO / "scenarios" / "paper" / "scheme3.toml"), coarse_time_s=60.0,
                            fine_time_s=120.0, velocity_sigma_mps=1e-6)
    r = run_sil(replace(s, duration_s=240.0))
    m = summarise_alignment(r)
    assert m.self_aligned and m.time_to_nav_s == pytest.approx(180.0)
    phases = r.statuses["phase"]
    assert list(np.unique(phases)) == [core.PHASE_COARSE, core.PHASE_FINE, core.PHASE_NAV]
    # free inertial after NAV: the filter stopped, the sigmas are frozen
    assert not (r.statuses["flags"][-1] & core.ALIGN_FLAG_FILTER_RUNNING)
    assert r.statuses["heading_sigma_rad"][-1] == r.statuses["heading_sigma_rad"][185]
