"""`rins replay`: recorded logs through the core.  A log of the simulator's
own counts gives the SIL run's solutions bit for bit; the same samples as
rates or increments in other units navigate the same to round-off; an IMU
at rest whose rates and forces are written down from the earth's rotation
and gravity (an independent model) navigates without error; a CAN log of
the DBC's frames, with samples dropped, is filled as the firmware fills it;
and every malformed log is one line naming the column or row."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import can
import numpy as np
import pytest

from rins.io.imu_log import LogError, open_imu_log
from rins.io.navigation import NavStates, navigation_table
from rins.io.runs import RunRecorder
from rins.io.vocabulary import SIL_RESOLUTION
from rins.replay import replay
from rins.sil import run_sil
from rins.sim import earth
from rins.sim import scenario as sc
from rins.sim.installation import measurement_matrix
from rins.sim.rotations import dcm_b_n_from_euler
from rins.sim.simulation import Simulation
from rins.sim.units import DEG

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "scenarios" / "paper"
RINS = [sys.executable, "-m", "rins"]
TRUTH = ("lat_deg", "lon_deg", "height_m", "ve_mps", "vn_mps", "vu_mps", "roll_deg", "pitch_deg", "yaw_deg")


def _scenario(seconds: float = 120.0) -> sc.Scenario:
    return replace(sc.load(PAPER / "scheme3.toml"), duration_s=seconds)


def _simulated_log(s: sc.Scenario, gyro: str = "count", accel: str = "count") -> tuple[list[str], np.ndarray]:
    """Every sample of the simulator (counts, or SI in the unit asked for) with
    the truth, and a first row at t = 0 with the encoder's initial reading."""
    sim = Simulation(s, output_every=1)
    rows = []
    for ch in sim:
        t = (ch.first_step + np.arange(ch.n)) * s.step_s
        nav = navigation_table(t, NavStates.from_truth(ch.truth))
        g = ch.gyro_counts * s.gyro.lsb  # rad over the step
        a = ch.accel_counts * s.accel.lsb  # m/s over the step
        g = {"count": ch.gyro_counts, "rad": g, "degps": g / s.step_s / DEG, "degph": g / s.step_s / (DEG / 3600)}[gyro]
        a = {"count": ch.accel_counts, "mps": a, "mps2": a / s.step_s, "g": a / s.step_s / 9.80665}[accel]
        rows.append(np.column_stack([t, g, a, ch.encoder_rad] + [nav[k] for k in TRUTH]))
    data = np.vstack(rows)
    start = np.concatenate([[0.0], np.zeros(6), [sim.initial_encoder_rad], data[0, 8:]])
    names = ["time_s", *(f"gyro_{i}_{gyro}" for i in (1, 2, 3)), *(f"accel_{i}_{accel}" for i in (1, 2, 3)),
             "encoder_rad", *TRUTH]
    return names, np.vstack([start, data])


def _write_csv(path: Path, names: list[str], data: np.ndarray) -> Path:
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return path


def _replayed(s: sc.Scenario, path: Path, truth: str = "log"):
    rec = RunRecorder(None, "replay", path.stem, SIL_RESOLUTION)
    result = replay(s, open_imu_log(path, s), rec, truth, keep_solutions=True)
    return result, rec


def test_a_log_of_the_simulators_counts_replays_to_the_sil_run_bit_for_bit(tmp_path):
    s = _scenario()
    path = _write_csv(tmp_path / "log.csv", *_simulated_log(s))
    result, rec = _replayed(s, path)
    sil = run_sil(s)
    assert result.steps == s.n_steps and result.outputs == sil.solutions.shape[0] == 120
    for field in ("latitude_rad", "longitude_rad", "velocity_enu_mps", "q_b_n", "yaw_rad"):
        assert np.array_equal(result.solutions[field], sil.solutions[field]), field
    # and its errors against the log's truth are the SIL run's (truth through CSV in degrees: round-off)
    e = rec.errors()
    assert e["dPn_m"] == pytest.approx(sil.position_error_enu_m[:, 1], abs=1e-6)
    assert e["dVe_mps"] == pytest.approx(sil.velocity_error_enu_mps[:, 0], abs=1e-9)


@pytest.mark.parametrize("gyro, accel", [("degps", "mps2"), ("rad", "g"), ("degph", "mps")])
def test_rates_and_increments_in_any_declared_unit_navigate_as_the_counts(tmp_path, gyro, accel):
    s = _scenario(60.0)
    counts, _ = _replayed(s, _write_csv(tmp_path / "c.csv", *_simulated_log(s)))
    other, _ = _replayed(s, _write_csv(tmp_path / "u.csv", *_simulated_log(s, gyro, accel)))
    dlat_m = (other.solutions["latitude_rad"] - counts.solutions["latitude_rad"]) * 6.4e6
    assert np.abs(dlat_m).max() < 1e-6  # the unit conversions cost round-off only
    assert np.abs(other.solutions["velocity_enu_mps"] - counts.solutions["velocity_enu_mps"]).max() < 1e-9


