"""The firmware on the emulated Cortex-M7 board (issue 13): QEMU mps2-an500
running build/mcu/rins-fw-m7.elf, SLCAN on UART0, MAVLink on UART1.

Truths checked: the SIL library's solution, bit for bit (the same core,
compiled for x86-64 by gcc -O2 and for the M7 by arm-none-eabi-gcc -Os); the
Linux target's detection of the same injected faults (the second
implementation of the platform around the same app); the configuration the
host wrote (read back over MAVLink as a ground station reads it); the ARM
architecture's fault status bits (the panic report)."""

from __future__ import annotations

import socket
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fw_parameters import PARAMETER_COUNT, PARAMETERS
from mavproxy_support import Console
from pymavlink import mavutil
from sil_support import paper

from rins import core
from rins.build_lock import run_make
from rins.link.hil import HilOptions, parse_injection, run_hil
from rins.link.hil.config import firmware_config_text
from rins.link.targets import mcu
from rins.sil import nav_config
from rins.sim.simulation import Simulation

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.mcu


@pytest.fixture(scope="module", autouse=True)
def image_built():
    run_make(REPO, "build/mcu/rins-fw-m7.elf", "build/rins-fw", check=True, capture_output=True)
    missing = mcu.qemu_available()
    assert missing is None, missing


def assert_stream_equals_sil(stream, sil: dict[int, np.void]) -> int:
    """Every ATTITUDE, ATTITUDE_QUATERNION, GLOBAL_POSITION_INT and
    LOCAL_POSITION_NED field equals the SIL run's (its telemetry by time_boot_ms), to the bit;
    returns how many messages."""
    f32 = np.float32
    n = 0
    for m in stream.of_type("ATTITUDE"):
        t = sil[m.time_boot_ms]
        assert (f32(m.roll), f32(m.pitch), f32(m.yaw), f32(m.yawspeed)) == (
            t["roll_rad"], t["pitch_rad"], t["yaw_rad"], t["yaw_rate_rad_s"]), m.time_boot_ms
        n += 1
    for m in stream.of_type("ATTITUDE_QUATERNION"):
        assert [f32(m.q1), f32(m.q2), f32(m.q3), f32(m.q4)] == list(sil[m.time_boot_ms]["q_frd_ned"]), m.time_boot_ms
        n += 1
    for m in stream.of_type("GLOBAL_POSITION_INT"):
        t = sil[m.time_boot_ms]
        assert (m.lat, m.lon, m.alt, m.relative_alt, m.vx, m.vy, m.vz, m.hdg) == (
            t["lat_e7"], t["lon_e7"], t["alt_mm"], t["relative_alt_mm"], t["vx_cm_s"], t["vy_cm_s"], t["vz_cm_s"],
            t["heading_cdeg"]), m.time_boot_ms
        n += 1
    for m in stream.of_type("LOCAL_POSITION_NED"):
        t = sil[m.time_boot_ms]
        assert (f32(m.x), f32(m.y), f32(m.vx), f32(m.vy)) == (t["x_m"], t["y_m"], t["vx_m_s"], t["vy_m_s"])
        n += 1
    return n


# The HIL runs here leave QEMU's instruction counting off (a quarter faster:
# the emulated UART is the limit, docs/mcu.md); make bench counts.
@pytest.mark.slow
def test_ten_minutes_on_the_mcu_lose_nothing_and_equal_sil_to_the_bit(ten_minute_sil):
    s = ten_minute_sil.scenario
    r = run_hil(s, HilOptions(can_log=False, target="mcu", mcu_icount=False, keep_telemetry=True))
    fw, board = r.firmware, r.firmware["board"]
    assert r.lost == 0 and r.transport.startswith("slcan")
    assert fw["imu_received"] == s.n_steps and fw["steps"] == s.n_steps
    assert fw["imu_missing"] == 0 and fw["imu_duplicate"] == 0 and fw["imu_out_of_order"] == 0
    assert fw["exit_code"] == 0 and r.host["last_ack"] == s.n_steps
    # the serial line lost nothing and never came near the receive buffer's end
    uart = board["uart"]
    assert uart["can_rx_dropped"] == 0 and uart["can_rx_hw_overruns"] == 0
    assert uart["can_rx_high_water"] < uart["can_rx_capacity"]
    # encoder and IMU per sample, HOST_CONTROL start and end, and one HOST_CONTROL for each acknowledgement the
    # host asked for again (after ack_retry_s without progress, as the protocol allows: a loaded machine)
    assert board["slcan"]["frames_in"] == 2 * s.n_steps + 2 + r.host["ack_requests"]
    assert r.telemetry_lost == 0 and board["uart"]["mavlink_chunks_dropped"] == 0
    assert len(r.stream.of_type("ATTITUDE")) == len(r.stream.of_type("GLOBAL_POSITION_INT")) == 6000
    assert assert_stream_equals_sil(r.stream, ten_minute_sil.by_time) == 4 * 6000
    assert "run ended: 60000 samples, 0 missing" in r.statustext


