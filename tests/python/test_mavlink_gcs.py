"""Issue 8: a stock ground station sees a vehicle.  The firmware (rins-fw)
against real peers: MAVProxy itself (default options, commands typed on its
console), pymavlink's mavutil doing what MAVProxy does (vehicle detection,
parameter protocol, commands, signing), mavlogdump.py reading the tlog of a
HIL run, and `rins hil --gcs` routing a ground station to the firmware.
Only 127.0.0.1 and ephemeral ports."""

from __future__ import annotations

import hashlib
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from fw_parameters import PARAMETER_COUNT
from fw_parameters import PARAMETERS as PARAMS
from mavproxy_support import Console
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from rins.build_lock import run_make

REPO = Path(__file__).resolve().parents[2]
FW = REPO / "build" / "rins-fw"
BIN = Path(sys.executable).parent
MAV_CMD_USER_1 = 31010


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Firmware:
    """rins-fw alone: a plain UDP socket stands in for the CAN peer (the
    firmware keeps announcing itself, no samples), MAVLink to `target`."""

    def __init__(self, target_port: int, *extra: str):
        self.can_peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.can_peer.bind(("127.0.0.1", 0))
        self.mavlink_port = free_port()
        self.proc = subprocess.Popen(
            [str(FW), "--can", f"udp:127.0.0.1:{free_port()}:{self.can_peer.getsockname()[1]}",
             "--mavlink", f"udp:127.0.0.1:{target_port}", "--mavlink-bind", f"127.0.0.1:{self.mavlink_port}", *extra],
            stderr=subprocess.PIPE, text=True)
        self.address = ("127.0.0.1", self.mavlink_port)

    def stop(self) -> str:
        """SIGTERM; returns the firmware's stderr (its counters on the last lines)."""
        self.proc.terminate()
        _, err = self.proc.communicate(timeout=10)
        self.can_peer.close()
        assert self.proc.returncode == 0, err
        return err


@pytest.fixture
def gcs_port():
    return free_port()


# ------------------------------------------------------------- MAVProxy


def test_mavproxy_with_default_options_fetches_sets_and_commands(tmp_path, gcs_port):
    """`mavproxy.py --master=udpin:127.0.0.1:PORT` and nothing else: it takes
    the firmware for a vehicle, `param fetch` lists every parameter, `param
    set` is acknowledged (the value read back), a refused value is told in
    full (a 53-character STATUSTEXT, in chunks), `long USER_1` is ACKed."""
    console = Console([f"--master=udpin:127.0.0.1:{gcs_port}"], tmp_path)
    fw = Firmware(gcs_port)
    try:
        at = console.wait_for("online system 1")
        assert "Detected vehicle 1:1" in console.out
        console.type("param fetch")
        at = console.wait_for(f"Received {PARAMETER_COUNT} parameters", start=at)
        console.type("param show *")
        at = console.wait_for("TEL_TT_HZ", start=at)
        shown = console.out[at - 200:]
        assert "ROT_RATE_DPS" in shown or all(name in console.out for name in PARAMS)
        console.type("param set TEL_ATT_HZ 5")
        time.sleep(2.0)  # MAVProxy sends a set from its idle loop, and retries until the PARAM_VALUE says 5
        console.type("param fetch TEL_ATT_HZ")  # read back from the firmware, not MAVProxy's cache
        at = console.wait_for("TEL_ATT_HZ = 5.0000000", start=at)
        console.type("param set ROT_SCHEME 7")
        at = console.wait_for("PARAM_SET ROT_SCHEME: value 7 out of range, unchanged", start=at)
        console.type("long USER_1 0")
        at = console.wait_for("Got COMMAND_ACK: USER_1: ACCEPTED", start=at)
        console.wait_for("rotation stopped", start=at)
        assert "Unable to find parameter" not in console.out
    finally:
        console.close()
        fw.stop()


