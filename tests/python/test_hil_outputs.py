"""The run folder `rins hil` writes (issue 10, docs/outputs.md): the same
tables as `rins sil` (navigation, truth, errors in ENU with the
vocabulary's names, at MAVLink's resolution) and run.json, checked against
the MAVLink stream as pymavlink reads it from the tlog (a real peer), against
the SIL run of the same scenario (bit-identical in the core, quantised by
MAVLink), and kept, marked incomplete, when a run stops early."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pandas as pd
import pytest
from pymavlink import mavutil

from rins.build_lock import run_make
from rins.io import vocabulary
from rins.link import dbc
from rins.link.hil import HilError, HilOptions, HilRun, TelemetryRecorder
from rins.sim import scenario as sc

REPO = Path(__file__).resolve().parents[2]
S3 = REPO / "scenarios" / "paper" / "scheme3.toml"
TABLES = ("navigation", "truth", "errors")


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def rins(*args, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rins", *args], capture_output=True, text=True, cwd=REPO,
                          timeout=timeout)


def tlog_messages(path: Path) -> dict[str, dict[int, object]]:
    """GLOBAL_POSITION_INT and ATTITUDE of a tlog by time_boot_ms, read by pymavlink's own tlog reader."""
    log = mavutil.mavlink_connection(str(path))
    out: dict[str, dict[int, object]] = {"GLOBAL_POSITION_INT": {}, "ATTITUDE": {}}
    while (m := log.recv_match(type=list(out))) is not None:
        out[m.get_type()][m.time_boot_ms] = m
    return out


