"""HIL over CAN-over-UDP (issue 5): the firmware as its own process, lock-step
with the simulator; bit-exact against SIL; every injected fault detected."""

from __future__ import annotations

import math
import signal
import socket
import subprocess
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fw_parameters import PARAMETERS
from pymavlink.dialects.v20 import common as mavlink2
from sil_support import TELEMETRY_EVERY, paper, sil_telemetry

from rins import core
from rins.analysis.alignment import summarise_alignment
from rins.build_lock import run_make
from rins.calib import calfile
from rins.link.hil import HilOptions, parse_injection, run_hil
from rins.link.mavlink_monitor import MavlinkMonitor
from rins.sil import ins_config, run_sil
from rins.sim import scenario as sc
from rins.sim.installation import measurement_matrix
from rins.sim.simulation import Simulation

REPO = Path(__file__).resolve().parents[2]
FW = REPO / "build" / "rins-fw"


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def assert_bit_identical_to_sil(r, s: sc.Scenario, sil: dict[int, np.void] | None = None) -> None:
    """Every ATTITUDE, ATTITUDE_QUATERNION, GLOBAL_POSITION_INT and
    LOCAL_POSITION_NED field of a HIL run (kept telemetry) equals the SIL run's
    (`sil`: the SIL telemetry of `s` by time_boot_ms, computed here if not given)."""
    if sil is None:
        sil = sil_telemetry(s)
    assert r.telemetry_lost == 0  # not one MAVLink message lost (sequence numbers)
    assert_navigation_equals_sil(r.stream, sil, s.n_steps // TELEMETRY_EVERY)


def assert_navigation_equals_sil(stream, sil: dict[int, np.void], count: int) -> None:
    """Every ATTITUDE, ATTITUDE_QUATERNION, GLOBAL_POSITION_INT and
    LOCAL_POSITION_NED the firmware sent equals the SIL telemetry of its instant, to the bit."""
    att = stream.of_type("ATTITUDE")
    pos = stream.of_type("GLOBAL_POSITION_INT")
    quat = stream.of_type("ATTITUDE_QUATERNION")
    local = stream.of_type("LOCAL_POSITION_NED")
    assert len(att) == len(pos) == len(quat) == len(local) == count
    for m in att:
        t = sil[m.time_boot_ms]
        assert (np.float32(m.roll), np.float32(m.pitch), np.float32(m.yaw)) == (t["roll_rad"], t["pitch_rad"],
                                                                                t["yaw_rad"])
        assert np.float32(m.yawspeed) == t["yaw_rate_rad_s"]
    for m in quat:
        t = sil[m.time_boot_ms]
        assert [np.float32(m.q1), np.float32(m.q2), np.float32(m.q3), np.float32(m.q4)] == list(t["q_frd_ned"])
    for m in pos:
        t = sil[m.time_boot_ms]
        assert (m.lat, m.lon, m.alt, m.relative_alt, m.vx, m.vy, m.vz, m.hdg) == (
            t["lat_e7"], t["lon_e7"], t["alt_mm"], t["relative_alt_mm"], t["vx_cm_s"], t["vy_cm_s"], t["vz_cm_s"],
            t["heading_cdeg"])
    for m in local:
        t = sil[m.time_boot_ms]
        assert (np.float32(m.x), np.float32(m.y), np.float32(m.vx), np.float32(m.vy)) == (t["x_m"], t["y_m"],
                                                                                          t["vx_m_s"], t["vy_m_s"])


def test_ten_minutes_over_udp_lose_nothing_and_equal_sil_to_the_bit(ten_minute_sil):
    s = ten_minute_sil.scenario
    r = run_hil(s, HilOptions(can_log=False, keep_telemetry=True))
    assert r.lost == 0
    assert r.firmware["imu_received"] == s.n_steps
    assert r.firmware["imu_missing"] == 0 and r.firmware["imu_duplicate"] == 0 and r.firmware["imu_out_of_order"] == 0
    assert r.firmware["steps"] == s.n_steps
    assert r.firmware["exit_code"] == 0
    assert r.host["last_ack"] == s.n_steps  # cumulative acks: every sample consumed
    assert 0 < r.host["acks"] <= s.n_steps
    assert_bit_identical_to_sil(r, s, ten_minute_sil.by_time)
    # the other telemetry is there too
    for kind in ("HEARTBEAT", "SYS_STATUS", "HIGHRES_IMU", "NAMED_VALUE_FLOAT", "STATUSTEXT", "ESTIMATOR_STATUS"):
        assert r.stream.of_type(kind), kind
    # attitude given: good from the start
    assert {m.flags for m in r.stream.of_type("ESTIMATOR_STATUS")} == {1 | 2 | 8 | 16}
    hb = r.stream.of_type("HEARTBEAT")[-1]
    assert hb.get_srcComponent() == 1 and hb.type == 11 and hb.autopilot == 0  # AUTOPILOT1, SURFACE_BOAT, GENERIC
    assert hb.system_status == 3  # STANDBY: the run has ended
    names = {m.name for m in r.stream.of_type("NAMED_VALUE_FLOAT")}
    assert names == {"tt_angle", "tt_rate"}


@pytest.mark.parametrize(
    "fault, counter, expected, fault_bit, text",
    [
        ("drop-imu:3@500", "imu_missing", 3, 0x0001, "samples missing: held"),
        ("duplicate-imu@800", "imu_duplicate", 1, 0x0002, "repeated"),

        ("late-imu:2.5@600", "imu_timeouts", 1, 0x0008, "late"),
        ("stale-encoder:5@700", "encoder_stale", 3, 0x0010, "stale"),
        ("jump-encoder@900", "encoder_jump", 1, 0x0020, "jumped"),
        ("unknown-frame@400", "unknown_frames", 1, 0x0040, "unknown CAN frame"),
        ("malformed-frame@400", "malformed_frames", 1, 0x0080, "malformed CAN frame"),
    ],
)
def test_each_injected_fault_is_detected_counted_flagged_announced_and_survived(fault, counter, expected, fault_bit,
                                                                                text):
    s = paper(20.0)
    r = run_hil(s, HilOptions(can_log=False, injections=[parse_injection(fault)], keep_telemetry=True))
    fw = r.firmware
    assert fw[counter] == expected, fw
    assert fw["faults_seen"] & fault_bit, hex(fw["faults_seen"])
    texts = [t for t in r.statustext if text in t]
    assert len(texts) == 1, r.statustext  # announced once
    assert fw["exit_code"] == 0 and fw["steps"] == s.n_steps  # survived, time base intact
    sys_status = r.stream.of_type("SYS_STATUS")
    assert any(m.onboard_control_sensors_health != m.onboard_control_sensors_present for m in sys_status)
    assert r.navigation["dPn_max_m"] < 50.0
    # nothing else went wrong
    others = {"imu_missing", "imu_duplicate", "imu_out_of_order", "imu_timeouts", "encoder_stale", "encoder_jump",
              "unknown_frames", "malformed_frames"} - {counter}
    assert all(fw[k] == 0 for k in others), fw
    assert fw["imu_reordered"] == 0


def test_a_reordered_sample_is_absorbed_not_a_fault():
    """reorder-imu: K+1 before K.  The firmware's reorder buffer puts K back
    in its place: counted as reordered (FW_STATUS2 imu_reordered), announced
    once as information, no sample missing or dropped, no fault bit; and the
    run computes the bits of the run without the fault (the same
    telemetry)."""
    s = paper(20.0)
    clean = run_hil(s, HilOptions(can_log=False, keep_telemetry=True))
    r = run_hil(s, HilOptions(can_log=False, injections=[parse_injection("reorder-imu@1100")], keep_telemetry=True))
    fw = r.firmware
    assert fw["imu_reordered"] == 1
    assert fw["imu_missing"] == 0 and fw["imu_out_of_order"] == 0 and fw["imu_duplicate"] == 0
    assert r.lost == 0 and fw["faults_seen"] == 0
    assert len([t for t in r.statustext if "re-sequenced" in t]) == 1
    key = lambda m: (m.time_boot_ms, m.lat, m.lon, m.vx, m.vy)  # noqa: E731
    assert [key(m) for m in r.stream.of_type("GLOBAL_POSITION_INT")] == \
        [key(m) for m in clean.stream.of_type("GLOBAL_POSITION_INT")]


def _start_firmware(tmp_path):
    """rins-fw alone, with a plain UDP socket standing in for the CAN peer."""
    can_peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    can_peer.bind(("127.0.0.1", 0))
    can_peer.settimeout(2.0)
    monitor = MavlinkMonitor("udpin:127.0.0.1:0")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        fw_can_port = s.getsockname()[1]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        fw_mav_port = s.getsockname()[1]
    proc = subprocess.Popen([str(FW), "--can", f"udp:127.0.0.1:{fw_can_port}:{can_peer.getsockname()[1]}",
                             "--mavlink", f"udp:127.0.0.1:{monitor.port}", "--mavlink-bind", f"127.0.0.1:{fw_mav_port}",
                             "--quiet"], stderr=subprocess.PIPE, text=True)
    assert monitor.wait_for("HEARTBEAT", timeout=5.0) is not None
    return proc, monitor, can_peer, ("127.0.0.1", fw_mav_port)


# docs/hil.md's table: the application's nine, the start-up's seven, the calibration's 26 (read-only)



def test_mavlink_parameters_and_commands(tmp_path):
    proc, mon, can_peer, fw = _start_firmware(tmp_path)
    try:
        mon.send(mavlink2.MAVLink_param_request_list_message(1, 1), fw)
        values = {}
        deadline = time.monotonic() + 5
        while len(values) < len(PARAMETERS) and time.monotonic() < deadline:
            for m in mon.parse().of_type("PARAM_VALUE"):
                values[m.param_id] = m.param_value
            time.sleep(0.02)
        assert set(values) == PARAMETERS
        assert values["ALN_MODE"] == 0.0 and values["ALN_COARSE_S"] == 120.0  # the core's default plan, GIVEN
        assert values["ROT_RATE_DPS"] == pytest.approx(6.0) and values["ROT_SCHEME"] == 1.0
        mon.send(mavlink2.MAVLink_param_set_message(1, 1, b"TEL_ATT_HZ", 5.0, 9), fw)
        assert mon.wait_for("PARAM_VALUE",
                            predicate=lambda m: m.param_id == "TEL_ATT_HZ" and m.param_value == 5.0) is not None
        mon.send(mavlink2.MAVLink_param_set_message(1, 1, b"ROT_SCHEME", 7.0, 9), fw)  # out of range
        assert mon.wait_for("STATUSTEXT", predicate=lambda m: "out of range" in m.text) is not None
        assert mon.wait_for("PARAM_VALUE",
                            predicate=lambda m: m.param_id == "ROT_SCHEME" and m.param_value == 1.0) is not None
        # stop the rotation: accepted, announced, and a STOP command goes out on CAN at the next step
        mon.send(mavlink2.MAVLink_command_long_message(1, 1, 31010, 0, 0, 0, 0, 0, 0, 0, 0), fw)
        ack = mon.wait_for("COMMAND_ACK", predicate=lambda m: m.command == 31010)
        assert ack is not None and ack.result == 0
        assert mon.wait_for("STATUSTEXT", predicate=lambda m: "rotation stopped" in m.text) is not None
        mon.send(mavlink2.MAVLink_command_long_message(1, 1, 31011, 0, 0, 0, 0, 0, 0, 0, 0), fw)
        ack = mon.wait_for("COMMAND_ACK", predicate=lambda m: m.command == 31011)
        assert ack is not None and ack.result == 0
        mon.send(mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), fw)
        ack = mon.wait_for("COMMAND_ACK", predicate=lambda m: m.command == 400)
        assert ack is not None and ack.result == 3  # unsupported
        # the hello frames keep coming on CAN while no sample has arrived
        data, _ = can_peer.recvfrom(2048)
        assert data[0] == 2 and data[1] == 0  # a cannelloni v2 DATA datagram
    finally:
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(timeout=5)
        stopped = mon.wait_for("STATUSTEXT", predicate=lambda m: "stopped" in m.text, timeout=2.0)
        mon.close()
        can_peer.close()
    assert rc == 0  # SIGTERM: a clean stop
    assert stopped is not None


