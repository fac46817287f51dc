"""Scenario files: every shipped file loads; bad input gives one clear error
naming the file, the key and what is allowed."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from rins.sim import scenario as sc
from rins.sim import units

REPO = Path(__file__).resolve().parents[2]


# calibration plans: test_calibration.py; sweep designs: test_sweep.py
SCENARIO_FILES = sorted(p for p in (REPO / "scenarios").rglob("*.toml")
                        if p.relative_to(REPO / "scenarios").parts[0] not in ("calibration", "sweeps"))


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.name)
def test_shipped_scenarios_load(path):
    s = sc.load(path)
    assert s.duration_s > 0


def test_paper_scenarios_carry_the_papers_parameters():
    s = sc.load(REPO / "scenarios" / "paper" / "scheme1.toml")
    assert s.gyro.bias[0] == pytest.approx(0.01 * units.DEG / 3600)
    assert s.accel.bias[2] == pytest.approx(2e-5)
    assert s.gyro.scale_factor[1] == pytest.approx(1e-6)
    assert s.accel.scale_factor[1] == pytest.approx(5e-6)
    assert s.turntable.rate_rad_s == pytest.approx(6 * units.DEG)
    assert s.turntable.encoder_bias_rad == pytest.approx(units.ARCMIN)
    assert s.initial.latitude_rad == pytest.approx(math.radians(30))
    assert s.duration_s == 86400
    assert [round(math.degrees(a)) for a in s.accel.alpha_rad] == [15, 30, 45]
    assert [round(math.degrees(b)) for b in s.accel.beta_rad] == [60, 75, 60]


def _write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, key, words",
    [
        ('duration = "1 h"\n[gyro]\nbias = "0.01 deg/h"\ncolour = "red"\n', "gyro.colour", "unknown key"),
        ('[gyros]\nbias = "1 deg/h"\n', "gyros", "unknown section"),
        ('[gyro]\nbias = "2 mGal"\n', "gyro.bias", "mGal is a unit of acceleration, not rate"),
        ('[accel]\nbias = "0.01 deg/h"\n', "accel.bias", "deg/h is a unit of rate, not acceleration"),
        ('[gyro]\nbias = 0.01\n', "gyro.bias", "needs a unit"),
        ('[accel]\nbias = "2 furlongs"\n', "accel.bias", "unknown unit"),
        ('[initial]\nlatitude = "95 deg"\n', "initial.latitude", "[-89.9, 89.9] deg"),
        ('[turntable]\nrate = "100 deg/s"\n', "turntable.rate", "[-60, 60] deg/s"),
        ('[turntable]\nscheme = "spinning"\n', "turntable.scheme", "'continuous'"),
        ('[gyro]\nalpha = ["10 deg", "20 deg"]\n', "gyro.alpha", "a list of 3 to 3 values"),
        ('[gyro]\nbias = ["1 deg/h", "1 deg/h"]\n', "gyro.bias", "expected 3 values"),
        ('seed = -1\n', "seed", "an integer in [0,"),
        ('rate = "100 Hz"\n[navigation]\noutput_rate = "3 Hz"\n', "navigation.output_rate", "whole steps"),
        ('[turntable]\nencoder_delay = "20 ms"\n', "turntable.encoder_delay", "one IMU step"),
        ('[accel]\nalpha = ["0 deg", "0 deg", "0 deg"]\nbeta = ["0 deg", "45 deg", "90 deg"]\n', "accel.alpha/beta",
         "near-singular"),
        ('[gyro]\nmisalignment = [["1 arcsec", "0 arcsec", "0 arcsec"], ["0 arcsec", "0 arcsec", "0 arcsec"], '
         '["0 arcsec", "0 arcsec", "0 arcsec"]]\n',
         "gyro.misalignment[0][0]", "diagonal"),
        ('duration = "1 h\n', "(syntax)", "not valid TOML"),
        ('[alignment]\ncoarse_time = "5 s"\n', "alignment.coarse_time", "out of range"),
        ('[alignment]\nfine_time = "1 min"\nfine_min_time = "2 min"\n', "alignment.fine_min_time", "must not exceed"),
        ('[alignment]\nfilter_period = "15 ms"\n', "alignment.filter_period", "whole number of IMU steps"),
        ('[alignment]\nmeasurement_period = "1.5 s"\n', "alignment.measurement_period",
         "whole number of filter periods"),
        ('[alignment]\nmeasurements = "gps"\n', "alignment.measurements", "'displacement'"),
        ('[alignment]\nvelocity_sigma = "0 mm/s"\n', "alignment.velocity_sigma", "out of range"),
        ('[alignment]\ngyro_random_walk = "2 mGal"\n', "alignment.gyro_random_walk", "not angle random walk"),
        ('[trajectory]\nkind = "ship"\nspeed = "10 kn"\n[alignment]\nmode = "self-align"\n', "alignment.mode",
         "no net motion"),
        ('duration = "1 min"\n[alignment]\ncoarse_time = "2 min"\n', "duration", "shorter than the coarse alignment"),
        ('[trajectory]\nsurge_amplitude = "1 m"\n', "trajectory.surge_amplitude", "applies to kind = 'moored' only"),
        ('[trajectory]\nkind = "moored"\nspeed = "3 kn"\n', "trajectory.speed",
         "applies to kind = 'ship' or 'motion' only"),
        ('[trajectory]\nkind = "moored"\nsway_amplitude = "25 m"\n', "trajectory.sway_amplitude", "[0, 20] m"),
    ],
)
def test_bad_input_names_file_key_and_range(tmp_path, text, key, words):
    path = _write(tmp_path, text)
    with pytest.raises(sc.ScenarioError) as info:
        sc.load(path)
    err = info.value
    assert err.key == key
    assert err.path == str(path)
    assert words in str(err)
    assert str(path) in str(err)


def test_alignment_table_reads_units_and_defaults_the_rest(tmp_path):
    path = _write(tmp_path, '[alignment]\ncoarse_time = "2 min"\nfine_time = "10 min"\nafter = "damped"\n'
                  'heading_sigma_threshold = "1 arcmin"\ngyro_random_walk = "0.001 deg/sqrt(h)"\n')
    s = sc.load(path)
    a = s.alignment
    assert s.self_aligned and a.mode == "self-align"
    assert (a.coarse_time_s, a.fine_time_s, a.after) == (120.0, 600.0, "damped")
    assert a.heading_sigma_threshold_rad == pytest.approx(units.ARCMIN)
    assert a.gyro_random_walk == pytest.approx((units.DEG / 60.0 * 0.001,) * 3)
    assert a.accel_random_walk is None  # the data sheet comes from the [accel] error model
    assert sc.load(_write(tmp_path, 'name = "x"\n', "plain.toml")).alignment is None
    assert not sc.load(_write(tmp_path, '[alignment]\nmode = "given"\n', "given.toml")).self_aligned


def test_error_in_a_base_file_names_the_base_file(tmp_path):
    base = _write(tmp_path, '[accel]\nbias = "2 deg"\n', "base.toml")
    child = _write(tmp_path, 'base = "base.toml"\nname = "child"\n', "child.toml")
    with pytest.raises(sc.ScenarioError) as info:
        sc.load(child)
    assert info.value.path == str(base)


def test_base_values_are_inherited_and_overridden(tmp_path):
    _write(tmp_path, 'duration = "2 h"\n[gyro]\nbias = "0.01 deg/h"\nnoise = "0.001 deg/h"\n', "base.toml")
    child = _write(tmp_path, 'base = "base.toml"\n[gyro]\nbias = ["0.02 deg/h", "0 deg/h", "0 deg/h"]\n', "child.toml")
    s = sc.load(child)
    assert s.duration_s == 7200
    assert s.gyro.bias[0] == pytest.approx(0.02 * units.DEG / 3600)
    assert s.gyro.noise[2] == pytest.approx(0.001 * units.DEG / 3600)


def test_cli_check_reports_the_error_and_fails(tmp_path, repo):
    path = _write(tmp_path, '[gyro]\nbias = "2 mGal"\n')
    out = subprocess.run([sys.executable, "-m", "rins", "scenario", "check", str(path)], capture_output=True, text=True,
                         cwd=repo)
    assert out.returncode == 2
    assert "gyro.bias" in out.stderr and "mGal" in out.stderr
    ok = subprocess.run([sys.executable, "-m", "rins", "scenario", "check", "scenarios/paper/scheme3.toml"],
                        capture_output=True, text=True, cwd=repo)
    assert ok.returncode == 0 and "non-orthogonal" in ok.stdout


def test_units_round_trip():
    assert units.parse("1 arcmin", "angle") == pytest.approx(math.radians(1 / 60))
    assert units.parse("0.01 deg/h", "rate") == pytest.approx(math.radians(0.01) / 3600)
    assert units.parse("2 mGal", "acceleration") == pytest.approx(2e-5)
    assert units.parse("5 ppm", "ratio") == pytest.approx(5e-6)
    assert units.parse("1 nmi", "length") == 1852.0
    assert units.parse("10 kn", "speed") == pytest.approx(1852 / 360)
    assert units.to_unit(units.parse("3.5 deg/sqrt(h)", "angle_random_walk"), "angle_random_walk",
                         "deg/sqrt(h)") == pytest.approx(3.5)
