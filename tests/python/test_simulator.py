"""The simulated world (issue 3): ideal increments against an independent
high-rate integration, closure with the navigation core, the error model's
statistics, quantisation, determinism, turntable schemes."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rins.sil import run_sil
from rins.sim import earth, units
from rins.sim.rotations import dcm_b_s
from rins.sim.scenario import Scenario, TrajectoryConfig, TriadConfig, TurntableConfig
from rins.sim.simulation import Simulation, ThreadChoice
from rins.sim.turntable import (
    MODE_RATE,
    Command,
    CommandFollower,
    SchemePlan,
    TurntableState,
    angle_at,
    plan_move,
    propagate,
)

D = units.DEG

SHIP = TrajectoryConfig(kind="ship", speed_mps=6.0, course_rad=40 * D, roll_amplitude_rad=8 * D, roll_period_s=9.0,
                        pitch_amplitude_rad=3 * D, pitch_period_s=7.0, yaw_amplitude_rad=4 * D, yaw_period_s=15.0,
                        heave_amplitude_m=1.5, heave_period_s=8.0)
MOORED = TrajectoryConfig(kind="moored", roll_amplitude_rad=5 * D, roll_period_s=9.0, pitch_amplitude_rad=2 * D,
                          pitch_period_s=7.0, yaw_amplitude_rad=2 * D, yaw_period_s=15.0, heave_amplitude_m=1.0,
                          heave_period_s=8.0, surge_amplitude_m=2.0, surge_period_s=12.0, sway_amplitude_m=3.0,
                          sway_period_s=10.0)
SPIN = TurntableConfig(scheme="continuous", rate_rad_s=6 * D, acceleration_rad_s2=10 * D)


# ------------------------------------------------ independent kinematics (ECEF / inertial)

def _ecef(lat, lon, h):
    n = earth.A / np.sqrt(1 - earth.E2 * np.sin(lat) ** 2)
    return np.stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon),
                     (n * (1 - earth.E2) + h) * np.sin(lat)], axis=-1)


def _c_n_e(lat, lon):
    """ENU -> ECEF: columns east, north, up."""
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    east = np.stack([-so, co, np.zeros_like(so)], -1)
    north = np.stack([-sl * co, -sl * so, cl], -1)
    up = np.stack([cl * co, cl * so, sl], -1)
    return np.stack([east, north, up], -1)


def _c_e_i(t):
    c, s = np.cos(earth.OMEGA_IE * t), np.sin(earth.OMEGA_IE * t)
    m = np.zeros(np.shape(t) + (3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1], m[..., 2, 2] = c, -s, s, c, 1.0
    return m


class Independent:
    """Sensed rate and specific force from the truth by a different route:
    the attitude of s in the inertial frame differentiated numerically, and
    the inertial velocity differentiated numerically minus gravitation."""

    def __init__(self, sim: Simulation):
        self.traj = sim.trajectory
        self.plan = SchemePlan(sim.scenario.turntable, sim.step_s)
        self.step = sim.step_s
        n = sim.n_steps + 2
        accel = self.plan.accelerations(1, n)
        theta_end, omega_end = propagate(TurntableState(self.plan.initial_angle_rad, 0.0), accel, self.step)
        self.theta0 = np.concatenate([[self.plan.initial_angle_rad], theta_end])
        self.omega0 = np.concatenate([[0.0], omega_end])
        self.accel = np.concatenate([accel, [0.0]])

    def theta(self, t):
        k = np.floor(t / self.step + 1e-12).astype(int)
        before = k < 0  # at rest before the start
        k = np.maximum(k, 0)
        th = angle_at(self.theta0[k], self.omega0[k], self.accel[k], t - k * self.step)
        return np.where(before, self.theta0[0], th)

    def c_s_i(self, t):
        st = self.traj.state(t)
        c_s_b = np.swapaxes(dcm_b_s(self.theta(t)), -1, -2)
        return _c_e_i(t) @ _c_n_e(st.latitude_rad, st.longitude_rad) @ st.c_b_n @ c_s_b

    def v_i(self, t):
        st = self.traj.state(t)
        r_e = _ecef(st.latitude_rad, st.longitude_rad, st.height_m)
        v_e = np.einsum("nij,nj->ni", _c_n_e(st.latitude_rad, st.longitude_rad), st.velocity_enu)
        omega = np.array([0.0, 0.0, earth.OMEGA_IE])
        return np.einsum("nij,nj->ni", _c_e_i(t), v_e + np.cross(omega, r_e))

    def omega_s(self, t, h=1e-5):
        a, b = self.c_s_i(t - h), self.c_s_i(t + h)
        d = np.swapaxes(a, -1, -2) @ b  # rotation of s from t-h to t+h, in s
        vec = 0.5 * np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0], d[:, 1, 0] - d[:, 0, 1]], -1)
        return vec / (2 * h)

    def f_s(self, t, h=1e-3):
        a_i = (self.v_i(t + h) - self.v_i(t - h)) / (2 * h)
        st = self.traj.state(t)
        c_n_e = _c_n_e(st.latitude_rad, st.longitude_rad)
        r_e = _ecef(st.latitude_rad, st.longitude_rad, st.height_m)
        g_e = -earth.normal_gravity(st.latitude_rad, st.height_m)[:, None] * c_n_e[:, :, 2]
        omega = np.array([0.0, 0.0, earth.OMEGA_IE])
        gravitation_e = g_e + np.cross(omega, np.cross(omega, r_e))
        f_i = a_i - np.einsum("nij,nj->ni", _c_e_i(t), gravitation_e)
        return np.einsum("nji,nj->ni", self.c_s_i(t), f_i)

    def increments(self, k0, n, sub=16):
        """Simpson's rule with `sub` intervals per step."""
        x = np.linspace(0.0, 1.0, sub + 1)
        w = np.ones(sub + 1)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        w *= self.step / (3 * sub)
        t = ((np.arange(k0, k0 + n) - 1)[:, None] + x[None, :]) * self.step
        om = self.omega_s(t.ravel()).reshape(n, sub + 1, 3)
        fs = self.f_s(t.ravel()).reshape(n, sub + 1, 3)
        return np.einsum("nkj,k->nj", om, w), np.einsum("nkj,k->nj", fs, w)


