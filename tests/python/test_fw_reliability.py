"""rins-fw as a process under bad input and lost peers (issue 9): the config
file and the command line, the lifecycle (parent death, idle timeout, why it
stopped), and the link counters that garbage on the link leaves behind."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from rins.build_lock import run_make
from rins.link import dbc
from rins.link.hil.bus import free_udp_port

REPO = Path(__file__).resolve().parents[2]
FW = REPO / "build" / "rins-fw"
CODEC = dbc.codec()


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def can_spec(peer_port: int) -> str:
    """A UDP CAN link of the firmware on an ephemeral port, talking to peer_port."""
    return f"udp:127.0.0.1:0:{peer_port}"


@pytest.fixture
def sink():
    """The port of a UDP socket that takes whatever the firmware sends (so its sends succeed)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        yield s.getsockname()[1]


def run_fw(args: list[str], timeout: float = 10.0) -> subprocess.CompletedProcess[str]:
    """rins-fw to its end; a firmware still running after `timeout` fails the test (and is killed)."""
    try:
        return subprocess.run([str(FW), *args], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"rins-fw {' '.join(args)[:120]} still running after {timeout} s: {e.stderr!r}")


def run_then_sigterm(args: list[str], seconds: float) -> tuple[int, str]:
    """rins-fw for `seconds`, then SIGTERM: its exit status and stderr."""
    proc = subprocess.Popen([str(FW), *args], stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(seconds)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
    return proc.returncode, err


def wait_for_line(path: Path, fragment: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = path.read_text() if path.exists() else ""
        if fragment in text:
            return text
        time.sleep(0.05)
    return path.read_text() if path.exists() else ""


# ------------------------------------------------- configuration and command line


def test_config_on_a_directory_is_refused(tmp_path, sink):
    r = run_fw(["--config", str(tmp_path), "--can", can_spec(sink), "--quiet"])
    assert r.returncode == 2
    assert f"{tmp_path}: not a regular file" in r.stderr


def test_config_on_dev_zero_is_refused_at_once(sink):
    r = run_fw(["--config", "/dev/zero", "--can", can_spec(sink), "--quiet"], timeout=10.0)
    assert r.returncode == 2
    assert "not a regular file" in r.stderr


def test_a_long_comment_line_in_the_config_stays_a_comment(tmp_path, sink):
    conf = tmp_path / "fw.conf"
    # its tail past byte 1023 reads like an assignment with a bad value
    conf.write_text("#" + "x" * 1022 + "step_s = 2\nbogus_key = 1\n")
    r = run_fw(["--config", str(conf), "--can", can_spec(sink), "--quiet"])
    assert r.returncode == 2
    assert f"{conf}:2: bogus_key: unknown key" in r.stderr


def test_a_long_set_value_is_taken_whole(sink):
    # valid if cut at 511 characters, invalid whole
    value = "0.01" + " " * 600 + "x"
    r = run_fw(["-s", f"step_s={value}", "--can", can_spec(sink), "--quiet"])
    assert r.returncode == 2
    assert "step_s: expected one number" in r.stderr


# ------------------------------------------------------------------ lifecycle


def test_idle_timeout_stops_with_its_reason_and_exit_3(sink):
    t0 = time.monotonic()
    r = run_fw(["--can", can_spec(sink), "--idle-timeout", "0.5", "--quiet"], timeout=15.0)
    assert r.returncode == 3
    assert "rins-fw: stopped: idle timeout: no CAN input for 0.5 s" in r.stderr
    assert time.monotonic() - t0 >= 0.5


def test_sigterm_stops_cleanly_saying_so(sink):
    code, err = run_then_sigterm(["--can", can_spec(sink)], 0.5)
    assert code == 0
    assert "rins-fw: stopped: signal 15 (exit 0)" in err
    assert "link: malformed 0, foreign 0" in err  # the counters in the stop line


PARENT = """
import subprocess, sys
fw = subprocess.Popen(sys.argv[1:], stderr=open(sys.stderr.fileno(), "w", closefd=False))
print(fw.pid, flush=True)
fw.wait()
"""


def process_gone(pid: int) -> bool:
    """No process, or a zombie nobody reaps (reparented to an init that does not wait)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM])
def test_parent_death_stops_the_firmware(tmp_path, sink, how):
    """`rins hil` killed: with --parent-death its rins-fw does not live on."""
    err = tmp_path / "fw.err"
    with err.open("w") as err_file:
        parent = subprocess.Popen([sys.executable, "-c", PARENT, str(FW), "--can", can_spec(sink), "--parent-death"],
                                  stdout=subprocess.PIPE, stderr=err_file, text=True)
    try:
        fw_pid = int(parent.stdout.readline())
        assert "MAVLink commands on port" in wait_for_line(err, "MAVLink commands on port", 10.0)  # it runs
        parent.send_signal(how)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10.0
        while not process_gone(fw_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process_gone(fw_pid), "rins-fw outlived its parent"
    finally:
        parent.kill()
        try:
            os.kill(fw_pid, signal.SIGKILL)
        except (ProcessLookupError, UnboundLocalError):
            pass
    text = wait_for_line(err, "stopped:", 5.0)
    assert "rins-fw: stopped: parent process exited (exit 4)" in text


def test_a_can_send_failure_is_said_at_once_and_exits_1():
    """No peer port yet (PEERPORT 0): every frame the firmware sends is refused by its link."""
    code, err = run_then_sigterm(["--can", "udp:127.0.0.1:0:0"], 1.0)
    assert code == 1
    assert err.count("CAN send failed") == 1  # once, when it happened, before the end
    assert err.index("CAN send failed: UDP link has no peer port set") < err.index("stopped:")
    assert "rins-fw: stopped: signal 15 (exit 1; " in err and " CAN sends failed)" in err


# ------------------------------------------------------------- link counters


def test_garbage_datagrams_are_counted_and_reported_in_fw_link_status():
    """2000 malformed datagrams from the peer and 30 from a stranger: FW_LINK_STATUS and the stop line say so."""
    fw_port = free_udp_port()
    bus = can.Bus(interface="cannelloni", channel="127.0.0.1:0", remote=f"127.0.0.1:{fw_port}", fd=True,
                  ignore_config=True)
    proc = subprocess.Popen([str(FW), "--can", f"udp:127.0.0.1:{fw_port}:{bus.local_port}", "--exit-on-end"],
                            stderr=subprocess.PIPE, text=True)
    link_status = None
    try:
        # the firmware announces itself: then it listens
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            msg = bus.recv(0.1)
            if msg is not None and msg.arbitration_id == CODEC.frame_id("TT_COMMAND"):
                break
        else:
            pytest.fail("no hello from rins-fw")
        # malformed from the peer's own address: the bus's socket (a version-3 header, then truncated frames)
        peer = socket.socket(fileno=os.dup(bus.fileno()))
        for k in range(2000):
            garbage = bytes([3, 0, k & 0xFF, 0, 1]) if k % 2 else bytes([2, 0, k & 0xFF, 0, 5, 0, 0])
            peer.sendto(garbage, ("127.0.0.1", fw_port))
            if k % 200 == 199:
                time.sleep(0.02)  # let it read: the socket buffer is not the test
        peer.close()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
            for _ in range(30):
                stranger.sendto(bytes([2, 0, 0, 0, 0]), ("127.0.0.1", fw_port))
        time.sleep(0.3)
        bus.send(CODEC.message("HOST_CONTROL", CODEC.pack_raw("HOST_CONTROL", 2, 0)))
        deadline = time.monotonic() + 10.0
        while link_status is None and time.monotonic() < deadline:
            msg = bus.recv(0.1)
            if msg is not None and msg.arbitration_id == CODEC.frame_id("FW_LINK_STATUS"):
                link_status = CODEC.decode(msg.arbitration_id, msg.data)
        _, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
        bus.shutdown()
    assert link_status is not None, "no FW_LINK_STATUS"
    assert link_status["rx_malformed"] == 2000
    assert link_status["rx_foreign"] == 30
    assert link_status["tx_errors"] == 0
    assert "link: malformed 2000, foreign 30" in err
    assert proc.returncode == 0


def test_the_bindings_health_and_status_constants_are_the_headers():
    """The Python mirror of RINS_HEALTH_STATE_INVALID and RINS_ERR_STATE_INVALID, checked against the C headers."""
    import re

    from rins import core

    nav_h = (REPO / "firmware" / "include" / "rins" / "rins_nav.h").read_text()
    status_h = (REPO / "firmware" / "include" / "rins" / "rins_status.h").read_text()
    health = {m[1]: int(m[2], 16) for m in re.finditer(r"#define RINS_HEALTH_(\w+) (0x[0-9a-fA-F]+)u", nav_h)}
    codes = {m[1]: int(m[2]) for m in re.finditer(r"RINS_ERR_(\w+) = (-\d+)", status_h)}
    assert health["STATE_INVALID"] == core.HEALTH_STATE_INVALID
    assert health["VERTICAL_FREE"] == core.HEALTH_VERTICAL_FREE
    assert codes["STATE_INVALID"] == core.RINS_ERR_STATE_INVALID
    assert codes["ENCODER_OUT_OF_RANGE"] == core.RINS_ERR_ENCODER_OUT_OF_RANGE