def test_bad_firmware_configuration_names_the_field(tmp_path):
    proc = subprocess.run([str(FW), "--can", "udp:127.0.0.1:0:1", "-s", "accel.beta_rad=0,0,99"],
                          capture_output=True, text=True, timeout=10)
    assert proc.returncode == 2
    assert "accel.beta_rad[2]" in proc.stderr and "allowed" in proc.stderr
    proc = subprocess.run([str(FW), "--can", "udp:10.1.2.3:0:1"], capture_output=True, text=True, timeout=10)
    assert proc.returncode == 2 and "loopback" in proc.stderr
    conf = tmp_path / "fw.conf"
    conf.write_text("step_s = 0.01\nrotation.schem = continuous\n")
    proc = subprocess.run([str(FW), "--can", "udp:127.0.0.1:0:1", "--config", str(conf)], capture_output=True,
                          text=True, timeout=10)
    assert proc.returncode == 2 and f"{conf}:2: rotation.schem: unknown key" in proc.stderr


# ------------------------------------------------- self-alignment, calibration

DEG = math.pi / 180.0
MAV_STATE_CALIBRATING, MAV_STATE_STANDBY, MAV_STATE_ACTIVE = 2, 3, 4


def sil_ins(s: sc.Scenario, every: int) -> tuple[np.ndarray, np.ndarray]:
    """The INS (start-up, alignment, navigation) of the SIL run: solutions
    and alignment statuses every `every` steps."""
    sim = Simulation(s, chunk_steps=50_000)
    ins = core.Ins(ins_config(s, sim.initial_encoder_rad))
    runs = [ins.run(c.gyro_counts, c.accel_counts, c.encoder_rad, every) for c in sim]
    return np.concatenate([r.solutions for r in runs]), np.concatenate([r.statuses for r in runs])