def test_mavproxy_signing_key_with_the_firmware_passphrase_file(tmp_path, gcs_port):
    """The same secret on both sides: a passphrase in rins-fw's key file,
    MAVProxy's `signing key PASSPHRASE`; the parameters come, a command is
    ACKed; without the key MAVProxy gets no parameters."""
    key_file = tmp_path / "key"
    key_file.write_text("rins-hil-secret\n")
    console = Console([f"--master=udpin:127.0.0.1:{gcs_port}"], tmp_path)
    fw = Firmware(gcs_port, "--mavlink-key", str(key_file))
    try:
        at = console.wait_for("online system 1")
        console.type("param fetch")
        time.sleep(3.0)
        assert f"Received {PARAMETER_COUNT} parameters" not in console.out  # unsigned requests: rejected
        console.type("signing key rins-hil-secret")
        at = console.wait_for("Setup signing key", start=at)
        console.type("param fetch")
        at = console.wait_for(f"Received {PARAMETER_COUNT} parameters", start=at)
        console.type("long USER_1 0")
        console.wait_for("Got COMMAND_ACK: USER_1: ACCEPTED", start=at)
    finally:
        console.close()
        err = fw.stop()
    assert "unsigned and 0 wrongly signed rejected" in err and " 0 unsigned" not in err


# ----------------------------------------------- mavutil, as MAVProxy does


def connect(port: int, key: bytes | None = None) -> mavutil.mavfile:
    """A ground station's link, as MAVProxy makes it (udpin, MAVLink 2, source 255/190)."""
    os.environ["MAVLINK20"] = "1"
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                      dialect="common")
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    return conn


def recv(conn, kind: str, timeout: float = 5.0, predicate=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type=kind, blocking=True, timeout=0.2)
        if m is not None and (predicate is None or predicate(m)):
            return m
    return None


def test_mavutil_takes_it_for_a_vehicle_and_every_message_is_in_sequence(gcs_port):
    conn = connect(gcs_port)
    fw = Firmware(gcs_port)
    try:
        hb = conn.wait_heartbeat(timeout=5)
        assert hb is not None
        assert conn.probably_vehicle_heartbeat(hb)  # what mavutil and MAVProxy lock onto
        assert conn.target_system == 1 and (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
        assert hb.autopilot == mavlink2.MAV_AUTOPILOT_GENERIC and hb.type == mavlink2.MAV_TYPE_SURFACE_BOAT
        assert hb.system_status == mavlink2.MAV_STATE_BOOT  # the first: not announced on CAN yet
        hb = recv(conn, "HEARTBEAT", 3)
        assert hb.system_status == mavlink2.MAV_STATE_STANDBY  # announced on CAN, no samples yet
        # a refused PARAM_SET, a good one, a COMMAND_LONG and a COMMAND_INT
        seen = []
        conn.mav.param_set_send(1, 1, b"ROT_SCHEME", 7.0, mavlink2.MAV_PARAM_TYPE_REAL32)
        conn.mav.param_set_send(1, 1, b"TEL_ATT_HZ", 5.0, mavlink2.MAV_PARAM_TYPE_REAL32)
        conn.mav.command_long_send(1, 1, MAV_CMD_USER_1, 0, 0, 0, 0, 0, 0, 0, 0)
        conn.mav.command_int_send(1, 1, 0, MAV_CMD_USER_1, 0, 0, 1, 0, 0, 0, 0, 0, 0)
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:
            m = conn.recv_match(blocking=True, timeout=0.2)
            if m is not None and m.get_type() != "BAD_DATA":
                seen.append(m)
        acks = [m for m in seen if m.get_type() == "COMMAND_ACK"]
        assert [(a.command, a.result, a.target_system, a.target_component) for a in acks] == [
            (MAV_CMD_USER_1, 0, 255, 190)] * 2
        values = {m.param_id: m.param_value for m in seen if m.get_type() == "PARAM_VALUE"}
        assert values == {"ROT_SCHEME": 1.0, "TEL_ATT_HZ": 5.0}
        texts = [m.text for m in seen if m.get_type() == "STATUSTEXT"]
        refusal = "PARAM_SET ROT_SCHEME: value 7 out of range, unchanged"
        assert texts[:2] == [refusal[:50], refusal[50:]]  # in two chunks of MAVLink's 50 characters
        seqs = [m.get_seq() for m in seen]
        assert all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:])), seqs  # one counter, wire order
    finally:
        conn.close()
        fw.stop()


