"""HIL runs as a user drives them (issue 8): `rins hil --attach` to a
firmware started by hand, Ctrl-C, and a long run's memory (its run folder:
test_hil_outputs.py)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from rins.analysis.hil_memory import growth_mb_per_h, hil_memory
from rins.build_lock import run_make
from rins.link.hil.bus import free_udp_port

REPO = Path(__file__).resolve().parents[2]
FW = REPO / "build" / "rins-fw"


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def rins(*args, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rins", *args], capture_output=True, text=True, cwd=REPO,
                          timeout=kwargs.pop("timeout", 300), **kwargs)


def test_attach_drives_a_firmware_started_by_hand(tmp_path):
    """docs/hil.md's recipe: write the configuration, start rins-fw by hand,
    then rins hil --attach; the firmware keeps running after the run."""
    scenario = REPO / "scenarios" / "paper" / "scheme3.toml"
    conf = tmp_path / "fw.conf"
    proc = rins("hil", str(scenario), "--duration", "2 min", "--write-config", str(conf))
    assert proc.returncode == 0, proc.stderr
    assert "link.reorder_depth = 128" in conf.read_text()
    fw_port, mavlink_port = free_udp_port(), free_udp_port()
    firmware = subprocess.Popen([str(FW), "--config", str(conf), "--can", f"udp:127.0.0.1:{fw_port}:{fw_port + 1}",
                                 "--mavlink", f"udp:127.0.0.1:{mavlink_port}"], stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)  # the hello is repeated anyway: the host may come later
        out = tmp_path / "hil"
        proc = rins("hil", str(scenario), "--duration", "2 min", "--attach", f"udp:127.0.0.1:{fw_port}",
                    "--mavlink", f"udpin:127.0.0.1:{mavlink_port}", "--out", str(out), "--no-progress")
        assert proc.returncode == 0, proc.stderr + proc.stdout
        assert firmware.poll() is None  # not ours to stop
    finally:
        firmware.send_signal(signal.SIGTERM)
        _, err = firmware.communicate(timeout=10)
    run = json.loads((out / "run.json").read_text())
    assert run["lost"] == 0 and run["samples"] == 12000 and run["complete"] is True
    assert run["firmware"]["steps"] == 12000 and run["firmware"]["imu_received"] == 12000
    assert "attached device on udp:127.0.0.1" in run["transport"]
    assert run["telemetry_messages"] > 0 and 0 < run["summary"]["dPn_max_m"] < 50
    assert "12000 steps" in err  # the firmware's own account at its stop
    # the configuration the attached device should run is kept with the outputs
    assert (out / "rins-fw.conf").read_text() == conf.read_text()


def test_attach_without_a_device_says_so(tmp_path):
    port = free_udp_port()
    proc = rins("hil", str(REPO / "scenarios" / "paper" / "scheme3.toml"), "--duration", "1 min", "--attach",
                f"udp:127.0.0.1:{port}", "--mavlink", "udpin:127.0.0.1:0", "--out", str(tmp_path), "--no-progress",
                "--hello-timeout", "2", timeout=120)
    assert proc.returncode == 3
    assert proc.stderr.count("\n") == 1 and "did not announce itself" in proc.stderr and "Traceback" not in proc.stderr
    proc = rins("hil", str(REPO / "scenarios" / "paper" / "scheme3.toml"), "--attach", "tcp:1")
    assert proc.returncode == 2 and "--attach" in proc.stderr


def test_ctrl_c_stops_the_firmware_and_keeps_what_the_run_has(tmp_path):
    out = tmp_path / "hil"
    proc = subprocess.Popen([sys.executable, "-m", "rins", "hil", str(REPO / "scenarios" / "paper" / "scheme3.toml"),
                             "--duration", "2 h", "--speed", "20", "--out", str(out), "--no-progress",
                             "--can-log", "gz", "--mavlink", "udpin:127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            # SIGINT back to its default, whatever this process inherited (a background
                            # job ignores it, and so would Python and the run: test_cli_contract's rule)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    telemetry = out / "navigation.csv.partial"  # the table being written
    while time.monotonic() < deadline and (not telemetry.exists() or telemetry.stat().st_size < 2000):
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    # the start line with the MAVLink addresses, then one line for the interruption
    lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith("rins hil: MAVLink:")]
    assert len(lines) == 1 and "interrupted at sample" in lines[0] and "stopped" in lines[0], stderr
    assert "marked incomplete" in lines[0]
    run = json.loads((out / "run.json").read_text())
    assert run["interrupted"] is True and run["complete"] is False
    sent = run["samples_sent"]
    assert 0 < sent < run["samples"]
    pid = run["firmware"]["pid"]
    assert not Path(f"/proc/{pid}").exists() or "rins-fw" not in Path(f"/proc/{pid}/cmdline").read_text()
    assert run["firmware"]["exit_code"] == 0  # stopped cleanly (SIGTERM: last status, flushed)
    # partial outputs, consistent with what was sent, whole rows, marked incomplete
    assert not list(out.glob("*.partial"))
    rows = (out / "navigation.csv").read_text().splitlines()
    assert rows[0].startswith("time_s,") and len(rows) > 10
    last_s = float(rows[-1].split(",")[0])
    assert last_s <= sent * 0.01 + 1e-9
    assert run["summary"]["duration_s"] == last_s and run["summary"]["outputs"] == len(rows) - 1
    assert f"the first {last_s:g} s kept in {out}" in lines[0]
    for table in ("navigation", "truth", "errors"):
        sidecar = json.loads((out / f"{table}.json").read_text())
        assert sidecar["complete"] is False and sidecar["rows"] == len(rows) - 1
        assert len((out / f"{table}.csv").read_text().splitlines()) == len(rows)
    assert len(list(can.LogReader(str(out / "can.log.gz")))) > 1000  # the candump log, compressed, readable
    assert (out / "rins-fw.conf").exists()
    assert "samples over" in stdout  # the summary printed


def test_a_six_hour_run_keeps_its_memory_flat(tmp_path):
    """`rins hil` for 6 h at --speed 0, measured from outside: the whole
    process tree's RSS (CLI, telemetry recorder, firmware) stays under
    300 MB, and its growth per simulated hour past the first hour is small
    enough that 24 h would stay under 300 MB too; outputs streamed to disk;
    the candump log off past an hour, as the summary says."""
    out = tmp_path / "out"
    v = hil_memory(6.0, out)
    assert v["exit_code"] == 0, v["stderr"][-3000:]
    growth, at_1h = growth_mb_per_h(v["samples"])
    print(f"6 h HIL: tree RSS peak {v['peak_mb']:.0f} MB (largest process {v['largest_process_peak_mb']:.0f} MB); "
          f"{at_1h:.0f} MB at 1 h, {growth:+.2f} MB/h after; {len(v['samples'])} samples")
    run = json.loads((out / "run.json").read_text())
    assert run["lost"] == 0 and run["firmware"]["steps"] == 6 * 360000 and run["complete"] is True
    assert run["can_log"] == "off" and not list(out.glob("can.log*"))  # auto: none past an hour
    assert "candump log: none" in v["stdout"]  # and the summary says so
    assert v["peak_mb"] < 300
    assert v["samples"][-1][0] > 5.5  # sampled to the end
    assert at_1h + growth * 23 < 300  # a 24 h run: bounded too
    assert run["telemetry_messages"] > 6 * 3600 * 40  # the telemetry came through (10 Hz x 4 messages and more)
    for table in ("navigation", "truth", "errors"):  # every GLOBAL_POSITION_INT written, streamed
        assert sum(1 for _ in open(out / f"{table}.csv")) == 6 * 3600 * 10 + 1
    assert run["summary"]["outputs"] == 6 * 3600 * 10 and run["summary"]["duration_s"] == 6 * 3600.0