def by_time(solutions: np.ndarray, s: sc.Scenario) -> dict[int, np.void]:
    tel = core.telemetry(solutions, (s.initial.latitude_rad, s.initial.longitude_rad, s.initial.height_m))
    return {int(t["time_boot_ms"]): t for t in tel}


def short_alignment(coarse_s: float, fine_s: float, after_s: float) -> sc.Scenario:
    s = sc.load(REPO / "scenarios" / "alignment" / "paper-rotating.toml")
    return replace(s, duration_s=coarse_s + fine_s + after_s,
                   alignment=replace(s.alignment, coarse_time_s=coarse_s, fine_time_s=fine_s, fine_min_time_s=10.0))


def test_self_aligned_hil_run_equals_sil_to_the_bit():
    """The firmware self-aligns on the simulator's samples exactly as the SIL
    core does: the navigation telemetry to the bit, the alignment telemetry
    (ESTIMATOR_STATUS, NAMED_VALUE_FLOAT) equal to the SIL status in
    MAVLink's units (converted here), the phases where the plan puts them."""
    s = short_alignment(30.0, 60.0, 30.0)  # NAV at 90 s by the plan (no thresholds)
    r = run_hil(s, HilOptions(can_log=False, keep_telemetry=True))
    assert r.lost == 0 and r.telemetry_lost == 0 and r.firmware["exit_code"] == 0
    solutions, statuses = sil_ins(s, every=10)
    assert_navigation_equals_sil(r.stream, by_time(solutions, s), 1200)
    st = {int(round(t * 1000)): x for t, x in zip(solutions["time_s"], statuses)}
    estimator = r.stream.of_type("ESTIMATOR_STATUS")
    assert len(estimator) == 120  # 1 Hz
    for m in estimator:
        x = st[m.time_usec // 1000]
        t = m.time_usec / 1e6
        filter_running = 30.0 <= t < 90.0
        assert x["phase"] == (core.PHASE_COARSE if t < 30 else core.PHASE_FINE if t < 90 else core.PHASE_NAV)
        # CONST_POS_MODE aligning; then attitude, velocity, position
        assert m.flags == (128 if t < 90.0 else 1 | 2 | 8 | 16)
        measured = filter_running and t > 30.0  # an update has been made
        ratio = np.float32(x["velocity_innovation_sigmas"] / 5.0) if measured else np.float32(0.0)
        assert np.float32(m.vel_ratio) == ratio and m.pos_horiz_ratio == 0.0  # zero velocity only
        if measured:
            assert 0.0 < m.vel_ratio < 1.0  # the zero-velocity innovations pass a 5-sigma gate
        if filter_running:
            sigma_e, sigma_n = x["position_sigma_m"][:2]
            assert np.float32(m.pos_horiz_accuracy) == np.float32(math.sqrt(sigma_e * sigma_e + sigma_n * sigma_n))
        else:
            assert math.isnan(m.pos_horiz_accuracy)  # no filter: not estimated
    named = {}
    for m in r.stream.of_type("NAMED_VALUE_FLOAT"):
        named.setdefault(m.name, []).append(m)
    assert set(named) == {"tt_angle", "tt_rate", "hdg_sig", "tilt_sig", "gbias_x", "gbias_y", "gbias_z",
                          "abias_x", "abias_y", "abias_z"}
    for m in named["hdg_sig"]:
        expected = np.float32(st[m.time_boot_ms]["heading_sigma_rad"] * (180.0 / math.pi))
        assert (math.isnan(m.value) and np.isnan(expected)) or np.float32(m.value) == expected
    for axis, name in enumerate(("gbias_x", "gbias_y", "gbias_z")):
        for m in named[name]:
            assert np.float32(m.value) == np.float32(st[m.time_boot_ms]["gyro_bias_estimate_rad_s"][axis]
                                                     * (180.0 / math.pi * 3600.0))
    for m in named["abias_z"]:
        assert np.float32(m.value) == np.float32(st[m.time_boot_ms]["accel_bias_estimate_m_s2"][2] * 1e5)
    # HEARTBEAT: CALIBRATING at every status instant while aligning (1 .. 89 s), then ACTIVE, STANDBY once ended
    states = [m.system_status for m in r.stream.of_type("HEARTBEAT")]
    assert states.count(MAV_STATE_CALIBRATING) == 89
    first = states.index(MAV_STATE_CALIBRATING)
    after = states[first + 89:]
    ended = after.index(MAV_STATE_STANDBY) if MAV_STATE_STANDBY in after else len(after)
    assert states[first:first + 89] == [MAV_STATE_CALIBRATING] * 89
    assert after[:ended] and set(after[:ended]) == {MAV_STATE_ACTIVE} and set(after[ended:]) <= {MAV_STATE_STANDBY}
    # a STATUSTEXT at each transition, with the heading sigma reached
    nav = st[90000]
    assert "align COARSE 30 s, then FINE <= 60 s" in r.statustext
    assert "align FINE at 30.0 s: hdg sigma 7200 arcsec" in r.statustext  # the 2 deg prior
    assert f"align NAV at 90.0 s: hdg sigma {nav['heading_sigma_rad'] / DEG * 3600:.4g} arcsec" in r.statustext
    # the summary `rins hil` prints, against SIL's from its own run
    summary = summarise_alignment(run_sil(s))
    a = r.alignment
    assert a["time_to_nav_s"] == summary.time_to_nav_s == 90.0
    assert a["heading_sigma_rad"] == pytest.approx(summary.heading_sigma_rad, rel=1e-6)  # float32 on the wire
    assert a["vehicle_heading_error_rad"] == pytest.approx(summary.vehicle_heading_error_rad, abs=1e-7)
    assert a["coarse_end_s"] == summary.coarse_end_s


def _calibrated_scenario(tmp_path: Path) -> sc.Scenario:
    """Scheme 3 told a calibration file: the sensors' own K = (I + dK)(I + dC) M
    and biases, plus a small offset a lab would leave (so it is not the drawing)."""
    base = sc.load(REPO / "scenarios" / "paper" / "scheme3.toml")
    triads = {}
    for name in ("gyro", "accel"):
        t = getattr(base, name)
        k = np.diag(1.0 + np.asarray(t.scale_factor)) @ (np.eye(3) + np.asarray(t.misalignment_rad)) \
            @ measurement_matrix(t.alpha_rad, t.beta_rad, t.model)
        triads[name] = calfile.TriadCalibration(lsb=t.lsb, measurement_matrix=k + 3e-7,
                                                bias=np.asarray(t.bias) * 1.01)
    calfile.write(tmp_path / "unit.toml", calfile.Calibration(gyro=triads["gyro"], accel=triads["accel"],
                                                              plan="test", source="test"))
    path = tmp_path / "field.toml"
    path.write_text(f'base = "{REPO / "scenarios" / "paper" / "scheme3.toml"}"\nduration = "2 min"\n'
                    '[navigation]\ncalibration = "unit.toml"\n')
    return sc.load(path)


def test_calibrated_hil_run_equals_sil_to_the_bit(tmp_path):
    """A scenario told a calibration file: the firmware compensates with the
    file's measurement matrices (MATRIX form in its configuration) and
    navigates as SIL does, to the bit."""
    s = _calibrated_scenario(tmp_path)
    r = run_hil(s, HilOptions(can_log=False, out=tmp_path / "hil", keep_telemetry=True))
    assert r.lost == 0 and r.firmware["exit_code"] == 0
    conf = (tmp_path / "hil" / "rins-fw.conf").read_text()
    assert "gyro.form = matrix" in conf and "accel.form = matrix" in conf
    k = s.navigation.calibration_file.gyro.measurement_matrix
    line = next(x for x in conf.splitlines() if x.startswith("gyro.measurement_matrix = "))
    # each double exactly: a decimal or a C99 hex float, as strtod reads both (fw_number.h on the board)
    written = [float.fromhex(v) if "0x" in v else float(v) for v in line.partition(" = ")[2].split(", ")]
    assert written == [float(x) for x in k.ravel()]
    solutions, _ = sil_ins(s, every=10)
    assert_navigation_equals_sil(r.stream, by_time(solutions, s), 1200)
    # and it is not the drawing's navigation
    drawing, _ = sil_ins(replace(s, navigation=replace(s.navigation, calibration="none", calibration_file=None)), 10)
    assert not np.array_equal(drawing["q_b_n"], solutions["q_b_n"])


def test_an_ill_conditioned_calibration_is_refused_naming_the_field():
    """The core refuses it; the firmware says which field, and why, in one line."""
    proc = subprocess.run([str(FW), "--can", "udp:127.0.0.1:0:1", "-s", "gyro.form=matrix",
                           "-s", "gyro.measurement_matrix=0,1,0, 0,0,0.001, -1,0,0"],
                          capture_output=True, text=True, timeout=10)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("rins-fw: invalid configuration: gyro.measurement_matrix: ill-conditioned, "
                                   "condition number 1000; allowed: "
                                   f"condition number kappa_2 <= {core.condition_limit():.1f} "
                                   "(a calibrated matrix must be well conditioned)")


def test_a_field_the_firmware_file_cannot_carry_is_refused_naming_it():
    """The configuration is written field by field from the core's struct: a
    field without a key, or an enumeration value without a word, is refused
    before the firmware starts (not left out silently)."""
    import ctypes

    from rins.link.hil import config

    class Future(ctypes.Structure):
        _fields_ = [("step_s", ctypes.c_double), ("gain_schedule", ctypes.c_int)]

    with pytest.raises(config.ConfigNotPassable, match="gain_schedule: the firmware configuration has no key"):
        config._lines(Future(0.01, 3))
    cfg = ins_config(paper(1.0), 0.0)
    cfg.startup = 7
    with pytest.raises(config.ConfigNotPassable, match="startup = 7"):
        config._lines(cfg)
    assert "startup = given" in "\n".join(config._lines(ins_config(paper(1.0), 0.0)))