def test_param_request_list_is_answered_once(gcs_port):
    conn = connect(gcs_port)
    fw = Firmware(gcs_port)
    try:
        assert conn.wait_heartbeat(timeout=5) is not None
        conn.mav.param_request_list_send(1, 1)
        indexes = []
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
            if m is not None:
                indexes.append(m.param_index)
        assert sorted(indexes) == list(range(PARAMETER_COUNT))
    finally:
        conn.close()
        fw.stop()


def test_signed_messages_are_accepted_unsigned_and_wrongly_signed_rejected_and_counted(tmp_path, gcs_port):
    key_file = tmp_path / "fw.key"
    key_file.write_text("correct-horse\n")
    key = hashlib.sha256(b"correct-horse").digest()  # MAVProxy's passphrase rule, computed here
    wrong = hashlib.sha256(b"wrong-horse").digest()
    plain = connect(gcs_port)
    fw = Firmware(gcs_port, "--mavlink-key", str(key_file))
    try:
        assert plain.wait_heartbeat(timeout=5) is not None
        plain.mav.command_long_send(1, 1, MAV_CMD_USER_1, 0, 0, 0, 0, 0, 0, 0, 0)
        seen = gather(plain, 2.5)
        assert not of_type(seen, "COMMAND_ACK")
        assert any("unsigned message rejected" in m.text for m in of_type(seen, "STATUSTEXT"))
        plain.setup_signing(wrong, sign_outgoing=True, allow_unsigned_callback=lambda *_: True)
        plain.mav.param_set_send(1, 1, b"TEL_ATT_HZ", 5.0, mavlink2.MAV_PARAM_TYPE_REAL32)
        seen = gather(plain, 2.5)
        assert not of_type(seen, "PARAM_VALUE")
        assert any("wrong signature" in m.text for m in of_type(seen, "STATUSTEXT"))
        plain.setup_signing(key, sign_outgoing=True)
        good, bad = plain.mav.signing.goodsig_count, plain.mav.signing.badsig_count
        plain.mav.param_set_send(1, 1, b"TEL_ATT_HZ", 5.0, mavlink2.MAV_PARAM_TYPE_REAL32)
        plain.mav.command_long_send(1, 1, MAV_CMD_USER_1, 0, 0, 0, 0, 0, 0, 0, 0)
        seen = gather(plain, 2.5)
        assert [m.param_value for m in of_type(seen, "PARAM_VALUE")] == [5.0]
        assert [m.result for m in of_type(seen, "COMMAND_ACK")] == [0]
        counts = {m.name: m.value for m in of_type(seen, "NAMED_VALUE_INT")}
        assert counts == {"sig_unsign": 1, "sig_badsig": 1}
        # the firmware's messages check out with the key (with the wrong one they did not: seen above)
        assert plain.mav.signing.goodsig_count - good >= len(seen) and plain.mav.signing.badsig_count == bad
        assert all(m.get_signed() for m in seen)  # everything the firmware sends is signed
    finally:
        plain.close()
        err = fw.stop()
    assert "1 unsigned and 1 wrongly signed rejected" in err


def gather(conn, seconds: float) -> list:
    out, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=0.1)
        if m is not None and m.get_type() != "BAD_DATA":
            out.append(m)
    return out