def test_an_imu_at_rest_written_down_from_earth_rate_and_gravity_navigates_without_error(tmp_path):
    """An independent model of the sensors: at rest, omega_ib_b = C_n_b omega_ie
    and f_b = C_n_b (0, 0, g); each sensor measures u_i . x (rows of M)."""
    s = replace(_scenario(600.0), turntable=replace(_scenario().turntable, scheme="none"))
    s = s.with_errors_off()
    i = s.initial
    c_b_n = dcm_b_n_from_euler(i.roll_rad, i.pitch_rad, i.yaw_rad)
    omega_n = np.array([0.0, earth.OMEGA_IE * math.cos(i.latitude_rad), earth.OMEGA_IE * math.sin(i.latitude_rad)])
    f_n = np.array([0.0, 0.0, float(earth.normal_gravity(i.latitude_rad, i.height_m))])
    gyro = measurement_matrix(s.gyro.alpha_rad, s.gyro.beta_rad, s.gyro.model) @ (c_b_n.T @ omega_n)
    accel = measurement_matrix(s.accel.alpha_rad, s.accel.beta_rad, s.accel.model) @ (c_b_n.T @ f_n)
    n = s.n_steps
    t = np.arange(1, n + 1) * s.step_s
    truth = [np.degrees(i.latitude_rad), np.degrees(i.longitude_rad), i.height_m, 0, 0, 0,
             np.degrees(i.roll_rad), np.degrees(i.pitch_rad), np.degrees(i.yaw_rad)]
    data = np.column_stack([t, np.tile(gyro / DEG, (n, 1)), np.tile(accel, (n, 1)), np.tile(truth, (n, 1))])
    names = ["time_s", "gyro_1_degps", "gyro_2_degps", "gyro_3_degps", "accel_1_mps2", "accel_2_mps2",
             "accel_3_mps2", *TRUTH]
    path = _write_csv(tmp_path / "rest.csv", names, data)
    log = open_imu_log(path, s)
    assert any("no encoder column" in note for note in log.notes)
    rec = RunRecorder(None, "replay", "rest", SIL_RESOLUTION)
    replay(s, log, rec, "log")
    e = rec.errors()
    assert np.abs(e["dVe_mps"]).max() < 1e-6 and np.abs(e["dVn_mps"]).max() < 1e-6
    assert np.abs(e["dPn_m"]).max() < 1e-3 and np.abs(e["heading_error_arcmin"]).max() < 1e-3


def _candump(path: Path, s: sc.Scenario, drop: set[int] = frozenset()) -> None:
    """The simulator's IMU_SAMPLE and TT_ENCODER frames, as rins hil sends them, in a candump -L log."""
    from rins.link.hil.frames import ID, block_frames, message

    writer = can.Logger(str(path))
    sim = Simulation(s, chunk_steps=500)
    t = 0.0
    for ch in sim:
        imu, enc = block_frames(ch, ch.first_step)
        for k, (a, b) in enumerate(zip(imu, enc)):
            seq = ch.first_step + k
            t += s.step_s
            for fid, data in ((ID["TT_ENCODER"], b), (ID["IMU_SAMPLE"], a)):
                if fid == ID["IMU_SAMPLE"] and seq in drop:
                    continue
                msg = message(fid, data)
                msg.timestamp = t
                msg.channel = "vcan0"
                writer(msg)
    writer.stop()


def test_a_can_log_of_the_dbc_frames_replays_as_the_sil_run(tmp_path):
    s = _scenario(60.0)
    _candump(tmp_path / "can.log", s)
    result, rec = _replayed(s, tmp_path / "can.log", truth="scenario")
    sil = run_sil(s)
    assert result.steps == s.n_steps
    # the encoder on the wire has 2^32 counts a turn: 1.5e-9 rad, nothing else differs
    assert rec.errors()["dPn_m"] == pytest.approx(sil.position_error_enu_m[:, 1], abs=1e-4)
    assert rec.errors()["heading_error_arcmin"] == pytest.approx(
        (sil.solutions["yaw_rad"] - s.initial.yaw_rad) / (DEG / 60), abs=1e-3)


