"""`[trajectory] kind = "motion"`: a motion-definition file's segments.  The
truth is checked against itself by numerical differentiation (position vs
velocity vs acceleration, attitude vs body rate), against geometry (a turn
at constant speed is a circular arc), against the navigation core with
perfect sensors, and every malformed file is one error naming its line."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rins.sil import run_sil
from rins.sim import earth
from rins.sim import scenario as sc
from rins.sim.trajectory import MotionTrajectory, make_trajectory

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "scenarios" / "paper"
HEADER = "duration_s,yaw_rate_degps,pitch_rate_degps,roll_rate_degps,accel_mps2"


def _scenario(tmp_path: Path, rows: list[str], duration: str = "300 s", speed: str = "0 kn", extra: str = "") -> Path:
    (tmp_path / "m.csv").write_text("\n".join([HEADER, *rows]) + "\n")
    path = tmp_path / "s.toml"
    path.write_text(f'base = "{PAPER / "scheme3.toml"}"\nduration = "{duration}"\n{extra}'
                    f'[trajectory]\nkind = "motion"\nspeed = "{speed}"\nmotion_file = "m.csv"\n')
    return path


MANOEUVRES = ["20,0,0,0,1.0", "30,3,0.2,1.5,0", "30,-3,-0.2,-1.5,0.2", "20,0,0.5,0,-0.5", "200,0,-0.1,0,0"]


def test_the_truths_derivatives_are_its_own_velocity_acceleration_and_body_rate(tmp_path):
    s = sc.load(_scenario(tmp_path, MANOEUVRES))
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s)
    assert isinstance(traj, MotionTrajectory)
    h = 1e-3
    t = np.array([5.3, 21.7, 44.4, 61.2, 87.9, 150.0])  # inside segments, away from the kinks
    lo, mid, hi = traj.state(t - h), traj.state(t), traj.state(t + h)
    # position rates -> velocity through the ellipsoid's radii
    r_m = earth.radius_meridian(mid.latitude_rad) + mid.height_m
    r_n = earth.radius_prime_vertical(mid.latitude_rad) + mid.height_m
    v_n = (hi.latitude_rad - lo.latitude_rad) / (2 * h) * r_m
    v_e = (hi.longitude_rad - lo.longitude_rad) / (2 * h) * r_n * np.cos(mid.latitude_rad)
    v_u = (hi.height_m - lo.height_m) / (2 * h)
    # (position is integrated and Hermite-interpolated on a 1 s grid: its
    # derivative is the velocity to ~1e-5 m/s; the velocity itself is exact)
    assert np.column_stack([v_e, v_n, v_u]) == pytest.approx(mid.velocity_enu, abs=1e-4)
    assert (hi.velocity_enu - lo.velocity_enu) / (2 * h) == pytest.approx(mid.acceleration_enu, abs=1e-6)
    # C_b_n' = C_b_n [omega_nb_b x]
    dc = (hi.c_b_n - lo.c_b_n) / (2 * h)
    w = np.einsum("kji,kjl->kil", mid.c_b_n, dc)  # C^T C' = [omega x]
    omega = np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], axis=-1)
    assert omega == pytest.approx(mid.omega_nb_b, abs=1e-8)
    # the vehicle moves along its forward axis (body y in RFU)
    forward = mid.c_b_n[:, :, 1]
    speed = np.linalg.norm(mid.velocity_enu, axis=1)
    assert np.einsum("ki,ki->k", forward, mid.velocity_enu) == pytest.approx(speed, rel=1e-12)


def test_a_turn_at_constant_speed_is_a_circular_arc(tmp_path):
    """90 deg right at 2 deg/s and 10 m/s from heading north: radius
    r = v / omega, ending r east and r north of the start, heading east."""
    s = sc.load(_scenario(tmp_path, ["45,2,0,0,0", "10,0,0,0,0"], duration="55 s", speed="19.438444924406047 kn",
                          extra='[initial]\nyaw = "0 deg"\nroll = "0 deg"\npitch = "0 deg"\n'))
    assert s.trajectory.speed_mps == pytest.approx(10.0, rel=1e-12)
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s)
    end = traj.state(45.0)
    r = 10.0 / math.radians(2.0)
    d = earth.position_error_m(end.latitude_rad, end.longitude_rad, end.height_m,
                               s.initial.latitude_rad, s.initial.longitude_rad, s.initial.height_m)
    # north to 1e-6; east by the local radii at the start (position_error_m), which
    # over the arc's 286 m northward differ by tan(lat) dlat = 2.6e-5 from the path's
    assert d[1] == pytest.approx(r, rel=1e-6) and d[0] == pytest.approx(r, rel=3e-5)
    assert end.yaw_rad == pytest.approx(math.pi / 2) and end.velocity_enu == pytest.approx([10.0, 0.0, 0.0], abs=1e-9)


def test_perfect_sensors_on_the_manoeuvres_leave_only_the_cores_step_size_residual(tmp_path):
    """With every sensor error off what is left is the mechanisation's own
    error, which falls as T^2 (the core's second-order coning terms): at 4x
    the rate ~16x smaller.  A truth or IMU inconsistency would not scale so."""
    found = {}
    for rate in (100, 400):
        s = sc.load(_scenario(tmp_path, MANOEUVRES, extra=f'rate = "{rate} Hz"\n')).with_errors_off()
        r = run_sil(replace(s, navigation=replace(s.navigation, vertical="free")))
        found[rate] = (max(r.max_abs()["dVe_max_mps"], r.max_abs()["dVn_max_mps"]),
                       float(np.abs(r.attitude_error_n_rad).max()))
        assert r.saturated_samples == 0
    assert found[100][0] < 1e-3 and found[100][1] < 1e-6  # 20 m/s, 45 deg of bank, 90 deg of turn
    assert found[100][0] / found[400][0] > 10 and found[100][1] / found[400][1] > 10


@pytest.mark.parametrize("rows, fragment", [
    (["10,0,0,0"], "line 2: 4 values; the header names 5"),
    (["ten,0,0,0,0"], "line 2: duration_s: 'ten' is not a number"),
    (["10.005,0,0,0,0"], "line 2: duration_s 10.005: must be a positive whole number of IMU steps (10 ms)"),
    (["0,0,0,0,0"], "must be a positive whole number"),
    (["10,600,0,0,0"], "yaw_rate_degps 600: allowed [-500, 500] deg/s"),
    (["10,0,0,0,0", "100,0,1,0,0"], "line 3: the pitch reaches 100 deg at t = 110 s"),
    (["10,0,0,0,-1"], "line 2: the speed reaches -10 m/s at t = 10 s"),
    ([], "no segments after the header"),
])
def test_a_malformed_motion_file_names_its_line(tmp_path, rows, fragment):
    with pytest.raises(sc.ScenarioError) as exc:
        sc.load(_scenario(tmp_path, rows, duration="5 s"))
    assert fragment in str(exc.value) and "m.csv" in str(exc.value)


def test_the_header_and_the_coverage_are_checked(tmp_path):
    (tmp_path / "m.csv").write_text("duration,yaw_rate\n10,0\n")
    path = tmp_path / "s.toml"
    path.write_text(f'base = "{PAPER / "scheme3.toml"}"\nduration = "5 s"\n[trajectory]\nkind = "motion"\n'
                    'motion_file = "m.csv"\n')
    with pytest.raises(sc.ScenarioError, match="line 1: header 'duration,yaw_rate'; expected the columns"):
        sc.load(path)
    with pytest.raises(sc.ScenarioError, match="runs past the motion file's 20 s"):
        sc.load(_scenario(tmp_path, ["20,0,0,0,0"], duration="30 s"))
    with pytest.raises(sc.ScenarioError, match="trajectory.motion_file: applies to kind = 'motion' only"):
        p = tmp_path / "ship.toml"
        p.write_text(f'base = "{PAPER / "scheme3.toml"}"\n[trajectory]\nkind = "ship"\nmotion_file = "m.csv"\n')
        sc.load(p)
    with pytest.raises(sc.ScenarioError, match="needs a motion file"):
        p = tmp_path / "none.toml"
        p.write_text(f'base = "{PAPER / "scheme3.toml"}"\n[trajectory]\nkind = "motion"\n')
        sc.load(p)


def test_the_example_scenario_loads_and_its_file_covers_it():
    s = sc.load(REPO / "scenarios" / "examples" / "vehicle-turns.toml")
    assert s.trajectory.kind == "motion" and len(s.trajectory.segments) > 5
    assert sum(x.duration_s for x in s.trajectory.segments) >= s.duration_s


def test_self_alignment_is_refused_on_a_moving_base(tmp_path):
    # a motion file moves the base: the alignment's zero-velocity measurements would be false
    with pytest.raises(sc.ScenarioError, match="alignment.mode: .*no net motion"):
        sc.load(_scenario(tmp_path, ["300,0,0,0,0"], extra='[alignment]\nmode = "self-align"\n'))
