"""Tests of rins.link.cannelloni: the codec against hand-written vectors, and
the python-can bus over 127.0.0.1 (ephemeral ports only).

The expected bytes come from tests/vectors/cannelloni_vectors.json, written
by hand from cannelloni's format description (shared with the C tests), plus
one literal inline so that a broken vector file cannot hide a codec bug.
"""

from __future__ import annotations

import json
import logging
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest

from rins.link import cannelloni as cn
from rins.link.cannelloni import (
    CannelloniBus,
    CannelloniFormatError,
    decode_datagram,
    encode_datagram,
    pack_frames,
)

VECTORS_PATH = Path(__file__).resolve().parents[1] / "vectors" / "cannelloni_vectors.json"
VECTORS: dict[str, Any] = json.loads(VECTORS_PATH.read_text())
VALID = {v["name"]: v for v in VECTORS["valid"]}
MALFORMED = {v["name"]: v for v in VECTORS["malformed"]}

TIMEOUT = 5.0  # generous: only ever reached when a test is failing

# The brief's example, typed in by hand: classic 0x123 [01 02]; FD 29-bit
# 0x1ABCDEF with BRS and 12 bytes 00..0b; RTR 0x7FF DLC 5; seq 7.
BRIEF_DATAGRAM = (
    b"\x02\x00\x07\x00\x03"
    b"\x00\x00\x01\x23\x02\x01\x02"
    b"\x81\xab\xcd\xef\x8c\x01\x00\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b"
    b"\x40\x00\x07\xff\x05"
)


def brief_messages() -> list[can.Message]:
    return [
        can.Message(arbitration_id=0x123, is_extended_id=False, data=[1, 2]),
        can.Message(arbitration_id=0x1ABCDEF, is_extended_id=True, is_fd=True, bitrate_switch=True, data=range(12)),
        can.Message(arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True, dlc=5),
    ]


def same(a: can.Message, b: can.Message) -> bool:
    """Equal as CAN frames (ignoring timestamp, channel, direction)."""
    return a.equals(b, timestamp_delta=None, check_channel=False, check_direction=False)


def vector_bytes(vector: dict[str, Any]) -> bytes:
    return bytes.fromhex(vector["hex"])


def message_from_fields(f: dict[str, Any]) -> can.Message:
    return can.Message(
        arbitration_id=int(f["id"], 16),
        is_extended_id=f["extended"],
        is_remote_frame=f["rtr"],
        is_error_frame=f["error"],
        is_fd=f["fd"],
        bitrate_switch=f["brs"],
        error_state_indicator=f["esi"],
        dlc=f["len"],
        data=bytes.fromhex(f["data"]),
    )


# ---------------------------------------------------------------------------
# codec
# ---------------------------------------------------------------------------


def test_brief_example_inline_literal() -> None:
    assert encode_datagram(7, brief_messages()) == BRIEF_DATAGRAM
    seq, msgs = decode_datagram(BRIEF_DATAGRAM)
    assert seq == 7
    assert len(msgs) == 3
    assert all(same(a, b) for a, b in zip(msgs, brief_messages(), strict=True))
    fd = msgs[1]
    assert fd.is_fd and fd.bitrate_switch and not fd.error_state_indicator and fd.dlc == 12
    rtr = msgs[2]
    assert rtr.is_remote_frame and rtr.dlc == 5 and rtr.data == bytearray()


def test_vector_file_agrees_with_inline_literal() -> None:
    assert vector_bytes(VALID["classic_fd_rtr_seq7"]) == BRIEF_DATAGRAM


@pytest.mark.parametrize("name", sorted(VALID))
def test_vector_fields_self_consistent(name: str) -> None:
    """The raw can_id / fd_flags in the file agree with the decoded booleans
    (guards against typos in the hand-written file)."""
    for f in VALID[name]["frames"]:
        can_id = int(f["can_id"], 16)
        assert bool(can_id & cn.CAN_EFF_FLAG) == f["extended"]
        assert bool(can_id & cn.CAN_RTR_FLAG) == f["rtr"]
        assert bool(can_id & cn.CAN_ERR_FLAG) == f["error"]
        assert can_id & cn.CAN_EFF_MASK == int(f["id"], 16)
        assert bool(f["fd_flags"] & cn.CANFD_BRS) == f["brs"]
        assert bool(f["fd_flags"] & cn.CANFD_ESI) == f["esi"]
        assert len(bytes.fromhex(f["data"])) == (0 if f["rtr"] else f["len"])


