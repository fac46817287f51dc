"""HIL through a transport that behaves like the real bridges (issue 8): the
CAN proxy's model of cannelloni checked against what cannelloni's source
says it does, then 10-minute HIL runs through the proxy in every mode: lost
0 and bit-identical to SIL, every reordering absorbed, every duplicate and
foreign frame counted (the counts checked against the proxy's own)."""

from __future__ import annotations

import re
from pathlib import Path

import can
import pytest
from test_hil import assert_bit_identical_to_sil

from rins.build_lock import run_make
from rins.link.can_proxy import MODES, CannelloniBuffer, mode_named
from rins.link.hil import HilOptions, run_hil
from rins.link.hil.config import REORDER_CAPACITY
from rins.link.proxied_firmware import firmware_behind_proxy

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module", autouse=True)
def firmware_built():
    run_make(REPO, "build/rins-fw", check=True, capture_output=True)


def fd(fid: int, n: int, tag: int = 0) -> can.Message:
    return can.Message(arbitration_id=fid, data=bytes([tag]) * n, is_fd=True, bitrate_switch=True,
                       is_extended_id=False)


# ----------------------------------------------- cannelloni's quirks (the model)


def test_a_lone_frame_waits_the_buffer_timeout():
    b = CannelloniBuffer(mode_named("cannelloni"))
    b.insert(fd(0x300, 12), now=0.0)
    assert b.due(0.0999) == []
    assert [len(d) for d in b.due(0.1)] == [1]  # -t 100000 us
    assert b.due(0.2) == [] and b.next_fire is None  # an empty buffer disables the timer


def test_frames_that_do_not_fit_come_out_reversed():
    """40 frames of 38 bytes (5 + 1 + 32): 1472 - 5 = 1467 bytes hold 38 of
    them; the last two go back to the front one by one: reversed."""
    b = CannelloniBuffer(replace_race(mode_named("cannelloni"), 40))
    for k in range(40):
        b.insert(fd(0x100, 32, tag=k), now=0.0)
    first = b.due(0.0)[0]
    assert [m.data[0] for m in first] == list(range(38))
    later = b.due(1.0)[0]
    assert [m.data[0] for m in later] == [39, 38]


def test_sorting_puts_every_imu_sample_before_every_encoder_reading():
    b = CannelloniBuffer(mode_named("cannelloni-sort"))
    for k in range(5):
        b.insert(fd(0x110, 12, tag=k), now=0.0)
        b.insert(fd(0x100, 32, tag=k), now=0.0)
    datagram = b.due(1.0)[0]
    assert [m.arbitration_id for m in datagram] == [0x100] * 5 + [0x110] * 5
    assert [m.data[0] for m in datagram] == [0, 1, 2, 3, 4] * 2  # stable


def test_a_timeout_table_entry_brings_the_timer_forward():
    b = CannelloniBuffer(mode_named("cannelloni", timeout_table={0x300: 1000}))
    b.insert(fd(0x200, 24), now=0.0)
    b.insert(fd(0x300, 12), now=0.01)
    assert b.due(0.0105) == []
    assert [len(d) for d in b.due(0.011)] == [2]


def replace_race(mode, race):
    from dataclasses import replace
    return replace(mode, race_frames=race)


def test_the_firmware_reorder_capacity_is_the_hosts():
    header = (REPO / "firmware" / "src" / "app" / "fw_reorder.h").read_text()
    assert int(re.search(r"#define FW_REORDER_CAPACITY (\d+)u", header).group(1)) == REORDER_CAPACITY


# ------------------------------------------------------- HIL through the proxy

# cannelloni's default 100 ms buffer holds every FW_ACK back: a window of 1000
# samples keeps the run going (what a user of cannelloni's defaults does);
# its reordering stays far inside the firmware's buffer
WINDOWS = {"cannelloni": 1000, "cannelloni-sort": 1000, "mixed": 256, "delay": 256}


@pytest.mark.parametrize("mode", list(MODES))  # every mode the proxy has
def test_ten_minutes_through_the_proxy_lose_nothing_and_equal_sil(mode, tmp_path, ten_minute_sil):
    s = ten_minute_sil.scenario
    window = WINDOWS.get(mode, 128)
    with firmware_behind_proxy(s, mode, tmp_path, window=window) as (device, mavlink_port, proxy):
        r = run_hil(s, HilOptions(device=device, mavlink=f"udpin:127.0.0.1:{mavlink_port}", window=window,
                                  can_log=False, keep_telemetry=True))
    stats = proxy.stop()
    wire, to_device = stats["wire to device"], stats["to device"]
    fwc = r.firmware
    print(f"{mode}: {r.realtime_factor:.0f}x real time; on the wire {wire['imu_after_later']} IMU samples after a "
          f"later one, {wire['imu_before_encoder']} before their encoder; firmware reordered {fwc['imu_reordered']}; "
          f"proxy {stats}")
    assert r.lost == 0
    assert fwc["steps"] == s.n_steps and fwc["imu_missing"] == 0 and fwc["imu_out_of_order"] == 0
    assert fwc["encoder_stale"] == 0 and fwc["encoder_jump"] == 0
    assert_bit_identical_to_sil(r, s, ten_minute_sil.by_time)
    # every frame the proxy added is counted where it arrived
    assert fwc["imu_duplicate"] == wire["imu_frames"] - s.n_steps
    # (the run's last FW_STATUS may come before foreign frames sorted behind
    # RUN_END; the firmware's own counts at exit, once the proxy has
    # delivered what it held, have them all)
    assert fwc["unknown_frames"] <= to_device["foreign_added"]
    exit_unknown = re.search(r"unknown (\d+)", proxy.firmware_exit_report)
    assert exit_unknown is not None, proxy.firmware_exit_report[-2000:]
    assert int(exit_unknown.group(1)) == to_device["foreign_added"]
    assert fwc["imu_reordered"] <= wire["imu_after_later"]  # what came after a later one, put back
    if mode in ("cannelloni", "delay", "mixed"):
        assert wire["imu_after_later"] > 0 and fwc["imu_reordered"] > 0  # the transport did reorder
    if mode in ("cannelloni-sort", "mixed"):
        assert wire["imu_before_encoder"] > s.n_steps // 2  # most IMU samples overtook their encoder reading
    if mode == "duplicate":
        assert fwc["imu_duplicate"] > 0
    if mode in ("foreign", "mixed"):
        assert to_device["foreign_added"] > 0 and r.host["unknown_frames"] > 0
