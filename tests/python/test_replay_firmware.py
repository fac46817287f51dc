"""`rins replay LOG --firmware`: a recorded log through build/rins-fw over
the HIL link.  The firmware and the SIL library are the same core, so a
log through the firmware navigates as through the SIL core up to what
MAVLink carries; the firmware fed a rins hil run's own candump log gives
that run's telemetry row for row (the simulator and the log are two
sources of the same samples); nothing is lost; a bad row is one line with
the rows so far kept; Ctrl-C keeps a partial run marked incomplete."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rins.build_lock import run_make
from rins.io.navigation import NavStates, navigation_table
from rins.sim import scenario as sc
from rins.sim.simulation import Simulation
from rins.sim.turntable import encoder_counts

REPO = Path(__file__).resolve().parents[2]
S3 = REPO / "scenarios" / "paper" / "scheme3.toml"
RINS = [sys.executable, "-m", "rins"]
TRUTH = ("lat_deg", "lon_deg", "height_m", "ve_mps", "vn_mps", "vu_mps", "roll_deg", "pitch_deg", "yaw_deg")
# What MAVLink carries (common.xml): GLOBAL_POSITION_INT lat/lon in 1e-7 deg, alt in mm, velocities in cm/s;
# ATTITUDE float32 radians (2^-24 relative: 1.1e-5 deg at pi), written in the tables to 1e-5 deg.
MAVLINK_STEP = {"lat_deg": 1e-7, "lon_deg": 1e-7, "height_m": 1e-3, "ve_mps": 0.01, "vn_mps": 0.01, "vu_mps": 0.01,
                "roll_deg": 2e-5, "pitch_deg": 2e-5, "yaw_deg": 2e-5}


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def rins(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(RINS + list(args), capture_output=True, text=True, cwd=REPO, timeout=timeout)


def _positions_scenario(tmp_path: Path) -> Path:
    """Scheme 3 stopping at four positions, 10 s each: the firmware commands the table every few seconds."""
    path = tmp_path / "positions.toml"
    path.write_text(f'base = "{S3}"\nname = "positions"\nduration = "1 min"\n[turntable]\nscheme = "positions"\n'
                    'rate = "10 deg/s"\nacceleration = "20 deg/s^2"\npositions = ["0 deg", "90 deg", "180 deg", '
                    '"270 deg"]\ndwell = "10 s"\n')
    return path


def _table_log(s: sc.Scenario, path: Path, truth: bool = True, comment: str = "") -> Path:
    """The simulator's samples as a table: counts, the encoder in counts, the truth; a first row at t = 0."""
    sim = Simulation(s, output_every=1)
    blocks = []
    for ch in sim:
        t = (ch.first_step + np.arange(ch.n)) * s.step_s
        columns = [t, ch.gyro_counts, ch.accel_counts, encoder_counts(ch.encoder_rad)]
        if truth:
            nav = navigation_table(t, NavStates.from_truth(ch.truth))
            columns += [nav[k] for k in TRUTH]
        blocks.append(np.column_stack(columns))
    data = np.vstack(blocks)
    start = data[0].copy()
    start[0], start[1:7], start[7] = 0.0, 0.0, encoder_counts(np.array([sim.initial_encoder_rad]))[0]
    data = np.vstack([start, data])
    names = ["time_s", *(f"gyro_{i}_count" for i in (1, 2, 3)), *(f"accel_{i}_count" for i in (1, 2, 3)),
             "encoder_count", *(TRUTH if truth else ())]
    frame = pd.DataFrame(data, columns=names)
    if comment:
        frame["comment"] = comment
    for name in names[1:8]:
        frame[name] = frame[name].astype(np.int64)
    frame.to_csv(path, index=False, float_format="%.17g")
    return path


def _at_ms(table: pd.DataFrame) -> pd.DataFrame:
    """time_s to the millisecond (MAVLink's time_boot_ms), to join tables written to other decimals."""
    return table.assign(time_s=table["time_s"].round(3))