@pytest.mark.parametrize("name", sorted(VALID))
def test_decode_valid_vectors(name: str) -> None:
    vector = VALID[name]
    seq, msgs = decode_datagram(vector_bytes(vector), timestamp=12.5, channel="cannelloni:1")
    assert seq == vector["seq"]
    assert len(msgs) == len(vector["frames"])
    for msg, f in zip(msgs, vector["frames"], strict=True):
        assert same(msg, message_from_fields(f)), (msg, f)
        assert msg.dlc == f["len"]
        assert msg.timestamp == 12.5 and msg.channel == "cannelloni:1" and msg.is_rx


@pytest.mark.parametrize("name", sorted(n for n, v in VALID.items() if v["canonical"]))
def test_encode_canonical_vectors(name: str) -> None:
    vector = VALID[name]
    msgs = [message_from_fields(f) for f in vector["frames"]]
    assert encode_datagram(vector["seq"], msgs) == vector_bytes(vector)


@pytest.mark.parametrize("name", sorted(VALID))
def test_round_trip(name: str) -> None:
    vector = VALID[name]
    seq, msgs = decode_datagram(vector_bytes(vector))
    if not msgs:
        return  # count=0: nothing to re-encode (and the encoder refuses it)
    seq2, msgs2 = decode_datagram(encode_datagram(seq, msgs))
    assert seq2 == seq
    assert all(same(a, b) for a, b in zip(msgs, msgs2, strict=True))


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_decode_malformed_vectors(name: str) -> None:
    vector = MALFORMED[name]
    with pytest.raises(CannelloniFormatError) as info:
        decode_datagram(vector_bytes(vector))
    exc = info.value
    assert isinstance(exc, ValueError)
    assert exc.kind == vector["kind"]
    assert vector["reason_contains"] in str(exc)
    assert exc.frame_index == vector["frame_index"]
    assert len(exc.partial) == vector["partial_frames"]
    assert exc.seq == vector["seq"]


def test_fdf_flag_accepted_inline() -> None:
    _, [msg] = decode_datagram(b"\x02\x00\x01\x00\x01\x00\x00\x02\x00\x82\x05\xaa\xbb")
    assert msg.is_fd and msg.bitrate_switch and not msg.error_state_indicator
    assert msg.data == bytearray(b"\xaa\xbb")


def test_partial_frames_before_error_are_usable() -> None:
    exc = pytest.raises(
        CannelloniFormatError, decode_datagram, vector_bytes(MALFORMED["second_frame_bad_length"])
    ).value
    [first] = exc.partial
    assert first.arbitration_id == 0x123 and first.data == bytearray(b"\x01\x02")


@pytest.mark.parametrize(
    ("msg", "kind"),
    [
        (can.Message(arbitration_id=1, is_extended_id=False, is_fd=True, data=bytes(10)), "bad_length"),
        (can.Message(arbitration_id=1, is_extended_id=False, is_fd=True, data=bytes(65)), "bad_length"),
        (can.Message(arbitration_id=1, is_extended_id=False, data=bytes(9)), "bad_length"),
        (can.Message(arbitration_id=1, is_extended_id=False, is_remote_frame=True, dlc=9), "bad_length"),
        (can.Message(arbitration_id=0x800, is_extended_id=False), "bad_id"),
        (can.Message(arbitration_id=0x20000000, is_extended_id=True), "bad_id"),
        (can.Message(arbitration_id=1, is_fd=True, is_remote_frame=True), "fd_rtr"),
    ],
)
def test_encode_rejects_unencodable(msg: can.Message, kind: str) -> None:
    with pytest.raises(CannelloniFormatError) as info:
        encode_datagram(0, [msg])
    assert info.value.kind == kind