def of_type(messages: list, kind: str) -> list:
    return [m for m in messages if m.get_type() == kind]


# ------------------------------------------------- the UDP peers (issue 7)


def _heartbeat(sock: socket.socket, to: tuple, mav: mavlink2.MAVLink) -> None:
    sock.sendto(mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0,
                                                   3).pack(mav), to)


def _datagrams(sock: socket.socket, seconds: float) -> list[bytes]:
    out, deadline = [], time.monotonic() + seconds
    sock.settimeout(0.1)
    while time.monotonic() < deadline:
        try:
            out.append(sock.recvfrom(65536)[0])
        except TimeoutError:
            pass
    return out


def test_junk_datagram_does_not_take_the_telemetry_from_the_gcs(gcs_port):
    """The telemetry peer changes on a ground station's HEARTBEAT only: one
    junk byte from elsewhere must not displace it."""
    target = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target.bind(("127.0.0.1", gcs_port))
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    junk.bind(("127.0.0.1", 0))
    fw = Firmware(gcs_port)
    try:
        _datagrams(target, 0.5)
        _heartbeat(gcs, fw.address, mavlink2.MAVLink(None, 255, 190))
        assert _datagrams(gcs, 1.5)  # the GCS hears the stream (HEARTBEAT once a second)
        junk.sendto(b"\xfd", fw.address)
        assert not _datagrams(junk, 1.5)  # the junk sender hears nothing
        assert _datagrams(gcs, 1.5)  # and the GCS still hears the stream
    finally:
        fw.stop()
        for s in (target, gcs, junk):
            s.close()