# late-imu sleeps 2 s, not the Linux test's 0.8 s: the board drains up to a
# window of samples (up to a second on a loaded machine, docs/mcu.md) after
# the host stops sending, and the firmware times out on the gap it sees.
@pytest.mark.parametrize("fault", ["drop-imu:3@500", "duplicate-imu@800", "reorder-imu@1100", "late-imu:2.0@600",
                                   "stale-encoder:5@700", "jump-encoder@900", "unknown-frame@400",
                                   "malformed-frame@400"])
def test_injected_faults_are_detected_on_the_mcu_as_on_linux(fault):
    s = paper(15.0)
    counters = ("imu_missing", "imu_duplicate", "imu_out_of_order", "imu_timeouts", "encoder_stale", "encoder_jump",
                "unknown_frames", "malformed_frames", "steps", "imu_received", "faults_seen", "exit_code")
    # The IMU timeout is wall-clock time: only the late-imu case needs a short
    # one; elsewhere a long one, so that a stall of a loaded machine is no fault.
    late = fault.startswith("late-imu")
    runs = {target: run_hil(s, HilOptions(can_log=False, target=target, mcu_icount=False,
                                          imu_timeout_s=0.3 if late else 5.0, keep_telemetry=True,
                                          injections=[parse_injection(fault)]))
            for target in ("linux", "mcu")}
    linux, board = runs["linux"], runs["mcu"]
    if late:  # how many timeouts one late sample makes depends on wall-clock timing: at least one on each
        counters = tuple(k for k in counters if k != "imu_timeouts")
        assert board.firmware["imu_timeouts"] >= 1 and linux.firmware["imu_timeouts"] >= 1
    assert {k: board.firmware[k] for k in counters} == {k: linux.firmware[k] for k in counters}
    if fault.startswith("reorder-imu"):  # absorbed by the reorder buffer: counted, no fault (docs/can.md)
        assert board.firmware["imu_reordered"] == linux.firmware["imu_reordered"] >= 1
    else:
        assert board.firmware["faults_seen"] != 0
    # the same announcements, apart from each target's own start and stop lines (the Linux
    # process says why it stopped: "stopped: ..."; the board does not stop)
    def app_texts(texts):
        return [t for t in texts if not t.startswith(("rins-fw", "stopped: "))]

    assert app_texts(board.statustext) == app_texts(linux.statustext)
    assert board.navigation == linux.navigation  # the same solution, so the same errors against the truth
    # a sensor present but not healthy (the geofence bit is healthy without being present: none, none breached)
    health = [(m.onboard_control_sensors_present & ~m.onboard_control_sensors_health) != 0
              for m in board.stream.of_type("SYS_STATUS")]
    assert any(health) != fault.startswith("reorder-imu")  # a fault shows in SYS_STATUS; an absorbed reordering not


def test_core_on_the_m7_equals_the_sil_library_bit_for_bit():
    """Every double of the solution after 20000 steps of scheme 3 with every
    sensor error on: libm (the core's own), sqrt (VSQRT on the M7, SQRTSD on
    x86-64), strtod (the configuration text on the board, Python floats for
    the SIL) and the compilers' code must all agree."""
    from rins.bench import paper_scenario

    s = paper_scenario(200.0)
    sim = Simulation(s, chunk_steps=20_000)
    c = next(iter(sim))
    config = firmware_config_text(s, sim.initial_encoder_rad, 0.3)
    on_board = mcu.core_on_board(config, c.gyro_counts, c.accel_counts, c.encoder_rad, output_every=100)
    nav = core.Navigator(nav_config(s, sim.initial_encoder_rad))
    last = nav.run(c.gyro_counts, c.accel_counts, c.encoder_rad, 100).solutions[-1]
    names = list(last.dtype.names)
    sil = np.concatenate([np.atleast_1d(last[k]).astype(np.float64) for k in names[:names.index("health")]])
    assert on_board.steps == 20_000
    assert sil.shape == on_board.solution.shape == (mcu.SOLUTION_DOUBLES,)
    assert sil.view(np.uint64).tolist() == on_board.solution.view(np.uint64).tolist()


def _boot(config_text: str):
    """A board with nothing but raw sockets on its UARTs (the caller connects MAVLink)."""
    board = mcu.QemuBoard(config_text=config_text, icount=False)
    board.start()
    can_line = socket.create_connection(("127.0.0.1", board.next_port()))
    return board, can_line