def test_encode_rejects_empty_oversize_and_bad_seq() -> None:
    assert pytest.raises(CannelloniFormatError, encode_datagram, 0, []).value.kind == "empty"
    big = [can.Message(arbitration_id=1, is_fd=True, data=bytes(64))] * 21  # 5 + 21*70 = 1475
    assert pytest.raises(CannelloniFormatError, encode_datagram, 0, big).value.kind == "too_large"
    one = [can.Message(arbitration_id=1, data=b"")]
    assert pytest.raises(CannelloniFormatError, encode_datagram, 256, one).value.kind == "bad_seq"
    assert pytest.raises(CannelloniFormatError, encode_datagram, -1, one).value.kind == "bad_seq"


def test_classic_payload_length_is_len_data_not_dlc() -> None:
    msg = can.Message(arbitration_id=0x10, is_extended_id=False, data=b"\xaa", dlc=8)
    assert encode_datagram(0, [msg]) == b"\x02\x00\x00\x00\x01\x00\x00\x00\x10\x01\xaa"


def test_pack_frames_exact_fit_1472() -> None:
    # 20 x FD64 (70 B) + 1 x FD48 (54 B) + 1 x classic 8 (13 B) = 1467 B + 5 B header = 1472
    fd64 = can.Message(arbitration_id=0x64, is_extended_id=False, is_fd=True, data=bytes(64))
    fd48 = can.Message(arbitration_id=0x48, is_extended_id=False, is_fd=True, data=bytes(48))
    c8 = can.Message(arbitration_id=0x8, is_extended_id=False, data=bytes(8))
    msgs = [fd64] * 20 + [fd48, c8]
    [datagram] = pack_frames(msgs, 3)
    assert len(datagram) == cn.MAX_DATAGRAM == 1472
    assert datagram[:5] == b"\x02\x00\x03\x00\x16"
    c0 = can.Message(arbitration_id=0, is_extended_id=False, data=b"")
    first, second = pack_frames([*msgs, c0], 3)
    assert first == datagram
    assert second == b"\x02\x00\x04\x00\x01\x00\x00\x00\x00\x00"


def test_pack_frames_many_in_order_with_seq_wrap() -> None:
    msgs = [
        can.Message(
            arbitration_id=i, is_extended_id=True, is_fd=True, bitrate_switch=i % 2 == 0, data=bytes([i % 256]) * 32
        )
        for i in range(500)
    ]
    datagrams = pack_frames(msgs, 250)
    # 38-byte frames, 38 fit in 1467 bytes -> ceil(500 / 38) = 14 datagrams
    assert len(datagrams) == 14
    assert all(len(d) <= cn.MAX_DATAGRAM for d in datagrams)
    decoded: list[can.Message] = []
    seqs = []
    for datagram in datagrams:
        seq, part = decode_datagram(datagram)
        seqs.append(seq)
        decoded.extend(part)
    assert seqs == [(250 + i) % 256 for i in range(14)]
    assert len(decoded) == 500 and all(same(a, b) for a, b in zip(decoded, msgs, strict=True))
    assert pack_frames([], 0) == []


# ---------------------------------------------------------------------------
# addresses
# ---------------------------------------------------------------------------


def test_parse_channel_forms() -> None:
    assert cn.parse_channel("20001:20000", None) == (("127.0.0.1", 20001), ("127.0.0.1", 20000))
    assert cn.parse_channel("127.0.0.1:0", "127.0.0.1:9") == (("127.0.0.1", 0), ("127.0.0.1", 9))
    assert cn.parse_channel("[::1]:5", 6) == (("::1", 5), ("::1", 6))
    assert cn.parse_channel(7, "20000") == (("127.0.0.1", 7), ("127.0.0.1", 20000))
    assert cn.parse_channel("127.0.0.1:1", None) == (("127.0.0.1", 1), None)
    for bad in ("nonsense", "::1:5", "127.0.0.1:70000", "127.0.0.1:x"):
        with pytest.raises(ValueError):
            cn.parse_channel(bad, None)
    with pytest.raises(ValueError, match="already names the remote"):
        cn.parse_channel("1:2", "127.0.0.1:3")


@pytest.mark.parametrize("channel", ["0.0.0.0:0", "192.0.2.1:0", "example.com:0"])
def test_non_loopback_refused(channel: str) -> None:
    with pytest.raises(ValueError, match="allow_non_loopback"):
        CannelloniBus(channel, remote="127.0.0.1:9")