def test_cli_writes_the_run_folder_candump_log_and_tlog(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(f'base = "{REPO / "scenarios" / "paper" / "orthogonal.toml"}"\nduration = "20 s"\n')
    out = tmp_path / "hil"
    proc = rins("hil", str(scenario), "--out", str(out), "--json", str(tmp_path / "copy.json"), "--no-progress",
                "--mavlink", "udpin:127.0.0.1:0", "--format", "both", timeout=120)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "lost 0" in proc.stdout
    run = json.loads((out / "run.json").read_text())
    assert (tmp_path / "copy.json").read_text() == (out / "run.json").read_text()  # --json: the same record
    assert run["kind"] == "hil" and run["complete"] is True and run["scenario"] == str(scenario)
    assert run["lost"] == 0 and run["samples"] == 2000 and run["firmware"]["faults_seen"] == "0x0000 (none)"
    assert run["summary"]["outputs"] == 200 and run["summary"]["duration_s"] == 20.0  # 10 Hz GLOBAL_POSITION_INT
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["can.log", "rins-fw.conf", "run.json", "telemetry.tlog"]
        + [f"{t}.{ext}" for t in TABLES for ext in ("csv", "json", "parquet")])
    for t in TABLES:
        csv, parquet = pd.read_csv(out / f"{t}.csv"), pd.read_parquet(out / f"{t}.parquet")
        columns = vocabulary.ERROR_COLUMNS if t == "errors" else vocabulary.NAVIGATION_COLUMNS
        assert list(csv.columns) == list(parquet.columns) == [c.name for c in columns]
        assert len(csv) == len(parquet) == 200 and np.allclose(csv.to_numpy(), parquet.to_numpy(), atol=1e-12)
        sidecar = json.loads((out / f"{t}.json").read_text())
        assert sidecar["complete"] is True and sidecar["rows"] == 200 and "ENU" in sidecar["frame"]
    frames = list(can.LogReader(str(out / "can.log")))
    sent = [f for f in frames if not f.is_rx]
    received = [f for f in frames if f.is_rx]
    assert len(sent) == run["host"]["frames_sent"]
    assert len(received) == run["host"]["frames_received"]
    imu = [f for f in sent if f.arbitration_id == 0x100]
    assert len(imu) == 2000 and all(f.is_fd and len(f.data) == 32 for f in imu)
    assert dbc.codec().decode(0x100, imu[0].data)["seq"] == 1
    # rins plot reads the new layout
    proc = rins("plot", str(out), timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert (out / "errors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_navigation_table_is_the_tlog_in_enu(tmp_path):
    """A ship under way on course 060, heaving (the vertical channel free, so
    the firmware reports the heave): the navigation table's row at
    each GLOBAL_POSITION_INT of the tlog (read by pymavlink) has
    (ve, vn, vu) = (vy, vx, -vz) / 100 -- east is not north, up is not down
    --, lat, lon in 1e-7 deg, the height in mm, the ATTITUDE's angles; the
    truth at the same instants, and the errors navigation - truth."""
    scenario = tmp_path / "ship.toml"
    scenario.write_text(f'base = "{REPO / "scenarios" / "examples" / "ship-reversing.toml"}"\nduration = "1 min"\n'
                        '[trajectory]\ncourse = "60 deg"\n[navigation]\nvertical = "free"\n')
    out = tmp_path / "hil"
    proc = rins("hil", str(scenario), "--out", str(out), "--no-progress", "--mavlink", "udpin:127.0.0.1:0",
                "--can-log", "off", timeout=120)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    nav, truth, errors = (pd.read_csv(out / f"{t}.csv") for t in TABLES)
    mav = tlog_messages(out / "telemetry.tlog")
    pos, att = mav["GLOBAL_POSITION_INT"], mav["ATTITUDE"]
    assert len(pos) == len(nav) == 6000 // 10
    assert list(nav["time_s"]) == [ms / 1000.0 for ms in sorted(pos)]
    p = [pos[ms] for ms in sorted(pos)]
    a = [att[ms] for ms in sorted(pos)]
    vx, vy, vz = (np.array([getattr(m, f) for m in p]) / 100.0 for f in ("vx", "vy", "vz"))
    assert np.abs(vy).mean() > 4.0 and np.abs(vx).mean() < 3.5 and np.abs(vz).max() > 0.5  # a test that can fail
    assert nav["ve_mps"].to_numpy() == pytest.approx(vy, abs=1e-9)
    assert nav["vn_mps"].to_numpy() == pytest.approx(vx, abs=1e-9)
    assert nav["vu_mps"].to_numpy() == pytest.approx(-vz, abs=1e-9)
    assert nav["lat_deg"].to_numpy() == pytest.approx(np.array([m.lat for m in p]) / 1e7, abs=1e-12)
    assert nav["lon_deg"].to_numpy() == pytest.approx(np.array([m.lon for m in p]) / 1e7, abs=1e-12)
    assert nav["height_m"].to_numpy() == pytest.approx(np.array([m.alt for m in p]) / 1e3, abs=1e-12)
    for name in ("roll", "pitch", "yaw"):  # to the table's 1e-5 deg
        assert nav[f"{name}_deg"].to_numpy() == pytest.approx(np.degrees([getattr(m, name) for m in a]), abs=5.1e-6)
    # the truth: the ship's own velocity at those instants (12 kn on 060 with heave), and the errors between
    assert truth["ve_mps"].mean() == pytest.approx(12 * 1852 / 3600 * math.sin(math.radians(60)), abs=0.05)
    assert truth["vn_mps"].mean() == pytest.approx(12 * 1852 / 3600 * math.cos(math.radians(60)), abs=0.05)
    for k in ("e", "n", "u"):
        assert errors[f"dV{k}_mps"].to_numpy() == pytest.approx((nav[f"v{k}_mps"] - truth[f"v{k}_mps"]).to_numpy(),
                                                                 abs=0.0101)  # three values rounded to 0.01


def test_sil_and_hil_folders_have_the_same_columns_and_errors_within_mavlinks_quantisation(tmp_path):
    """The same scenario through `rins sil` and `rins hil`: the same files
    and column names; at each SIL output instant the HIL errors are the
    SIL errors to within what MAVLink's integers and floats and the two
    tables' rounding allow (the core is bit-identical, test_hil.py), and
    the errors are far larger than that (so the agreement says something)."""
    sil, hil = tmp_path / "sil", tmp_path / "hil"
    for command, folder in (("sil", sil), ("hil", hil)):
        extra = ("--mavlink", "udpin:127.0.0.1:0", "--can-log", "off") if command == "hil" else ()
        proc = rins(command, str(S3), "--duration", "10 min", "--out", str(folder), "--no-progress", *extra)
        assert proc.returncode == 0, proc.stderr + proc.stdout
    for t in TABLES:
        assert (sil / f"{t}.csv").read_text().splitlines()[0] == (hil / f"{t}.csv").read_text().splitlines()[0]
        assert [c["name"] for c in json.loads((sil / f"{t}.json").read_text())["columns"]] == \
            [c["name"] for c in json.loads((hil / f"{t}.json").read_text())["columns"]]
    assert set(json.loads((sil / "run.json").read_text())["summary"]) == \
        set(json.loads((hil / "run.json").read_text())["summary"])
    e_sil = pd.read_csv(sil / "errors.csv").set_index("time_s")
    e_hil = pd.read_csv(hil / "errors.csv").set_index("time_s")
    assert len(e_sil) == 600 and len(e_hil) == 6000  # 1 Hz and 10 Hz: the SIL instants are HIL instants
    e_hil = e_hil.loc[e_sil.index]
    # Each bound: half MAVLink's step + half the HIL table's + half the SIL table's.
    deg_m = 6.39e6 * math.pi / 180  # a degree of latitude at 30 deg (R_N), m
    ulp_pi_arcmin = float(np.spacing(np.float32(math.pi))) * 180 / math.pi * 60  # ATTITUDE float32 near pi
    bound = {
        "dPn_m": 0.5e-7 * deg_m + 0.005 + 0.00005, "dPe_m": 0.5e-7 * deg_m + 0.005 + 0.00005,
        "dPu_m": 0.0005 + 0.0005 + 0.00005,
        **{f"dV{k}_mps": 0.005 + 0.005 + 0.5e-6 for k in "enu"},
        # phi from three float32 angles (roll and pitch small: their share is below 1e-5 arcmin)
        **{c: 0.5 * ulp_pi_arcmin + 1e-5 + 0.0005 + 0.00005
           for c in ("phi_e_arcmin", "phi_n_arcmin", "phi_u_arcmin", "heading_error_arcmin")},
    }
    for column, b in bound.items():
        difference = np.abs(e_hil[column].to_numpy() - e_sil[column].to_numpy())
        assert difference.max() <= b, (column, difference.max(), b)
    assert e_sil["dPn_m"].abs().max() > 100 * bound["dPn_m"]  # metres of error against a centimetre
    assert e_sil["heading_error_arcmin"].abs().max() > 10 * bound["heading_error_arcmin"]
    assert e_sil["dVn_mps"].abs().max() > 5 * bound["dVn_mps"]


def test_a_run_that_fails_keeps_what_it_wrote_marked_incomplete(tmp_path):
    """The firmware killed mid-run: the run fails (HilError, saying where its
    outputs are), the tables so far are kept and marked incomplete, and
    run.json says why, with the counters up to then."""
    s = sc.load(S3)
    out = tmp_path / "hil"
    hil = HilRun(s, HilOptions(can_log=False, out=out, mavlink="udpin:127.0.0.1:0", ack_timeout_s=5.0))
    sent = []

    def progress(n: int) -> None:
        sent.append(n)
        if sum(sent) == 30_000:  # 5 simulated minutes
            os.kill(hil.device.pid(), signal.SIGKILL)

    with pytest.raises(HilError, match="exited during the run") as failure:
        hil.run(progress=progress)
    assert any(f"kept in {out}, marked incomplete" in note for note in failure.value.__notes__)
    run = json.loads((out / "run.json").read_text())
    assert run["complete"] is False and "exited during the run" in run["error"]
    assert run["firmware"]["exit_code"] == -signal.SIGKILL
    assert not list(out.glob("*.partial"))
    nav = pd.read_csv(out / "navigation.csv")
    assert 0 < nav["time_s"].iloc[-1] <= 300.0 + 1.28 + 1e-9  # at most what was sent (a window ahead)
    assert run["summary"]["duration_s"] == nav["time_s"].iloc[-1] and run["summary"]["outputs"] == len(nav)
    for t in TABLES:
        sidecar = json.loads((out / f"{t}.json").read_text())
        assert sidecar["complete"] is False and sidecar["rows"] == len(nav)


def test_positions_without_their_attitude_are_counted_and_do_not_wait_without_bound(tmp_path):
    """A stream with no ATTITUDE (a device that does not send it): a
    position may not wait for its attitude without bound (memory on a long
    run); each is counted, none written (a row needs its attitude)."""
    from pymavlink.dialects.v20 import common as mavlink2

    recorder = TelemetryRecorder(sc.load(S3), tmp_path)
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    n = 20000
    for k in range(n):
        msg = mavlink2.MAVLink_global_position_int_message(100 * (k + 1), 0, 0, 0, 0, 0, 0, 0, 0)
        recorder.feed([(0.0, msg.pack(mav), ("127.0.0.1", 0))])
        assert len(recorder._pending_positions) < 4096
    assert recorder.positions_without_attitude > n - 4096  # given up on as they came
    recorder.close()
    assert recorder.positions_without_attitude == n and recorder.rows == 0
    run = recorder.finish({"telemetry_positions_without_attitude": recorder.positions_without_attitude})
    assert run["summary"] is None and len(pd.read_csv(tmp_path / "navigation.csv")) == 0


_INTERRUPTED_SEND = r'''
import os, signal, sys, threading, time
from pathlib import Path
from pymavlink.dialects.v20 import common as mavlink2
from rins.link.hil.outputs import RecorderProcess
from rins.sim import scenario as sc

signal.signal(signal.SIGINT, signal.default_int_handler)  # as Python sets it, even in a background job
recorder = RecorderProcess(sc.load(Path(sys.argv[1])), Path(sys.argv[2]))
mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
beat = mavlink2.MAVLink_heartbeat_message(11, 0, 0, 0, 3, 3)
batch = [(0.0, b"".join(beat.pack(mav) for _ in range(50)), ()) for _ in range(1000)]  # ~1 MB, the pipe 64 KiB
os.kill(recorder.process.pid, signal.SIGSTOP)  # the recorder busy: the write blocks on a full pipe


def interrupt_then_resume():
    time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C in the middle of the write
    time.sleep(0.5)
    os.kill(recorder.process.pid, signal.SIGCONT)


threading.Thread(target=interrupt_then_resume).start()
try:
    recorder.feed(batch)
    time.sleep(10)  # the run goes on: the Ctrl-C lands in the batch's write or here
    print("not interrupted")
except KeyboardInterrupt:
    pass
recorder.close()
run = recorder.finish({"interrupted": True}, complete=False)
print("messages", recorder.messages, "complete", run["complete"])
'''


def test_a_ctrl_c_while_a_batch_goes_to_the_recorder_process_leaves_it_whole(tmp_path):
    """The Ctrl-C test's rare hang, made certain: the recorder process
    stopped, so the write of a batch blocks on the full pipe; SIGINT, then
    the recorder resumed.  The batch arrives whole (the pipe's own writer
    thread, which no Ctrl-C interrupts), so the recorder answers close and
    finish: every message counted, the run marked incomplete (half a pickle
    would leave both waiting for ever: the timeout)."""
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED_SEND, str(S3), str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["messages", str(1000 * 50), "complete", "False"]


@pytest.mark.parametrize("name", ["can.log.gz", "can.log"])
def test_a_ctrl_c_while_the_candump_log_is_written_is_raised_after_the_batch(tmp_path, name):
    """The Ctrl-C comes in the middle of a batch (sent by the log's own
    write, at the 40th message of 100): it is raised once the batch is
    written, and the log reads back whole (a gzip log cut inside GzipFile's
    write fails its CRC check)."""
    from rins.link.hil.canlog import CanLog

    log = CanLog(tmp_path / name, flush_every=100)
    real, written = log._logger, []

    def write(msg):
        real(msg)
        written.append(msg)
        if len(written) == 40:
            os.kill(os.getpid(), signal.SIGINT)

    log._logger = write
    with pytest.raises(KeyboardInterrupt):
        for k in range(150):
            log(can.Message(arbitration_id=0x100 + k % 7, data=bytes([k % 256] * 8), timestamp=1.0 + k * 0.01,
                            channel="rins"))
    assert len(written) == 100  # the whole batch, then the interrupt (the 101st message was never given)
    log._logger = real
    log.stop()
    log.stop()  # once
    back = list(can.LogReader(str(tmp_path / name)))
    assert [m.data[0] for m in back] == list(range(100))


def test_a_candump_write_that_fails_keeps_its_frames_and_the_log_is_still_closed(tmp_path):
    from rins.link.hil.canlog import CanLog

    log = CanLog(tmp_path / "can.log.gz", flush_every=10)
    real, calls = log._logger, []

    def failing_once(msg):
        calls.append(msg)
        if len(calls) == 4:
            raise OSError(28, "No space left on device")
        real(msg)

    log._logger = failing_once
    with pytest.raises(OSError):
        for k in range(10):
            log(can.Message(arbitration_id=0x200, data=bytes([k]), timestamp=float(k)))
    log._logger = real
    log(can.Message(arbitration_id=0x200, data=bytes([10]), timestamp=10.0))
    log.stop()
    # the frame whose write failed and those after it were kept and written, in order
    assert [m.data[0] for m in can.LogReader(str(tmp_path / "can.log.gz"))] == list(range(11))