@pytest.mark.parametrize("trajectory", [TrajectoryConfig(), SHIP, MOORED], ids=["stationary", "ship", "moored"])
def test_ideal_increments_match_an_independent_high_rate_integration(trajectory):
    s = Scenario(duration_s=3.0, trajectory=trajectory, turntable=SPIN)  # includes the spin-up
    sim = Simulation(s, chunk_steps=300, keep_ideal=True)
    chunk = next(iter(sim))
    ref = Independent(sim)
    # (from step 2: the reference differentiates across t = 0, where the table starts from rest)
    for k0 in (2, 150):  # while the table accelerates, and later
        dtheta, dv = ref.increments(k0, 40)
        np.testing.assert_allclose(chunk.ideal_dtheta[k0 - 1:k0 + 39], dtheta, rtol=0, atol=2e-11)
        # 2e-9 m/s per 10 ms step is 2e-7 m/s^2: far below 1 mGal (1e-5 m/s^2)
        np.testing.assert_allclose(chunk.ideal_dv[k0 - 1:k0 + 39], dv, rtol=0, atol=2e-9)


@pytest.mark.parametrize("trajectory", [SHIP, MOORED], ids=["ship", "moored"])
def test_trajectory_is_self_consistent(trajectory):
    s = Scenario(duration_s=100.0, trajectory=trajectory, initial=replace(Scenario().initial, yaw_rad=30 * D))
    traj = Simulation(s).trajectory
    t = np.linspace(10, 90, 50)
    h = 1e-3
    a, b = traj.state(t - h), traj.state(t + h)
    mid = traj.state(t)
    v_north = (b.latitude_rad - a.latitude_rad) / (2 * h) * (earth.radius_meridian(mid.latitude_rad) + mid.height_m)
    v_east = ((b.longitude_rad - a.longitude_rad) / (2 * h)
              * (earth.radius_prime_vertical(mid.latitude_rad) + mid.height_m) * np.cos(mid.latitude_rad))
    v_up = (b.height_m - a.height_m) / (2 * h)
    np.testing.assert_allclose(np.stack([v_east, v_north, v_up], -1), mid.velocity_enu, atol=1e-6)
    # and the acceleration is the velocity's derivative
    np.testing.assert_allclose((b.velocity_enu - a.velocity_enu) / (2 * h), mid.acceleration_enu, atol=1e-5)