def test_non_loopback_remote_refused() -> None:
    with pytest.raises(ValueError, match="allow_non_loopback"):
        CannelloniBus("127.0.0.1:0", remote="192.0.2.1:9")


# ---------------------------------------------------------------------------
# bus over 127.0.0.1
# ---------------------------------------------------------------------------


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def make_pair(fd: bool = True, fd_b: bool | None = None) -> tuple[CannelloniBus, CannelloniBus]:
    """Two buses sending to each other, on ephemeral ports.

    A binds port 0 first; B needs a port known before A is created, so it
    is reserved and released -- retried in the unlikely case it was taken.
    """
    for _ in range(5):
        port_b = free_udp_port()
        a = CannelloniBus("127.0.0.1:0", remote=f"127.0.0.1:{port_b}", fd=fd)
        try:
            b = CannelloniBus(
                f"127.0.0.1:{port_b}", remote=f"127.0.0.1:{a.local_port}", fd=fd if fd_b is None else fd_b
            )
        except can.CanInitializationError:
            a.shutdown()
            continue
        return a, b
    raise RuntimeError("could not find two free UDP ports")


@pytest.fixture
def pair() -> Iterator[tuple[CannelloniBus, CannelloniBus]]:
    a, b = make_pair()
    yield a, b
    a.shutdown()
    b.shutdown()