def test_a_ground_station_reads_and_sets_the_parameters_over_the_tcp_serial_socket():
    """pymavlink's mavutil on tcp:127.0.0.1:PORT, as MAVProxy --master=tcp:... connects
    (MAVProxy itself: the next test)."""
    s = replace(paper(60.0), turntable=replace(paper(60.0).turntable, rate_rad_s=np.radians(4.5)))
    board, can_line = _boot(firmware_config_text(s, 0.0, 0.3))
    try:
        gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{board.next_port()}", source_system=255)
        assert board.wait_for_console("ready:", 10) is not None
        heartbeat = gcs.wait_heartbeat(timeout=10)
        assert heartbeat is not None and heartbeat.get_srcComponent() == 1  # MAV_COMP_ID_AUTOPILOT1
        assert heartbeat.type == mavutil.mavlink.MAV_TYPE_SURFACE_BOAT
        assert heartbeat.autopilot == mavutil.mavlink.MAV_AUTOPILOT_GENERIC
        system, component = heartbeat.get_srcSystem(), heartbeat.get_srcComponent()
        gcs.mav.param_request_list_send(system, component)
        values = {}
        deadline = time.monotonic() + 10
        while len(values) < PARAMETER_COUNT and time.monotonic() < deadline:
            m = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
            if m is not None:
                values[m.param_id] = m.param_value
        assert values["ROT_RATE_DPS"] == pytest.approx(4.5, abs=1e-5)  # what the host configured
        assert values["ROT_SCHEME"] == 1.0  # continuous: RINS_ROTATION_CONTINUOUS (rins_rotation.h)
        assert values["TEL_ATT_HZ"] == 10.0 and set(values) == PARAMETERS
        gcs.mav.param_set_send(system, component, b"TEL_ATT_HZ", 5.0,
                               mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        m = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=5,
                           condition="PARAM_VALUE.param_id=='TEL_ATT_HZ'")
        assert m is not None and m.param_value == 5.0
        gcs.close()
    finally:
        can_line.close()
        board.stop()


def test_mavproxy_reads_and_sets_the_boards_parameters_on_the_tcp_serial_socket(tmp_path):
    """MAVProxy itself (requirements.txt) with `--master=tcp:127.0.0.1:PORT`
    on UART1, commands typed on its console: it sees the board, fetches all
    the parameters with the values the host configured, and `param set`
    changes one on the board (read back with `param fetch`, not from
    MAVProxy's cache)."""
    s = replace(paper(60.0), turntable=replace(paper(60.0).turntable, rate_rad_s=np.radians(4.5)))
    # MAVProxy with no option but the link: the board's HEARTBEAT (component 1,
    # SURFACE_BOAT, GENERIC autopilot) is one it adopts as its vehicle by itself.
    board, can_line = _boot(firmware_config_text(s, 0.0, 0.3))
    console = Console([f"--master=tcp:127.0.0.1:{board.next_port()}"], tmp_path, timeout_s=30.0)
    try:
        at = console.wait_for("Detected vehicle 1:1")
        # MAVProxy fetches them on its own once it sees a vehicle
        at = console.wait_for(f"Received {PARAMETER_COUNT} parameters", start=at)
        console.type("param status")
        at = console.wait_for(f"Have {PARAMETER_COUNT}/{PARAMETER_COUNT} params", start=at)
        console.type("param show ROT_RATE_DPS")
        at = console.wait_for("ROT_RATE_DPS", start=at)
        shown = console.out[at:at + 40].split()
        assert float(shown[0]) == pytest.approx(4.5, abs=1e-5), shown  # what the host configured
        console.type("param set TEL_ATT_HZ 5")
        time.sleep(2.0)  # MAVProxy sends a set from its idle loop and retries until the PARAM_VALUE says 5
        console.type("param fetch TEL_ATT_HZ")
        console.wait_for("TEL_ATT_HZ = 5.0", start=at)
        assert "Unable to find parameter" not in console.out
    finally:
        console.close()
        can_line.close()
        board.stop()


def _console_after_boot(config_text: str) -> list[str]:
    board, can_line = _boot(config_text)
    try:
        with socket.create_connection(("127.0.0.1", board.next_port())):
            board.wait_for_console("PANIC", 10)
        return board.console_lines()
    finally:
        can_line.close()
        board.stop()


def test_a_fault_is_reported_on_the_console_with_its_status_registers():
    lines = _console_after_boot("board.fault_test = 1\n")
    panic = next(line for line in lines if line.startswith("PANIC"))
    fields = dict(item.split("=") for item in panic.split()[2:])
    assert panic.startswith("PANIC UsageFault")
    assert int(fields["cfsr"], 16) == 1 << 16  # UFSR.UNDEFINSTR (ARMv7-M ARM, B3.2.15): the UDF instruction
    assert int(fields["pc"], 16) < 0x003F0000  # in the image