def test_moored_ship_oscillates_about_its_anchor_point():
    s = Scenario(duration_s=600.0, trajectory=MOORED, initial=replace(Scenario().initial, yaw_rad=30 * D))
    traj = Simulation(s).trajectory
    t = np.linspace(0.0, 600.0, 6001)
    st = traj.state(t)
    i = s.initial
    d = earth.position_error_m(st.latitude_rad, st.longitude_rad, st.height_m, i.latitude_rad, i.longitude_rad,
                               i.height_m)
    # surge along the heading (030), sway across it: no net motion, bounded by the amplitudes
    forward = np.array([math.sin(30 * D), math.cos(30 * D)])
    np.testing.assert_allclose(d[:, :2] @ forward, 2.0 * np.sin(2 * np.pi * t / 12.0), atol=1e-6)
    np.testing.assert_allclose(d[:, 2], 1.0 * np.sin(2 * np.pi * t / 8.0), atol=1e-9)
    assert np.max(np.abs(st.yaw_rad - 30 * D)) == pytest.approx(2 * D, rel=1e-3)


def test_perfect_sensors_stationary_24h_closes_within_1m():
    r = run_sil(Scenario(duration_s=86400.0, turntable=SPIN))
    assert np.max(np.hypot(r.position_error_enu_m[:, 0], r.position_error_enu_m[:, 1])) < 1.0
    assert np.max(np.abs(r.velocity_error_enu_mps)) < 1e-3


def test_perfect_sensors_ship_1h_closes_within_5m():
    r = run_sil(Scenario(duration_s=3600.0, trajectory=SHIP, turntable=SPIN))
    assert np.max(np.hypot(r.position_error_enu_m[:, 0], r.position_error_enu_m[:, 1])) < 5.0
    assert np.max(np.abs(r.attitude_error_n_rad)) < 1e-5


def _noise_only(noise=0.0, random_walk=0.0, gm=0.0, tau=600.0, lsb=1e-12):
    g = TriadConfig(noise=(noise,) * 3, random_walk=(random_walk,) * 3, bias_instability=(gm,) * 3,
                    correlation_time_s=tau, lsb=lsb)
    return Scenario(duration_s=2000.0, gyro=g, accel=TriadConfig(lsb=1e-9),
                    initial=replace(Scenario().initial, roll_rad=0.0, yaw_rad=0.0))


def _gyro_rate_errors(s: Scenario) -> np.ndarray:
    """Measured minus ideal rate of gyro axis 1 (forward) per sample, rad/s."""
    sim = Simulation(s, chunk_steps=50_000, keep_ideal=True)
    out = []
    for ch in sim:
        ideal = ch.ideal_dtheta @ sim.gyro.measurement_matrix.T
        out.append((ch.gyro_counts * s.gyro.lsb - ideal)[:, 0] / s.step_s)
    return np.concatenate(out)


def _allan(x: np.ndarray, m: int) -> float:
    n = x.size // m
    means = x[: n * m].reshape(n, m).mean(axis=1)
    return math.sqrt(0.5 * np.mean(np.diff(means) ** 2))


def test_white_noise_statistics_and_allan_slope():
    sigma = 0.01 * D  # rad/s at the sample rate
    e = _gyro_rate_errors(_noise_only(noise=sigma))
    n = e.size
    assert abs(e.mean()) < 5 * sigma / math.sqrt(n)
    assert e.var() == pytest.approx(sigma**2, rel=5 * math.sqrt(2 / n))
    taus = [1, 10, 100]
    adev = [_allan(e, m) for m in taus]
    slope = np.polyfit(np.log10(taus), np.log10(adev), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.05)
    assert adev[0] == pytest.approx(sigma, rel=0.05)


