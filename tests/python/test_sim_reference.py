"""The compiled simulator against the numpy implementation it replaced
(rins.sim.reference, frozen): for a given scenario and seed the counts, the
encoder readings, the ideal increments, the turntable and the carried error
state must not differ by a single bit, whatever the chunking and whether the
work is shared between two threads or not.  The random streams are checked
against numpy's own Generator directly."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rins import bench
from rins.sim import kernels, reference, simulation, units
from rins.sim.rng import Sfc64Stream
from rins.sim.scenario import Scenario, TrajectoryConfig, TriadConfig, TurntableConfig
from rins.sim.simulation import Simulation
from rins.sim.turntable import SchemePlan, TurntableState, propagate

D = units.DEG

SHIP = TrajectoryConfig(kind="ship", speed_mps=6.0, course_rad=40 * D, roll_amplitude_rad=8 * D, roll_period_s=9.0,
                        pitch_amplitude_rad=3 * D, pitch_period_s=7.0, yaw_amplitude_rad=4 * D, yaw_period_s=15.0,
                        heave_amplitude_m=1.5, heave_period_s=8.0)
NOISY_GYRO = TriadConfig(alpha_rad=(45 * D, 60 * D, 75 * D), beta_rad=(60 * D, 15 * D, 30 * D), bias=(1e-7,) * 3,
                         scale_factor=(1e-6, -2e-6, 3e-6),
                         misalignment_rad=((0, 5e-6, -5e-6), (5e-6, 0, 5e-6), (-5e-6, 5e-6, 0)),
                         noise=(1e-6,) * 3, random_walk=(1e-6,) * 3, bias_instability=(1e-7,) * 3,
                         correlation_time_s=60.0,
                         lsb=1e-9)
NOISY_ACCEL = replace(NOISY_GYRO, bias=(2e-5,) * 3, noise=(1e-5,) * 3, bias_instability=(1e-6,) * 3, lsb=1e-7)


def _bits(a) -> bytes:
    return np.ascontiguousarray(a).tobytes()


# ------------------------------------------------------------ random streams

@pytest.mark.parametrize("seed", [0, 1, 20150101])
def test_sfc64_normals_are_numpys_bit_for_bit(seed):
    generator = np.random.Generator(np.random.SFC64(np.random.SeedSequence(seed)))
    generator.standard_normal(3, dtype=np.float32)  # odd: a 32-bit half is left buffered
    stream = Sfc64Stream(generator)
    parts = [stream.standard_normal_f32(m) for m in (1, 2, 5, 777, 4_000_000, 0, 1)]
    mine = np.concatenate(parts)
    numpys = generator.standard_normal(mine.size, dtype=np.float32)
    assert _bits(mine) == _bits(numpys)
    # the draws went through every branch of the ziggurat: the tail beyond
    # r = 3.654 (a few in 10^4) as well as the layers
    assert np.count_nonzero(np.abs(numpys) > 3.6541529) > 100
    # and the stream's state is the generator's
    state = generator.bit_generator.state
    assert list(stream.state[:4]) == list(state["state"]["state"])
    assert (int(stream.state[4]), int(stream.state[5])) == (state["has_uint32"], state["uinteger"])


def test_sfc64_stream_needs_sfc64():
    with pytest.raises(TypeError, match="SFC64"):
        Sfc64Stream(np.random.default_rng(0))


# ---------------------------------------------------------------- turntable

def test_propagate_matches_numpys_extended_precision_sums():
    rng = np.random.default_rng(5)
    a = np.concatenate([rng.normal(0, 0.3, 5000), np.zeros(3000), np.full(2000, -0.2)])
    mine, ref = TurntableState(1234.5, 0.7), TurntableState(1234.5, 0.7)
    for lo, hi in ((0, 1), (1, 4001), (4001, 4001), (4001, 10000)):
        th, om = propagate(mine, a[lo:hi], 0.01)
        th_ref, om_ref = reference.propagate(ref, a[lo:hi], 0.01)
        assert _bits(th) == _bits(th_ref) and _bits(om) == _bits(om_ref)
        assert np.longdouble(mine.theta_rad) == ref.theta_rad and mine.omega_rad_s == ref.omega_rad_s
    # the extended precision is really used: in double the sum drifts
    assert np.longdouble(mine.theta_rad) != np.longdouble(float(mine.theta_rad)) or not kernels.LONGDOUBLE_IS_X87


@pytest.mark.parametrize("cfg", [
    TurntableConfig(scheme="continuous", rate_rad_s=-6 * D),
    TurntableConfig(scheme="reversing", turns_per_reversal=1, rate_rad_s=20 * D, acceleration_rad_s2=50 * D),
    TurntableConfig(scheme="positions", positions_rad=(0.0, 90 * D, 180 * D), dwell_s=0.5, rate_rad_s=30 * D),
    TurntableConfig(scheme="none"),
], ids=["continuous", "reversing", "positions", "none"])
def test_scheme_accelerations_match(cfg):
    plan = SchemePlan(cfg, 0.01)
    for first, n in ((1, 1), (1, 100), (37, 5000), (4999, 12345)):
        assert _bits(plan.accelerations(first, n)) == _bits(reference.scheme_accelerations(plan, first, n))


# -------------------------------------------------------------- simulations

SCENARIOS = {
    # the benchmark: the paper's set-up, every error on (spin-up, then steady)
    "paper-all-errors": replace(bench.paper_scenario(400.0), seed=7),
    "ship": Scenario(duration_s=60.0, trajectory=SHIP, gyro=NOISY_GYRO, accel=NOISY_ACCEL,
                     turntable=TurntableConfig(scheme="continuous", rate_rad_s=6 * D, encoder_noise_rad=1e-5,
                                               encoder_resolution_rad=1e-6, encoder_delay_s=5e-5)),
    "reversing": Scenario(duration_s=150.0, gyro=NOISY_GYRO, accel=NOISY_ACCEL,
                          turntable=TurntableConfig(scheme="reversing", rate_rad_s=20 * D, acceleration_rad_s2=50 * D,
                                                    encoder_noise_rad=units.ARCSEC, encoder_delay_s=-5e-5)),
    "positions": Scenario(duration_s=120.0, gyro=NOISY_GYRO, accel=NOISY_ACCEL,
                          turntable=TurntableConfig(scheme="positions", positions_rad=(0.0, 90 * D, 180 * D, 270 * D),
                                                    dwell_s=10.0, rate_rad_s=30 * D, encoder_bias_rad=units.ARCMIN)),
    # 10 Hz at 60 deg/s: the table turns 0.1 rad a step, past the series (Gauss-Legendre at rest)
    "fast-table": Scenario(duration_s=600.0, rate_hz=10.0, gyro=NOISY_GYRO, accel=NOISY_ACCEL,
                           turntable=TurntableConfig(scheme="continuous", rate_rad_s=60 * D,
                                                     acceleration_rad_s2=100 * D)),
    # an accelerometer lsb so fine that counts pass int32: saturation
    "saturating": Scenario(duration_s=20.0, gyro=NOISY_GYRO, accel=replace(NOISY_ACCEL, lsb=1e-12),
                           turntable=TurntableConfig(scheme="continuous")),
}


def _run(cls, scenario: Scenario, chunk_steps: int, **options):
    sim = cls(scenario, chunk_steps=chunk_steps, keep_ideal=True, **options)
    fields = ("gyro_counts", "accel_counts", "encoder_rad", "ideal_dtheta", "ideal_dv", "theta_rad",
              "table_rate_rad_s", "output_steps")
    # each chunk's arrays copied as it comes (with recycle they are written again later)
    chunks = [{f: np.array(getattr(c, f)) for f in fields} | {"truth": c.truth, "first_step": c.first_step}
              for c in sim]
    out = {f: np.concatenate([c[f] for c in chunks]) for f in fields}
    out["truth_latitude"] = np.concatenate([c["truth"].latitude_rad for c in chunks])
    out["truth_yaw"] = np.concatenate([c["truth"].yaw_rad for c in chunks])
    out["first_steps"] = np.array([c["first_step"] for c in chunks])
    out["initial_encoder"] = np.array([sim.initial_encoder_rad])
    for name in ("gyro", "accel"):
        st = getattr(sim, name).state
        out[f"{name}_remainder"] = st.remainder
        out[f"{name}_nodes"] = st.nodes
        out[f"{name}_state"] = np.array([st.first_node, st.saturated])
    out["table"] = np.array([np.longdouble(sim.turntable.theta_rad)])
    out["table_rate"] = np.array([sim.turntable.omega_rad_s])
    return out


def _assert_same(mine: dict, ref: dict) -> None:
    assert mine.keys() == ref.keys()
    for key in mine:
        assert mine[key].shape == ref[key].shape, key
        assert _bits(mine[key]) == _bits(ref[key]), f"{key}: {np.count_nonzero(mine[key] != ref[key])} values differ"


@pytest.mark.parametrize("name", list(SCENARIOS))
@pytest.mark.parametrize("chunk_steps", [4096, 777])
def test_simulation_matches_the_numpy_reference(name, chunk_steps):
    # 4096 steps: two threads per chunk; 777: one.  Neither divides a second
    # at 100 Hz, so chunks split the Gauss-Markov intervals and carry
    # quantisation remainders across their boundaries.
    s = SCENARIOS[name]
    mine = _run(Simulation, s, chunk_steps)
    _assert_same(mine, _run(reference.Simulation, s, chunk_steps))
    if name == "saturating":
        assert mine["accel_state"][1] > 0
        assert mine["accel_counts"].max() == 2**31 - 1
    if name == "paper-all-errors":
        assert np.any(mine["gyro_nodes"] != 0) and np.any(mine["accel_nodes"] != 0)


def test_tiny_chunks_match_the_numpy_reference():
    s = replace(SCENARIOS["ship"], duration_s=2.5)
    for chunk_steps in (1, 3):
        _assert_same(_run(Simulation, s, chunk_steps), _run(reference.Simulation, s, chunk_steps))


def test_threads_do_not_change_a_bit(monkeypatch):
    s = replace(SCENARIOS["paper-all-errors"], duration_s=100.0)
    monkeypatch.setattr(simulation, "PARALLEL_MIN_STEPS", 1)
    two = _run(Simulation, s, 2501)
    monkeypatch.setattr(simulation, "PARALLEL_MIN_STEPS", math.inf)
    one = _run(Simulation, s, 2501)
    _assert_same(two, one)


@pytest.mark.parametrize("name", ["paper-all-errors", "positions"])
def test_recycled_arrays_change_no_bit(name):
    # a ring of 2 sets of arrays written again and again, the last chunk shorter
    s = SCENARIOS[name]
    recycled = _run(Simulation, s, 3001, recycle=1)
    _assert_same(recycled, _run(reference.Simulation, s, 3001))


def test_recycle_writes_the_arrays_of_k_chunks_before():
    sim = Simulation(replace(SCENARIOS["ship"], duration_s=10.0), chunk_steps=100, recycle=2)
    chunks = list(sim)
    assert chunks[0].gyro_counts.base is chunks[3].gyro_counts.base  # ring of 3
    assert chunks[0].gyro_counts.base is not chunks[1].gyro_counts.base
    with pytest.raises(ValueError, match="recycle"):
        Simulation(SCENARIOS["ship"], recycle=-1)