def _assert_within_mavlink(fw: pd.DataFrame, sil: pd.DataFrame) -> None:
    """The firmware's rows against the SIL core's at the same instants, to what MAVLink carries."""
    both = _at_ms(sil).merge(_at_ms(fw), on="time_s", suffixes=("_sil", "_fw"))
    assert len(both) == len(sil) > 0
    for column, step in MAVLINK_STEP.items():
        difference = (both[f"{column}_fw"] - both[f"{column}_sil"]).abs().max()
        assert difference <= step, (column, difference)


def test_a_hil_runs_can_log_through_the_firmware_is_that_run_again_and_the_sil_cores(tmp_path):
    scenario = _positions_scenario(tmp_path)
    hil = rins("hil", str(scenario), "--out", str(tmp_path / "hil"), "--no-progress", "--mavlink", "udpin:127.0.0.1:0")
    assert hil.returncode == 0, hil.stderr
    log = str(tmp_path / "hil" / "can.log")
    fw = rins("replay", log, "--scenario", str(scenario), "--truth", "scenario", "--firmware", "--out",
              str(tmp_path / "fw"), "--no-progress")
    assert fw.returncode == 0, fw.stderr
    assert fw.stderr == "" and "6000 samples through rins-fw on udp, lost 0" in fw.stdout
    sil = rins("replay", log, "--scenario", str(scenario), "--truth", "scenario", "--out", str(tmp_path / "sil"),
               "--no-progress")
    assert sil.returncode == 0, sil.stderr
    # the same firmware fed the same samples, from the simulator then from the log: the same telemetry
    for table in ("navigation", "truth", "errors"):
        original = pd.read_csv(tmp_path / "hil" / f"{table}.csv")
        again = pd.read_csv(tmp_path / "fw" / f"{table}.csv")
        assert len(original) == 600 and original.equals(again), table
    # and the SIL core's navigation of the log, to MAVLink's resolution
    _assert_within_mavlink(pd.read_csv(tmp_path / "fw" / "navigation.csv"),
                           pd.read_csv(tmp_path / "sil" / "navigation.csv"))
    run = json.loads((tmp_path / "fw" / "run.json").read_text())
    original = json.loads((tmp_path / "hil" / "run.json").read_text())
    assert run["kind"] == "replay" and run["name"] == "can" and run["complete"] is True
    assert run["lost"] == 0 and run["firmware"]["imu_received"] == 6000 and run["firmware"]["imu_missing"] == 0
    assert run["counts"]["imu_missing_filled"] == 0 and run["counts"]["samples_rounded"] == 0
    # the table the log recorded moved as the firmware commanded; replayed, the commands are counted, not applied
    assert run["turntable"] == "recorded" and run["commands"] == []
    assert run["host"]["tt_commands"] == original["host"]["tt_commands"] == len(original["commands"]) >= 4
    assert run["summary"] == original["summary"]


def test_a_table_with_truth_through_the_firmware_navigates_as_the_sil_core_against_the_tables_truth(tmp_path):
    s = replace(sc.load(S3), duration_s=60.0)
    log = _table_log(s, tmp_path / "log.csv")
    fw = rins("replay", str(log), "--scenario", str(S3), "--firmware", "--out", str(tmp_path / "fw"), "--no-progress",
              "--format", "both")
    assert fw.returncode == 0, fw.stderr
    sil = rins("replay", str(log), "--scenario", str(S3), "--out", str(tmp_path / "sil"), "--no-progress")
    assert sil.returncode == 0, sil.stderr
    navigation = pd.read_parquet(tmp_path / "fw" / "navigation.parquet")
    _assert_within_mavlink(navigation, pd.read_csv(tmp_path / "sil" / "navigation.csv"))
    # the truth rows are the log's own truth columns at the telemetry's instants
    truth = pd.read_csv(tmp_path / "fw" / "truth.csv")
    logged = pd.read_csv(log)
    both = _at_ms(truth).merge(_at_ms(logged), on="time_s", suffixes=("", "_log"))
    assert len(both) == len(truth) == len(navigation) == 600
    for column in TRUTH:
        assert (both[column] - both[f"{column}_log"]).abs().max() <= MAVLINK_STEP[column] / 2 + 1e-12, column
    run = json.loads((tmp_path / "fw" / "run.json").read_text())
    assert run["truth"] == "log" and run["lost"] == 0 and run["firmware"]["imu_received"] == 6000
    assert run["counts"]["samples_rounded"] == 0 and run["turntable"] == "recorded"