def test_random_walk_units():
    arw = 0.1 * D / 60.0  # 0.1 deg/sqrt(h) in rad/sqrt(s)
    e = _gyro_rate_errors(_noise_only(random_walk=arw))
    # white rate noise of PSD arw^2: per-sample sigma = arw / sqrt(T)
    assert e.std() == pytest.approx(arw / math.sqrt(0.01), rel=0.02)


def test_bias_instability_is_first_order_gauss_markov():
    sigma, tau = 1e-4, 30.0
    s = replace(_noise_only(gm=sigma, tau=tau), duration_s=6000.0)
    e = _gyro_rate_errors(s)[::100]  # one value a second
    assert e.std() == pytest.approx(sigma, rel=0.25)
    lag = int(tau)
    rho = np.corrcoef(e[:-lag], e[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1), abs=0.12)


def test_quantisation_conserves_the_remainder():
    # coarse lsb so quantisation matters; no other errors
    s = Scenario(duration_s=50.0, turntable=SPIN,
                 gyro=TriadConfig(lsb=1e-6, alpha_rad=(15 * D, 30 * D, 45 * D), beta_rad=(60 * D, 75 * D, 60 * D)),
                 accel=TriadConfig(lsb=1e-4))
    sim = Simulation(s, chunk_steps=777, keep_ideal=True)
    total_counts = np.zeros(3)
    total_true = np.zeros(3)
    for ch in sim:
        assert np.all(ch.gyro_counts == np.round(ch.gyro_counts))
        total_counts += ch.gyro_counts.sum(axis=0)
        total_true += (ch.ideal_dtheta @ sim.gyro.measurement_matrix.T).sum(axis=0) / s.gyro.lsb
        excess = total_true - total_counts
        assert np.all(excess >= -1e-6) and np.all(excess < 1 + 1e-6)  # within one lsb, always


class _FixedChoice(ThreadChoice):
    """A ThreadChoice whose answers are given (cycled), whatever the timings."""

    def __init__(self, answers: list[bool]):
        super().__init__()
        self.answers = answers

    def next(self) -> bool:
        self._asked += 1
        return self.answers[(self._asked - 1) % len(self.answers)]


@pytest.mark.parametrize("trajectory", [SHIP, TrajectoryConfig()], ids=["ship", "stationary"])
def test_chunking_threads_and_recycling_do_not_change_a_bit(trajectory):
    """Chunks of 3000 steps run in two threads (PARALLEL_MIN_STEPS) every
    time, or one time in two, of 1000 and 777 in one; parallel=False and
    recycled arrays in between."""
    s = Scenario(
        duration_s=30.0, trajectory=trajectory,
        turntable=replace(SPIN, encoder_noise_rad=1e-5, encoder_resolution_rad=1e-6),
        gyro=TriadConfig(noise=(1e-6,) * 3, bias_instability=(1e-7,) * 3, correlation_time_s=60.0),
        accel=TriadConfig(lsb=1e-9, noise=(1e-5,) * 3))
    runs = []
    sims = [Simulation(s, chunk_steps=3000, thread_choice=_FixedChoice([True])), Simulation(s, chunk_steps=1000),
            Simulation(s, chunk_steps=777), Simulation(s, chunk_steps=3000, thread_choice=_FixedChoice([False, True])),
            Simulation(s, chunk_steps=3000, parallel=False), Simulation(s, chunk_steps=2500, recycle=1),
            Simulation(replace(s, duration_s=0.5), chunk_steps=1)]
    for sim in sims:
        # (copies: a recycled chunk's arrays are written again two chunks on)
        parts = [(p.gyro_counts.copy(), p.accel_counts.copy(), p.encoder_rad.copy()) for p in sim]
        runs.append(tuple(np.concatenate([p[i] for p in parts]) for i in range(3)))
    for other in runs[1:-1]:
        for a, b in zip(runs[0], other):
            assert a.tobytes() == b.tobytes()
    for a, b in zip(runs[0], runs[-1]):
        assert a[: b.shape[0]].tobytes() == b.tobytes()