def test_empty_datagram_and_allow_list(gcs_port):
    """A zero-length datagram is counted and the round goes on; with
    --mavlink-allow another sender's commands are dropped unread."""
    allowed = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    allowed.bind(("127.0.0.1", 0))
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))
    fw = Firmware(gcs_port, "--mavlink-allow", f"127.0.0.1:{allowed.getsockname()[1]}")
    mav = mavlink2.MAVLink(None, 255, 190)
    command = mavlink2.MAVLink_command_long_message(1, 1, MAV_CMD_USER_1, 0, 0, 0, 0, 0, 0, 0, 0)
    try:
        time.sleep(0.3)
        other.sendto(command.pack(mav), fw.address)
        allowed.sendto(b"", fw.address)
        allowed.sendto(command.pack(mav), fw.address)
        parser = mavlink2.MAVLink(None)
        acks = [m for d in _datagrams(allowed, 1.5) for m in parser.parse_buffer(d) or []
                if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1
        assert not _datagrams(other, 0.5)
    finally:
        err = fw.stop()
        allowed.close()
        other.close()
    assert "1 datagrams refused (allow-list), 1 empty" in err


def test_bad_key_file_is_refused_naming_it(tmp_path):
    bad = tmp_path / "bad.key"
    bad.write_text("two words\n")
    proc = subprocess.run([str(FW), "--can", "udp:127.0.0.1:0:1", "--mavlink-key", str(bad)], capture_output=True,
                          text=True, timeout=10)
    assert proc.returncode == 2 and f"--mavlink-key {bad}: not a key" in proc.stderr


# -------------------------------------------------------------- rins hil


def _short_scenario(tmp_path: Path, duration: str) -> Path:
    scenario = tmp_path / "short.toml"
    scenario.write_text(f'base = "{REPO / "scenarios" / "paper" / "orthogonal.toml"}"\nduration = "{duration}"\n')
    return scenario


def test_every_hil_run_writes_a_tlog_mavlogdump_reads(tmp_path):
    out = tmp_path / "hil"
    proc = subprocess.run([sys.executable, "-m", "rins", "hil", str(_short_scenario(tmp_path, "20 s")), "--out",
                           str(out), "--no-progress"], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "MAVLink: firmware udp:127.0.0.1:" in proc.stderr  # the start line
    assert "monitor udpin:127.0.0.1:" in proc.stdout and "14550" not in proc.stdout + proc.stderr
    dump = subprocess.run([str(BIN / "mavlogdump.py"), "--types", "GLOBAL_POSITION_INT,HEARTBEAT", "--format", "csv",
                           "--csv_sep", ";", str(out / "telemetry.tlog")], capture_output=True, text=True, timeout=60)
    assert dump.returncode == 0, dump.stderr
    lines = dump.stdout.splitlines()
    positions = [line for line in lines[1:] if line]
    assert len(positions) >= 200  # 10 Hz x 20 s of simulated time (and heartbeats)
    full = subprocess.run([str(BIN / "mavlogdump.py"), str(out / "telemetry.tlog")], capture_output=True, text=True,
                          timeout=60)
    assert full.returncode == 0
    position_lines = [line for line in full.stdout.splitlines() if "GLOBAL_POSITION_INT" in line]
    assert len(position_lines) == 200
    assert "run ended: 2000 samples, 0 missing" in full.stdout
    assert full.stdout.count("HEARTBEAT {type : 11, autopilot : 0") >= 3


def test_hil_routes_a_ground_station_to_the_firmware_during_the_run(tmp_path, gcs_port):
    """`rins hil --speed 1 --gcs udp:127.0.0.1:PORT`: the GCS hears the
    firmware, fetches the parameters and gets its command ACKed mid-run."""
    conn = connect(gcs_port)
    results = {}

    def ground_station():
        # from before `rins hil` starts: its imports and the firmware's start take seconds, more on a loaded machine
        hb = conn.wait_heartbeat(timeout=60)
        results["heartbeat"] = hb
        conn.mav.param_request_list_send(conn.target_system, conn.target_component)
        names = set()
        deadline = time.monotonic() + 5
        while len(names) < PARAMETER_COUNT and time.monotonic() < deadline:
            m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
            if m is not None:
                names.add(m.param_id)
        results["params"] = names
        conn.mav.command_long_send(1, 1, MAV_CMD_USER_1, 0, 0, 0, 0, 0, 0, 0, 0)
        results["ack"] = recv(conn, "COMMAND_ACK", 5)

    thread = threading.Thread(target=ground_station)
    thread.start()
    out = tmp_path / "hil"
    proc = subprocess.run([sys.executable, "-m", "rins", "hil", str(_short_scenario(tmp_path, "8 s")), "--speed", "1",
                           "--gcs", f"udp:127.0.0.1:{gcs_port}", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    thread.join(timeout=70)
    conn.close()
    assert proc.returncode == 0, proc.stderr
    assert results["heartbeat"] is not None and results["params"] == PARAMS
    assert results["ack"] is not None and results["ack"].result == 0
    assert f"ground station udp:127.0.0.1:{gcs_port}" in proc.stdout and "0 lost" in proc.stdout
    assert "STATUSTEXT: rotation stopped" in proc.stdout
    dump = subprocess.run([str(BIN / "mavlogdump.py"), "--types", "COMMAND_LONG,COMMAND_ACK",
                           str(out / "telemetry.tlog")],
                          capture_output=True, text=True, timeout=60)
    assert "COMMAND_LONG" in dump.stdout and "COMMAND_ACK" in dump.stdout  # both directions in the tlog


def test_hil_with_a_signing_key_on_both_sides(tmp_path):
    key_file = tmp_path / "key"
    key_file.write_text(hashlib.sha256(b"any").hexdigest() + "\n")  # the hex form
    proc = subprocess.run([sys.executable, "-m", "rins", "hil", str(_short_scenario(tmp_path, "5 s")), "--out",
                           str(tmp_path / "hil"), "--no-progress", "--mavlink-key", str(key_file)],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "wrongly, 0 unsigned;" in proc.stdout and " 0 correctly signed" not in proc.stdout
    assert ", 0 wrongly," in proc.stdout