def test_a_bad_configuration_stops_the_board_naming_the_field_and_range():
    lines = _console_after_boot("step_s = 0.01\ngyro.beta_rad = 0, 0, 99\n")
    assert any(line.startswith("PANIC invalid configuration: gyro.beta_rad[2]") and "allowed" in line
               for line in lines), lines
    lines = _console_after_boot("step_s = 0.01\nrotation.schem = continuous\n")
    assert any("config:2: rotation.schem: unknown key" in line for line in lines), lines
    # 17 significant digits: more than the board reads exactly without strtod (fw_number.h)
    lines = _console_after_boot("step_s = 0.01\nlatitude_rad = 0.017453292519943295\n")
    assert any("config:2: latitude_rad: a number this target cannot read exactly" in line
               and "0x1.921fb54442d18p+1" in line
               for line in lines), lines


def test_the_configuration_writes_every_double_exactly_in_a_form_the_board_reads():
    """Python reads back each written number to the bit (float, float.fromhex), and every decimal
    written is one of fw_number.h's exact ones (the hex floats are exact by
    construction: float.hex)."""
    from decimal import Decimal

    from rins.link.hil.config import _fmt

    rng = np.random.default_rng(5)
    values = np.concatenate([rng.standard_normal(20000) * 10.0 ** rng.integers(-12, 8, 20000),
                             np.round(rng.standard_normal(5000), 4), [0.0, -0.0, 1e22, 1e-22, 2.0**53, 0.01]])
    decimals = 0
    for x in values:
        text = _fmt(float(x))
        back = float.fromhex(text) if "0x" in text else float(text)
        assert np.float64(back).view(np.uint64) == np.float64(x).view(np.uint64), text
        if not text.lstrip("-").startswith("0x"):
            decimals += 1
            _, digits, exponent = Decimal(text).normalize().as_tuple()
            assert int("".join(map(str, digits))) <= 2**53 and (digits == (0,) or -22 <= exponent <= 22), text
    assert decimals > 5000  # the short ones stay readable


def test_the_image_has_no_heap():
    """No allocator in the image (the guide: no heap): the symbols newlib's
    malloc family and its break would define, read with nm from the ELF."""
    import subprocess

    symbols = subprocess.run(["arm-none-eabi-nm", str(REPO / "build" / "mcu" / "rins-fw-m7.elf")], check=True,
                             capture_output=True, text=True).stdout.split("\n")
    names = {line.split()[-1] for line in symbols if len(line.split()) == 3}
    assert "Reset_Handler" in names and "fw_number_parse" in names and "fw_config_parse_line" in names
    allocator = {"malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r", "_calloc_r", "_realloc_r", "_sbrk",
                 "_sbrk_r", "_Balloc", "strtod", "_strtod_r"}
    assert names & allocator == set()


def test_cli_runs_the_board_and_writes_console_can_log_and_summary(tmp_path):
    import json
    import subprocess
    import sys

    scenario = tmp_path / "short.toml"
    scenario.write_text(f'base = "{REPO / "scenarios" / "paper" / "orthogonal.toml"}"\nduration = "5 s"\n')
    out = tmp_path / "hil"
    proc = subprocess.run([sys.executable, "-m", "rins", "hil", str(scenario), "--target", "mcu", "--out", str(out),
                           "--json", str(out / "summary.json"), "--no-progress"],
                          capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "over slcan" in proc.stdout and "instructions per step" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["lost"] == 0 and summary["samples"] == 500 and summary["transport"].startswith("slcan")
    console = (out / "console.log").read_text()
    assert console.startswith("rins-fw-m7 on mps2-an500") and "run: steps=500 " in console
    imu = [f for f in __import__("can").LogReader(str(out / "can.log")) if f.arbitration_id == 0x100 and not f.is_rx]
    assert len(imu) == 500
    proc = subprocess.run([sys.executable, "-m", "rins", "hil", str(scenario), "--target", "mcu", "--window", "500",
                           "--no-progress"], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 2 and "receive buffer holds 142 samples" in proc.stderr


def test_qemu_dies_with_the_host_process(tmp_path):
    """The board's QEMU is the host's child under PR_SET_PDEATHSIG: a host
    killed with SIGKILL (no cleanup runs) takes it along."""
    import os
    import signal
    import subprocess
    import sys

    script = ("import sys, time; from rins.link.targets.mcu import McuDevice\n"
              "d = McuDevice(); d.open(''); print(d.board.process.pid, flush=True); time.sleep(60)\n")
    host = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=REPO)
    pid = int(host.stdout.readline())
    os.kill(pid, 0)  # QEMU (setpriv execs it: same pid) is running
    host.send_signal(signal.SIGKILL)
    host.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.kill(pid, signal.SIGKILL)
    pytest.fail("QEMU outlived the host process")