def test_thread_choice_tries_both_ways_keeps_the_faster_and_probes_the_other():
    choice = ThreadChoice(probe_every=4, memory=3)
    ways = []
    for k in range(13):
        way = choice.next()
        ways.append(way)
        choice.record(way, 100.0 if k == 0 else 1.0 if way else 2.0)  # two threads twice as fast
    # the first chunk (the kernels' loading, however slow) not counted; then each way once (two
    # threads first), then the faster, and the other every fourth chunk asked (the 4th, 8th, 12th)
    assert ways == [True, True, False, False, True, True, True, False, True, True, True, False, True]
    assert choice.two_threads_faster() is True
    assert choice.chunks == {True: 9, False: 4}
    # one thread becomes the faster: a median of three needs two slow chunks of the other way
    for _ in range(40):
        way = choice.next()
        choice.record(way, 5.0 if way else 2.0)
    assert choice.two_threads_faster() is False
    assert [choice.next() for _ in range(4)].count(True) == 1  # the probe
    with pytest.raises(ValueError, match="probe_every"):
        ThreadChoice(probe_every=1)


def test_seed_makes_runs_identical_and_distinct():
    s = Scenario(duration_s=5.0, gyro=TriadConfig(noise=(1e-6,) * 3))
    a = next(iter(Simulation(s))).gyro_counts
    b = next(iter(Simulation(s))).gyro_counts
    c = next(iter(Simulation(replace(s, seed=2)))).gyro_counts
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_plan_move_respects_limits_and_lands_exactly():
    step = 0.01
    for angle in (math.pi, -0.3, 4 * math.pi, 1e-3):
        a = plan_move(angle, 6 * D, 10 * D, step)
        theta, omega = propagate(TurntableState(), a, step)
        assert theta[-1] == pytest.approx(angle, abs=1e-12)
        assert abs(omega[-1]) < 1e-12
        assert np.max(np.abs(omega)) <= 6 * D + 1e-12
        assert np.max(np.abs(a)) <= 10 * D + 1e-12


def test_reversing_and_positions_schemes_return_to_start():
    step = 0.01
    for cfg in (TurntableConfig(scheme="reversing", turns_per_reversal=2),
                TurntableConfig(scheme="positions", positions_rad=(0.0, 90 * D, 180 * D, 270 * D), dwell_s=5.0)):
        plan = SchemePlan(cfg, step)
        period = plan._period.size
        theta, omega = propagate(TurntableState(plan.initial_angle_rad, 0.0), plan.accelerations(1, period), step)
        assert theta[-1] == pytest.approx(plan.initial_angle_rad, abs=1e-9)
        assert abs(omega[-1]) < 1e-12
    plan = SchemePlan(TurntableConfig(scheme="reversing", turns_per_reversal=2), step)
    theta, _ = propagate(TurntableState(), plan.accelerations(1, plan._period.size // 2), step)
    assert theta[-1] == pytest.approx(4 * math.pi, abs=1e-9)  # two full turns, then back


def test_command_follower_equals_the_continuous_plan_bit_for_bit():
    # An invariant the HIL/SIL equality rests on: the HIL turntable obeying
    # the firmware's RATE command moves exactly as the SIL scheme plans.
    step = 0.01
    plan = SchemePlan(SPIN, step)
    follower = CommandFollower(SPIN, step, TurntableState())
    follower.command(Command(MODE_RATE, SPIN.rate_rad_s))
    a_plan = plan.accelerations(1, 500)
    a_follow = np.concatenate([follower.accelerations(1) for _ in range(500)])
    assert a_plan.tobytes() == a_follow.tobytes()


def test_encoder_reads_bias_and_quantises():
    rng = np.random.default_rng(0)
    from rins.sim.turntable import Encoder
    cfg = TurntableConfig(encoder_bias_rad=units.ARCMIN, encoder_resolution_rad=units.ARCSEC)
    enc = Encoder(cfg, 0.01, rng)
    th = np.array([0.1, 1.0])
    r = enc.read(th, np.zeros(2), np.zeros(2), th, np.zeros(2), np.zeros(2))
    assert np.all(np.abs(r - (th + units.ARCMIN)) <= 0.5 * units.ARCSEC + 1e-15)
    # whole arcseconds (to the encoder's own 2^-32 turn, 3e-4 arcsec)
    np.testing.assert_allclose(r / units.ARCSEC, np.round(r / units.ARCSEC), rtol=0, atol=1e-3)