def test_missing_can_samples_are_filled_as_the_firmware_fills_them_and_counted(tmp_path):
    s = _scenario(20.0)
    _candump(tmp_path / "can.log", s, drop={100, 101, 102, 1500})
    log = open_imu_log(tmp_path / "can.log", s)
    assert log.counts["imu_missing_filled"] == 4 and log.samples == s.n_steps
    assert any("4 missing IMU samples filled" in note for note in log.notes)
    chunk = next(log.chunks())
    # seqs 100..102 (rows 99..101) hold seq 99's increments, the firmware's fill
    assert all(np.array_equal(chunk.gyro_counts[k], chunk.gyro_counts[98]) for k in (99, 100, 101))
    assert not np.array_equal(chunk.gyro_counts[102], chunk.gyro_counts[98])


def test_the_cli_replays_a_log_into_a_run_folder(tmp_path):
    s = _scenario(30.0)
    names, data = _simulated_log(replace(s, duration_s=30.0))
    path = _write_csv(tmp_path / "log.csv", names, data)
    proc = subprocess.run(RINS + ["replay", str(path), "--scenario", str(PAPER / "scheme3.toml"), "--out",
                                  str(tmp_path / "run"), "--format", "parquet", "--no-progress"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "3000 samples, 30 outputs" in proc.stdout and "heading error max" in proc.stdout
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["kind"] == "replay" and info["truth"] == "log" and info["summary"]["outputs"] == 30
    assert (tmp_path / "run" / "errors.parquet").exists() and not (tmp_path / "run" / "errors.csv").exists()


@pytest.mark.parametrize("header, rows, fragment", [
    ("time_s,accel_1_mps2,accel_2_mps2,accel_3_mps2", ["0.01,0,0,9.8"], "no column gyro_1_<unit>"),
    ("time_s,gyro_1_degps,gyro_2_radps,gyro_3_degps,accel_1_g,accel_2_g,accel_3_g", ["0.01,0,0,0,0,0,1"],
     "different units"),
    ("time_s,gyro_1_mps2,gyro_2_mps2,gyro_3_mps2,accel_1_g,accel_2_g,accel_3_g", ["0.01,0,0,0,0,0,1"],
     "a gyro column's unit is one of"),
    ("time_s,gyro_1_degps,gyro_2_degps,gyro_3_degps,accel_1_g,accel_2_g,accel_3_g,lat_deg", ["0.01,0,0,0,0,0,1,30"],
     "truth columns incomplete"),
    ("time_s,gyro_1_count,gyro_2_count,gyro_3_count,accel_1_count,accel_2_count,accel_3_count,encoder_turns",
     ["0.01,0,0,0,0,0,1,0"], "one of encoder_rad, encoder_deg, encoder_count"),
])
def test_a_log_with_wrong_columns_names_them(tmp_path, header, rows, fragment):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    with pytest.raises(LogError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        log = open_imu_log(path, _scenario())
        list(log.chunks())


@pytest.mark.parametrize("times, fragment", [
    ([0.01, 0.02, 0.05, 0.06], "data row 3: time_s jumps by 0.03 s (3 steps)"),
    ([0.01, 0.02, 0.015], "data row 3: time_s goes back"),
])
def test_a_log_whose_clock_is_not_the_scenarios_rate_names_the_row(tmp_path, times, fragment):
    rows = [f"{t},0,0,0,0,0,1" for t in times]
    path = tmp_path / "gap.csv"
    header = "time_s,gyro_1_degps,gyro_2_degps,gyro_3_degps,accel_1_g,accel_2_g,accel_3_g"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(LogError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        list(open_imu_log(path, _scenario()).chunks())


def test_a_value_beyond_the_cores_count_range_says_to_check_the_unit(tmp_path):
    path = tmp_path / "big.csv"
    path.write_text("time_s,gyro_1_degps,gyro_2_degps,gyro_3_degps,accel_1_g,accel_2_g,accel_3_g\n"
                    "0.01,0,0,0,0,0,1\n0.02,1e9,0,0,0,0,1\n")
    with pytest.raises(LogError, match=r"data row 2: gyro value .* beyond the core's range.*check the unit"):
        list(open_imu_log(path, _scenario()).chunks())


def test_a_parquet_logs_sample_count_leaves_out_its_start_row(tmp_path):
    """The row at time_s = 0 is the start (the encoder's first reading), not a
    sample: a Parquet log says its length before it is read, and that length
    is the number of steps the log gives."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    s = _scenario(5.0)
    names, data = _simulated_log(s)
    path = tmp_path / "log.parquet"
    pq.write_table(pa.table({n: data[:, i] for i, n in enumerate(names)}), path)
    log = open_imu_log(path, s)
    assert data[0, 0] == 0.0 and data.shape[0] == s.n_steps + 1  # the start row and one row a step
    assert log.samples == s.n_steps == sum(chunk.n for chunk in log.chunks())