def test_a_bad_row_further_down_is_one_line_and_keeps_the_rows_before_it_marked_incomplete(tmp_path):
    """A 4 MB block of the CSV reader holds about 40 s of these rows: the bad
    one at 50 s comes when the run is under way."""
    s = replace(sc.load(S3), duration_s=60.0)
    log = _table_log(s, tmp_path / "log.csv", truth=False, comment="x" * 1000)
    lines = log.read_text().splitlines(keepends=True)
    fields = lines[5001].split(",")
    fields[2] = "zero"
    lines[5001] = ",".join(fields)
    log.write_text("".join(lines))
    out = tmp_path / "fw"
    proc = rins("replay", str(log), "--scenario", str(S3), "--firmware", "--out", str(out), "--no-progress")
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
    assert proc.stderr.startswith("rins replay: ") and "not a readable table" in proc.stderr
    assert f"kept in {out}, marked incomplete" in proc.stderr
    run = json.loads((out / "run.json").read_text())
    assert run["complete"] is False and "not a readable table" in run["error"] and run["lost"] == 0
    assert run["firmware"]["exit_code"] == 0  # stopped cleanly
    navigation = pd.read_csv(out / "navigation.csv")
    assert 0 < navigation["time_s"].iloc[-1] < 50.0 and not (out / "errors.csv").exists()  # no truth: navigation only
    assert not list(out.glob("*.partial"))


def test_a_can_log_cut_in_the_middle_of_a_frame_counts_the_frame_and_replays_the_rest(tmp_path):
    scenario = _positions_scenario(tmp_path)
    hil = rins("hil", str(scenario), "--duration", "10 s", "--out", str(tmp_path / "hil"), "--no-progress",
               "--mavlink", "udpin:127.0.0.1:0")
    assert hil.returncode == 0, hil.stderr
    text = (tmp_path / "hil" / "can.log").read_text()
    last_imu = text.rindex(" rins 100#")
    cut = tmp_path / "cut.log"
    cut.write_text(text[:last_imu + len(" rins 100##1") + 16])  # the last IMU_SAMPLE: 8 of its 32 bytes
    proc = rins("replay", str(cut), "--scenario", str(scenario), "--duration", "10 s", "--truth", "scenario",
                "--firmware", "--out", str(tmp_path / "fw"), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    run = json.loads((tmp_path / "fw" / "run.json").read_text())
    assert run["counts"]["malformed"] == 1 and run["samples"] == 999 and run["lost"] == 0


def test_ctrl_c_keeps_the_replay_so_far_marked_incomplete(tmp_path):
    s = replace(sc.load(S3), duration_s=120.0)
    log = _table_log(s, tmp_path / "log.csv", truth=False)
    out = tmp_path / "fw"
    proc = subprocess.Popen(RINS + ["replay", str(log), "--scenario", str(S3), "--firmware", "--speed", "10", "--out",
                                    str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            # SIGINT back to its default, whatever this process inherited (test_cli_contract's rule)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    partial = out / "navigation.csv.partial"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not partial.exists() or partial.stat().st_size < 2000):
        time.sleep(0.2)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and stdout == ""
    line = re.fullmatch(r"rins replay: interrupted \((\d+) outputs kept in (\S+), marked incomplete\)\n", stderr)
    assert line and line.group(2) == str(out), stderr
    run = json.loads((out / "run.json").read_text())
    assert run["complete"] is False and run["interrupted"] is True and run["firmware"]["exit_code"] == 0
    assert 0 < run["samples_sent"] < 12000 and run["samples"] is None  # a CSV does not say its length
    navigation = pd.read_csv(out / "navigation.csv")
    assert run["summary"] is None and len(navigation) == int(line.group(1))  # no truth: the navigation kept
    assert 0 < navigation["time_s"].iloc[-1] <= run["samples_sent"] * 0.01 + 1e-9
    assert json.loads((out / "navigation.json").read_text())["complete"] is False
    assert not list(out.glob("*.partial"))