@pytest.fixture
def raw() -> Iterator[socket.socket]:
    """A plain UDP socket on 127.0.0.1 to inject hand-made datagrams."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    yield s
    s.close()


def recv_all(bus: can.BusABC, n: int, timeout: float = TIMEOUT) -> list[can.Message]:
    got: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        msg = bus.recv(timeout=max(0.0, deadline - time.monotonic()))
        if msg is not None:
            got.append(msg)
    return got


def test_bus_send_recv_both_ways(pair: tuple[CannelloniBus, CannelloniBus]) -> None:
    a, b = pair
    before = time.time()
    for msg in brief_messages():
        a.send(msg)
    got = recv_all(b, 3)
    assert len(got) == 3 and all(same(x, y) for x, y in zip(got, brief_messages(), strict=True))
    for msg in got:
        assert msg.is_rx
        assert msg.channel == f"cannelloni:{b.local_port}" and not re.search(r"\s", msg.channel)
        assert before - 1.0 <= msg.timestamp <= time.time() + 1.0
    b.send(can.Message(arbitration_id=0x42, is_extended_id=False, data=b"\x42"))
    reply = a.recv(TIMEOUT)
    assert reply is not None and reply.arbitration_id == 0x42
    assert a.stats.datagrams_tx == 3 and a.stats.frames_tx == 3
    assert b.stats.datagrams_rx == 3 and b.stats.frames_rx == 3
    assert b.stats.malformed_rx == 0 and b.stats.seq_gaps_rx == 0


def test_stats_fields() -> None:
    import dataclasses

    names = {f.name for f in dataclasses.fields(cn.CannelloniStats)}
    required = {"datagrams_rx", "frames_rx", "datagrams_tx", "frames_tx", "malformed_rx", "seq_gaps_rx"}
    assert required | {"dropped_fd_rx", "last_error"} <= names
    assert cn.CannelloniStats().last_error == ""


def test_send_batch_with_invalid_message_sends_nothing(pair: tuple[CannelloniBus, CannelloniBus]) -> None:
    a, b = pair
    good = can.Message(arbitration_id=1, is_extended_id=False, data=b"\x01")
    bad = can.Message(arbitration_id=2, is_extended_id=False, data=bytes(9))
    a.send(good)
    assert b.recv(TIMEOUT) is not None
    with pytest.raises(CannelloniFormatError):
        a.send_batch([good, bad])
    with pytest.raises(CannelloniFormatError):
        a.send(bad)
    assert a.stats.datagrams_tx == 1 and b.recv(0.05) is None
    a.send(good)  # the failed sends used up no sequence number
    assert b.recv(TIMEOUT) is not None and b.stats.seq_gaps_rx == 0


def test_bus_properties(pair: tuple[CannelloniBus, CannelloniBus]) -> None:
    a, b = pair
    assert a.protocol == can.CanProtocol.CAN_FD
    assert a.local_port > 0
    assert isinstance(a.fileno(), int) and a.fileno() >= 0
    assert str(a.local_port) in a.channel_info and str(b.local_port) in a.channel_info
    assert CannelloniBus._detect_available_configs() == []
    assert a.recv(0) is None  # nothing there, returns at once
    assert a.recv(0.05) is None


def test_multi_frame_datagram_yields_frames_in_order(
    pair: tuple[CannelloniBus, CannelloniBus], raw: socket.socket
) -> None:
    a, b = pair
    n = a.send_batch(brief_messages())
    assert n == 1
    got = recv_all(b, 3)
    assert len(got) == 3 and all(same(x, y) for x, y in zip(got, brief_messages(), strict=True))
    assert b.stats.datagrams_rx == 1 and b.stats.frames_rx == 3


def test_batch_of_500_fd_frames_complete_and_in_order(pair: tuple[CannelloniBus, CannelloniBus]) -> None:
    a, b = pair
    msgs = [
        can.Message(
            arbitration_id=i, is_extended_id=True, is_fd=True, bitrate_switch=True, data=i.to_bytes(2, "big") * 16
        )
        for i in range(500)
    ]
    got: list[can.Message] = []
    reader = threading.Thread(target=lambda: got.extend(recv_all(b, 500)))
    reader.start()
    datagrams = a.send_batch(msgs)
    reader.join(TIMEOUT + 1.0)
    assert not reader.is_alive()
    assert len(got) == 500
    assert [m.arbitration_id for m in got] == list(range(500))
    assert all(same(x, y) for x, y in zip(got, msgs, strict=True))
    assert a.stats.datagrams_tx == datagrams and a.stats.frames_tx == 500
    assert b.stats.seq_gaps_rx == 0 and b.stats.malformed_rx == 0


def test_malformed_datagram_counted_and_next_frame_arrives(
    pair: tuple[CannelloniBus, CannelloniBus], raw: socket.socket, caplog: pytest.LogCaptureFixture
) -> None:
    a, b = pair
    with caplog.at_level(logging.WARNING, logger="rins.link.cannelloni"):
        raw.sendto(b"\x03\x00\x07\x00\x01\x00\x00\x01\x23\x02\x01\x02", ("127.0.0.1", b.local_port))
        raw.sendto(b"\x03\x00\x08\x00\x01\x00\x00\x01\x23\x02\x01\x02", ("127.0.0.1", b.local_port))
        raw.sendto(b"\x02\x00", ("127.0.0.1", b.local_port))
        a.send(can.Message(arbitration_id=0x321, is_extended_id=False, data=b"\x09"))
        msg = b.recv(TIMEOUT)
    assert msg is not None and msg.arbitration_id == 0x321 and msg.data == bytearray(b"\x09")
    assert b.stats.malformed_rx == 3
    assert b.stats.datagrams_rx == 4
    assert "truncated header" in b.stats.last_error
    warnings = [r.getMessage() for r in caplog.records]
    assert sum("wrong version" in w for w in warnings) == 1  # once per kind
    assert sum("truncated header" in w for w in warnings) == 1


def test_truncated_datagram_keeps_frames_before_the_bad_one(
    pair: tuple[CannelloniBus, CannelloniBus], raw: socket.socket
) -> None:
    _, b = pair
    raw.sendto(vector_bytes(MALFORMED["count_exceeds_frames"]), ("127.0.0.1", b.local_port))
    msg = b.recv(TIMEOUT)
    assert msg is not None and msg.arbitration_id == 0x123
    assert b.stats.malformed_rx == 1 and b.stats.frames_rx == 1


def test_empty_datagram_ignored_and_trailing_bytes_ok(
    pair: tuple[CannelloniBus, CannelloniBus], raw: socket.socket
) -> None:
    _, b = pair
    raw.sendto(b"\x02\x00\x00\x00\x00", ("127.0.0.1", b.local_port))
    raw.sendto(b"\x02\x00\x01\x00\x01\x00\x00\x01\x23\x02\x01\x02\xde\xad", ("127.0.0.1", b.local_port))
    msg = b.recv(TIMEOUT)
    assert msg is not None and msg.arbitration_id == 0x123
    assert b.stats.empty_rx == 1 and b.stats.malformed_rx == 0 and b.stats.frames_rx == 1


def test_sequence_wrap_is_not_a_gap(pair: tuple[CannelloniBus, CannelloniBus], raw: socket.socket) -> None:
    _, b = pair
    frame = b"\x00\x00\x01\x23\x02\x01\x02"
    for seq in (254, 255, 0, 1):
        raw.sendto(bytes([2, 0, seq, 0, 1]) + frame, ("127.0.0.1", b.local_port))
    assert len(recv_all(b, 4)) == 4
    assert b.stats.seq_gaps_rx == 0
    raw.sendto(bytes([2, 0, 3, 0, 1]) + frame, ("127.0.0.1", b.local_port))  # 2 lost
    assert b.recv(TIMEOUT) is not None
    assert b.stats.seq_gaps_rx == 1
    assert "1 -> 3" in b.stats.last_error


def test_bus_own_sequence_wraps_without_gaps(pair: tuple[CannelloniBus, CannelloniBus]) -> None:
    a, b = pair
    msg = can.Message(arbitration_id=0x1, is_extended_id=False, data=b"\x01")
    got: list[can.Message] = []
    reader = threading.Thread(target=lambda: got.extend(recv_all(b, 300)))
    reader.start()
    for _ in range(300):
        a.send(msg)
    reader.join(TIMEOUT + 1.0)
    assert len(got) == 300
    assert b.stats.datagrams_rx == 300 and b.stats.seq_gaps_rx == 0


def test_classic_bus_refuses_and_drops_fd() -> None:
    a, b = make_pair(fd=True, fd_b=False)
    try:
        assert b.protocol == can.CanProtocol.CAN_20
        with pytest.raises(can.CanOperationError):
            b.send(can.Message(arbitration_id=1, is_fd=True, data=b"\x01"))
        a.send(can.Message(arbitration_id=0x10, is_extended_id=False, is_fd=True, data=b"\x01"))
        a.send(can.Message(arbitration_id=0x11, is_extended_id=False, data=b"\x02"))
        msg = b.recv(TIMEOUT)
        assert msg is not None and msg.arbitration_id == 0x11 and not msg.is_fd
        assert b.stats.dropped_fd_rx == 1 and b.stats.frames_rx == 1
    finally:
        a.shutdown()
        b.shutdown()


def test_receive_only_bus_cannot_send() -> None:
    with CannelloniBus("127.0.0.1:0", fd=True) as bus:
        assert "receive only" in bus.channel_info
        with pytest.raises(can.CanOperationError, match="remote"):
            bus.send(can.Message(arbitration_id=1))


def test_software_filters_apply(pair: tuple[CannelloniBus, CannelloniBus]) -> None:
    a, b = pair
    b.set_filters([{"can_id": 0x200, "can_mask": 0x7FF, "extended": False}])
    a.send(can.Message(arbitration_id=0x100, is_extended_id=False))
    a.send(can.Message(arbitration_id=0x200, is_extended_id=False))
    msg = b.recv(TIMEOUT)
    assert msg is not None and msg.arbitration_id == 0x200


def test_shutdown_twice_and_recv_after_shutdown() -> None:
    bus = CannelloniBus("127.0.0.1:0", remote="127.0.0.1:9")
    bus.shutdown()
    bus.shutdown()
    with pytest.raises(can.CanOperationError):
        bus.recv(0)


def test_ipv6_loopback() -> None:
    try:
        probe = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        probe.bind(("::1", 0))
        probe.close()
    except OSError:
        pytest.skip("no IPv6 loopback")
    with (
        CannelloniBus("[::1]:0", fd=True) as rx,
        CannelloniBus("[::1]:0", remote=f"[::1]:{rx.local_port}", fd=True) as tx,
    ):
        tx.send(can.Message(arbitration_id=0x5, is_fd=True, data=bytes(12)))
        msg = rx.recv(TIMEOUT)
        assert msg is not None and msg.arbitration_id == 0x5 and msg.dlc == 12


def test_entry_point_resolves_can_bus() -> None:
    from importlib.metadata import entry_points

    [ep] = [e for e in entry_points(group="can.interface") if e.name == "cannelloni"]
    assert ep.load() is CannelloniBus
    port = free_udp_port()
    # the extra kwargs are what python-can's CLI adds
    bus = can.Bus(
        interface="cannelloni",
        channel="127.0.0.1:0",
        remote=f"127.0.0.1:{port}",
        fd=True,
        single_handle=True,
        bitrate=500000,
        data_bitrate=2000000,
    )
    try:
        assert isinstance(bus, CannelloniBus)
        assert bus.protocol == can.CanProtocol.CAN_FD
    finally:
        bus.shutdown()
    with can.Bus(interface="cannelloni", channel=f"0:{port}") as compact:
        assert isinstance(compact, CannelloniBus) and compact.protocol == can.CanProtocol.CAN_20


# ---------------------------------------------------------------------------
# python -m can.logger as a subprocess
# ---------------------------------------------------------------------------


def read_until(proc: subprocess.Popen[bytes], pattern: str, timeout: float) -> str:
    """The child's stdout up to and including a line matching ``pattern``.

    Reads the raw pipe (os.read), not proc.stdout.readline(): a buffered
    reader may swallow several lines at once, after which select() on the
    pipe no longer reports them.
    """
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    deadline = time.monotonic() + timeout
    text = ""
    while time.monotonic() < deadline:
        for line in text.splitlines(keepends=True):
            if line.endswith("\n") and re.search(pattern, line):
                return text
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            break
        chunk = os.read(fd, 4096)
        if not chunk:
            break
        text += chunk.decode(errors="replace")
    raise AssertionError(f"no line matching {pattern!r} from can.logger; got {text!r}")


def wait_udp_rx_drained(port: int, timeout: float) -> None:
    """Wait until the socket bound to 127.0.0.1:port has nothing unread.

    SIGINT makes can.logger close its bus, losing datagrams still queued in
    the kernel; /proc/net/udp shows the queue.  Without /proc, wait a bit.
    """
    proc_udp = Path("/proc/net/udp")
    if not proc_udp.exists():
        time.sleep(0.5)
        return
    suffix = f":{port:04X}"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in proc_udp.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[1].endswith(suffix) and int(fields[4].split(":")[1], 16) == 0:
                return
        time.sleep(0.01)
    raise AssertionError(f"can.logger did not drain UDP port {port}")


def test_can_logger_subprocess(tmp_path: Path) -> None:
    log_path = tmp_path / "x.log"
    peer = free_udp_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "can.logger", "-i", "cannelloni", "-c", f"0:{peer}", "--fd", "-f", str(log_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        # a shell without job control starts background children with SIGINT
        # ignored, and Python then installs no KeyboardInterrupt handler
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        banner = read_until(proc, r"Can Logger", 20.0)
        found = re.search(r"cannelloni UDP 127\.0\.0\.1:(\d+) ->", banner)
        assert found, banner
        port = int(found.group(1))
        sent = [
            can.Message(arbitration_id=0x123, is_extended_id=False, data=[1, 2]),
            can.Message(arbitration_id=0x1ABCDEF, is_fd=True, bitrate_switch=True, data=range(12)),
            can.Message(arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True),  # .log keeps no RTR DLC
            can.Message(
                arbitration_id=0x10, is_extended_id=False, is_fd=True, error_state_indicator=True, data=bytes(64)
            ),
        ]
        with CannelloniBus(f"127.0.0.1:{peer}", remote=f"127.0.0.1:{port}", fd=True) as bus:
            for msg in sent:
                bus.send(msg)
            wait_udp_rx_drained(port, TIMEOUT)
            time.sleep(0.05)  # from recvfrom() to the writer is a few microseconds
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=10)
        assert proc.returncode == 0, stderr.decode(errors="replace")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    got = list(can.LogReader(str(log_path)))
    assert len(got) == len(sent), log_path.read_text()
    assert all(same(x, y) for x, y in zip(got, sent, strict=True)), log_path.read_text()
    assert got[0].channel == f"cannelloni:{port}"
