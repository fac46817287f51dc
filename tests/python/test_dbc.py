"""Tests of the CAN contract: rins.link.dbc against cantools, and the firmware's
generated C code (cantools generate_c_source, via build/dbc-roundtrip)
against cantools.

Every message of firmware/can/rins.dbc is covered by iterating over the
database -- nothing here lists the messages -- so a message added to the DBC
is tested the moment it exists, and a disagreement between the firmware's
pack/unpack and the host's fails test_c_* below.

Raw values cover the full range of each signal's wire type (0, max, min for
signed, random values in between; doubles: signed zeros, subnormals, huge,
infinities, random bit patterns), not only the DBC's physical min/max, so
cantools is called with strict=False (no range check).  NaN is left out of
the value sets: its payload does not survive text (%.17g / strtod).
"""

from __future__ import annotations

import math
import random
import struct
import subprocess
from pathlib import Path
from typing import Any

import can
import cantools
import pytest

from rins.build_lock import run_make
from rins.link import dbc
from rins.link.dbc import FastCodec, MalformedFrame, UnknownFrame, UnsupportedMessage

REPO = Path(__file__).resolve().parents[2]
TOOL = REPO / "build" / "dbc-roundtrip"

DB = dbc.database()
CODEC = FastCodec(DB)
NAMES = [m.name for m in DB.messages]
SETS = 200  # random raw value sets per message
SEED = 20240611

SPECIAL_DOUBLES = (
    0.0, -0.0, 1.0, -1.0, 0.5, -2.5, math.pi, -10.0, 10.0, 1000.0, -1000.0,
    5e-324, -5e-324, 2.2250738585072014e-308, -2.2250738585072009e-308,
    1.7976931348623157e308, -1.7976931348623157e308, 1e300, -1e-300,
    math.inf, -math.inf, 0.1, 1 / 3,
)


# ------------------------------------------------------------------ helpers


def wire_type(sig: cantools.database.can.Signal) -> str:
    """'u32', 'i16', 'f64', ...: the raw type the DBC gives a signal."""
    kind = "f" if sig.is_float else ("i" if sig.is_signed else "u")
    return f"{kind}{sig.length}"


def random_raw(rng: random.Random, sig: cantools.database.can.Signal) -> int | float:
    n = sig.length
    if sig.is_float:
        if rng.random() < 0.3:
            return rng.choice(SPECIAL_DOUBLES if n == 64 else (0.0, -0.0, 1.0, -1.5, math.inf))
        while True:
            if n == 64:
                (v,) = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))
            else:
                (v,) = struct.unpack("<f", rng.getrandbits(32).to_bytes(4, "little"))
            if not math.isnan(v):
                return v
    if sig.is_signed:
        lo, hi = -(1 << (n - 1)), (1 << (n - 1)) - 1
        if rng.random() < 0.3:
            return rng.choice((lo, lo + 1, -1, 0, 1, hi - 1, hi))
        return rng.randint(lo, hi)
    hi = (1 << n) - 1
    if rng.random() < 0.3:
        return rng.choice((0, 1, hi - 1, hi))
    return rng.getrandbits(n)


def value_sets(name: str, count: int = SETS, seed: int = SEED) -> list[tuple[Any, ...]]:
    """Random raw value sets for a message; the first two are all-min and all-max."""
    msg = DB.get_message_by_name(name)
    rng = random.Random(f"{seed}:{name}")
    sets: list[tuple[Any, ...]] = []
    lows, highs = [], []
    for s in msg.signals:
        if s.is_float:
            lows.append(-1.7976931348623157e308)
            highs.append(1.7976931348623157e308)
        elif s.is_signed:
            lows.append(-(1 << (s.length - 1)))
            highs.append((1 << (s.length - 1)) - 1)
        else:
            lows.append(0)
            highs.append((1 << s.length) - 1)
    sets.append(tuple(lows))
    sets.append(tuple(highs))
    while len(sets) < count:
        sets.append(tuple(random_raw(rng, s) for s in msg.signals))
    return sets


def same(a: Any, b: Any) -> bool:
    """Exact equality, including type (int vs float) and the sign of zero."""
    return type(a) is type(b) and repr(a) == repr(b)


def same_values(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))


def cantools_raw(name: str, values: tuple[Any, ...]) -> bytes:
    msg = DB.get_message_by_name(name)
    raw = dict(zip((s.name for s in msg.signals), values))
    return bytes(DB.encode_message(name, raw, scaling=False, strict=False))


# --------------------------------------------------- (a) FastCodec vs cantools


def test_every_message_has_a_fast_path() -> None:
    assert NAMES, "the DBC defines no messages"
    assert list(CODEC.names()) == NAMES
    for msg in DB.messages:
        assert CODEC.frame_id(msg.name) == msg.frame_id
        assert CODEC.name(msg.frame_id) == msg.name
        assert CODEC.length(msg.name) == msg.length
        assert CODEC.is_fd(msg.name) is bool(msg.is_fd)
        assert CODEC.signal_names(msg.name) == tuple(s.name for s in msg.signals)
        assert struct.calcsize(CODEC.struct_format(msg.name)) == msg.length
    # The whole contract is CAN FD with standard ids.
    assert all(m.is_fd and not m.is_extended_frame for m in DB.messages)


@pytest.mark.parametrize("name", NAMES)
def test_pack_raw_matches_cantools(name: str) -> None:
    msg = DB.get_message_by_name(name)
    names = [s.name for s in msg.signals]
    for values in value_sets(name):
        ref = cantools_raw(name, values)
        ours = CODEC.pack_raw(name, *values)
        assert ours == ref, f"{name} {values}: {ours.hex()} != cantools {ref.hex()}"
        assert CODEC.pack_raw(msg.frame_id, *values) == ref
        # Raw round trips, both ways.
        assert same_values(CODEC.unpack_raw(msg.frame_id, ref), values)
        decoded_raw = DB.decode_message(msg.frame_id, ref, scaling=False, decode_choices=False)
        assert same_values(decoded_raw, dict(zip(names, values)))
        # Physical decode as cantools does it, and back.
        phys = DB.decode_message(msg.frame_id, ref, decode_choices=False)
        assert same_values(CODEC.decode(msg.frame_id, ref), phys)
        assert CODEC.encode(name, phys) == bytes(DB.encode_message(name, phys, strict=False))


@pytest.mark.parametrize("name", NAMES)
def test_unpack_of_random_bytes_matches_cantools(name: str) -> None:
    """Arbitrary payloads (pad bytes set, NaN patterns) decode like cantools."""
    msg = DB.get_message_by_name(name)
    rng = random.Random(f"{SEED}:bytes:{name}")
    for _ in range(50):
        data = rng.randbytes(msg.length)
        ours = CODEC.unpack_raw(msg.frame_id, data)
        ref = DB.decode_message(msg.frame_id, data, scaling=False, decode_choices=False)
        for v, (k, r) in zip(ours, ref.items(), strict=True):
            if isinstance(r, float) and math.isnan(r):
                assert isinstance(v, float) and math.isnan(v), k
            else:
                assert same(v, r), (k, v, r)
        # Repacking reproduces the bytes except for the pad bits cantools also drops.
        assert CODEC.pack_raw(name, *ours) == bytes(
            DB.encode_message(name, dict(ref), scaling=False, strict=False))


@pytest.mark.parametrize("name", NAMES)
def test_physical_encode_rounds_like_cantools(name: str) -> None:
    """Physical values off the raw grid (and on the half steps) round as cantools rounds."""
    msg = DB.get_message_by_name(name)
    rng = random.Random(f"{SEED}:phys:{name}")
    for _ in range(100):
        phys: dict[str, Any] = {}
        for s in msg.signals:
            if s.is_float:
                phys[s.name] = rng.uniform(-1e3, 1e3)
                continue
            lo = -(1 << (s.length - 1)) if s.is_signed else 0
            hi = lo + (1 << s.length) - 1
            k = rng.randint(lo + 1, hi - 1)
            frac = rng.choice((0.0, 0.5, -0.5, 0.25, 0.4999999, rng.random() - 0.5))
            phys[s.name] = (k + frac) * s.conversion.scale + s.conversion.offset
        assert CODEC.encode(name, phys) == bytes(DB.encode_message(name, phys, strict=False)), phys


# ------------------------------------------------------------------ (b) C code


@pytest.fixture(scope="module")
def tool() -> Path:
    """build/dbc-roundtrip, (re)built by make so it always matches the DBC."""
    r = run_make(REPO, "build/dbc-roundtrip", capture_output=True, text=True, timeout=300)
    if r.returncode != 0 or not TOOL.exists():
        pytest.fail(f"make -s build/dbc-roundtrip failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return TOOL


def run_tool(tool: Path, lines: list[str]) -> list[str]:
    r = subprocess.run([str(tool)], input="".join(line + "\n" for line in lines),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    return out


def fmt(v: int | float) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def parse(msg: cantools.database.can.Message, line: str) -> tuple[Any, ...]:
    tokens = line.split()
    assert len(tokens) == len(msg.signals), line
    return tuple(float(t) if s.is_float else int(t) for s, t in zip(msg.signals, tokens))


def test_c_tool_knows_exactly_the_dbc(tool: Path) -> None:
    """Same messages, same signals in the same order, same raw member types."""
    out = run_tool(tool, ["list"])
    assert out[-1] == "end"
    listed = {}
    for line in out[:-1]:
        name, *fields = line.split()
        listed[name] = [tuple(f.split(":")) for f in fields]
    assert set(listed) == set(NAMES)
    for msg in DB.messages:
        assert listed[msg.name] == [(s.name, wire_type(s)) for s in msg.signals], msg.name


def test_c_pack_and_unpack_match_cantools(tool: Path) -> None:
    lines: list[str] = []
    expect: list[tuple[str, Any, Any]] = []  # (kind, message, expected)
    for msg in DB.messages:
        for values in value_sets(msg.name, seed=SEED + 1):
            ref = cantools_raw(msg.name, values)
            lines.append(f"pack {msg.name} " + " ".join(fmt(v) for v in values))
            expect.append(("pack", msg, ref.hex()))
            lines.append(f"unpack {msg.name} {ref.hex()}")
            expect.append(("unpack", msg, values))
        rng = random.Random(f"{SEED}:c-bytes:{msg.name}")
        for _ in range(50):
            data = rng.randbytes(msg.length)
            lines.append(f"unpack {msg.name} {data.hex()}")
            ref_raw = DB.decode_message(msg.frame_id, data, scaling=False, decode_choices=False)
            expect.append(("unpack-bytes", msg, tuple(ref_raw.values())))
    out = run_tool(tool, lines)
    assert len(out) == len(lines)
    for line, answer, (kind, msg, expected) in zip(lines, out, expect):
        assert not answer.startswith("error"), f"{line!r} -> {answer!r}"
        if kind == "pack":
            assert answer == expected, f"C packs {line!r} to {answer}, cantools to {expected}"
        else:
            got = parse(msg, answer)
            for s, g, e in zip(msg.signals, got, expected):
                if isinstance(e, float) and math.isnan(e):
                    assert math.isnan(g), (line, s.name)
                else:
                    assert same(g, e), f"C unpacks {line!r} {s.name} to {g!r}, cantools to {e!r}"


def test_c_tool_reports_bad_input_and_goes_on(tool: Path) -> None:
    imu = DB.get_message_by_name("IMU_SAMPLE")
    good = "0100000000feffffff" + "00" * (imu.length - 9)
    n = len(imu.signals)
    bad = [
        "pack NO_SUCH_MESSAGE 1",
        "unpack NO_SUCH_MESSAGE 00",
        "pack IMU_SAMPLE " + " ".join(["1"] * (n - 1)),  # too few values
        "pack IMU_SAMPLE " + " ".join(["1"] * (n + 1)),  # too many values
        "pack IMU_SAMPLE 4294967296 " + " ".join(["0"] * (n - 1)),  # u32 overflow
        "pack IMU_SAMPLE -1 " + " ".join(["0"] * (n - 1)),  # negative unsigned
        "pack IMU_SAMPLE 1.5 " + " ".join(["0"] * (n - 1)),  # not an integer
        "unpack IMU_SAMPLE " + good[:-2],  # short
        "unpack IMU_SAMPLE " + good + "00",  # long
        "unpack IMU_SAMPLE " + good[:-1] + "g",  # not hex
        "frobnicate",
        "",
    ]
    out = run_tool(tool, [*bad, f"unpack IMU_SAMPLE {good}"])
    assert len(out) == len(bad) + 1
    for line, answer in zip(bad, out):
        assert answer.startswith("error "), f"{line!r} -> {answer!r}"
    assert out[-1] == "1 0 -2 " + " ".join(["0"] * (n - 3))


# ------------------------------------------------------ (c) hand-written frames


def test_imu_sample_by_hand() -> None:
    data = bytes.fromhex("01000000" "00" "feffffff") + bytes(23)
    assert len(data) == 32
    assert CODEC.decode(0x100, data) == {
        "seq": 1, "status": 0, "dtheta_1": -2, "dtheta_2": 0, "dtheta_3": 0,
        "dv_1": 0, "dv_2": 0, "dv_3": 0}
    assert CODEC.unpack_raw(0x100, data) == (1, 0, -2, 0, 0, 0, 0, 0)
    assert CODEC.pack_raw("IMU_SAMPLE", 1, 0, -2, 0, 0, 0, 0, 0) == data
    assert DB.decode_message(0x100, data) == CODEC.decode(0x100, data)

    data = bytes.fromhex("ffffffff" "03" "00000080" "ffffff7f" "01000000" "02000000" "03000000"
                         "04000000" "000000")
    assert CODEC.unpack_raw(0x100, data) == (0xFFFFFFFF, 3, -(2**31), 2**31 - 1, 1, 2, 3, 4)


def test_tt_encoder_by_hand() -> None:
    # seq 7, angle half a turn (2^31 counts), rate -1 count, status 1 (fault).
    data = bytes.fromhex("07000000" "00000080" "ffff" "01" "00")
    d = CODEC.decode(0x110, data)
    assert d == {"seq": 7, "angle": math.pi, "rate": -0.001, "status": 1}  # 1e-3 rad/s a count
    assert same_values(d, DB.decode_message(0x110, data))
    assert CODEC.unpack_raw(0x110, data) == (7, 2**31, -1, 1)
    assert CODEC.encode("TT_ENCODER", d) == data
    # Physical encode rounds half to even, as cantools does.
    scale = DB.get_message_by_name("TT_ENCODER").get_signal_by_name("angle").conversion.scale
    for counts in (2.5, 3.5, 2.4, 2.6):
        phys = {"seq": 0, "angle": counts * scale, "rate": 0.0, "status": 0}
        assert CODEC.encode("TT_ENCODER", phys) == bytes(DB.encode_message("TT_ENCODER", phys))


def test_tt_command_by_hand() -> None:
    # seq 5, mode 2 (position), rate -1.5 rad/s, angle 1000 rad.
    data = bytes.fromhex("05000000" "02" "000000" "000000000000f8bf" "0000000000408f40")
    assert CODEC.decode(0x200, data) == {"seq": 5, "mode": 2, "rate": -1.5, "angle": 1000.0}
    assert CODEC.pack_raw("TT_COMMAND", 5, 2, -1.5, 1000.0) == data
    assert CODEC.encode("TT_COMMAND", {"seq": 5, "mode": "position", "rate": -1.5, "angle": 1000}) == data
    assert DB.decode_message(0x200, data, decode_choices=False) == CODEC.decode(0x200, data)


def test_fw_ack_and_host_control_by_hand() -> None:
    data = bytes.fromhex("04030201" "0605" "ffff" "0807" "0000")
    assert CODEC.decode(0x300, data) == {"seq": 0x01020304, "health": 0x0506, "faults": 0xFFFF, "commands": 0x0708}
    data = bytes.fromhex("02" "000000" "e8030000")
    assert CODEC.decode(0x80, data) == {"command": 2, "last_seq": 1000}
    assert CODEC.encode("HOST_CONTROL", {"command": "run_end", "last_seq": 1000}) == data


def test_can_message_helper() -> None:
    data = CODEC.pack_raw("IMU_SAMPLE", 1, 0, -2, 0, 0, 0, 0, 0)
    for m in (dbc.message("IMU_SAMPLE", data), CODEC.message(0x100, data)):
        assert isinstance(m, can.Message)
        assert m.arbitration_id == 0x100
        assert m.is_fd and m.bitrate_switch and not m.is_extended_id
        assert not m.is_remote_frame and not m.error_state_indicator
        assert bytes(m.data) == data and m.dlc == 32
    assert dbc.codec() is dbc.codec()
    assert dbc.database() is DB


# ------------------------------------------------------------ (d) bad frames


def test_malformed_length() -> None:
    for msg in DB.messages:
        for n in (0, msg.length - 1, msg.length + 1, 64):
            data = bytes(n)
            with pytest.raises(MalformedFrame):
                CODEC.decode(msg.frame_id, data)
            with pytest.raises(MalformedFrame):
                CODEC.unpack_raw(msg.frame_id, data)
            with pytest.raises(MalformedFrame):
                CODEC.message(msg.name, data)
    assert issubclass(MalformedFrame, ValueError)


def test_unknown_id_and_name() -> None:
    known = {m.frame_id for m in DB.messages}
    for frame_id in (0, 0x7FF, 0x101, 0x1FFFFFFF):
        assert frame_id not in known
        with pytest.raises(UnknownFrame):
            CODEC.decode(frame_id, bytes(8))
        with pytest.raises(UnknownFrame):
            CODEC.unpack_raw(frame_id, bytes(32))
        with pytest.raises(UnknownFrame):
            CODEC.pack_raw(frame_id, 1)
    for name in ("NO_SUCH", "imu_sample"):
        with pytest.raises(UnknownFrame):
            CODEC.pack_raw(name, 1)
        with pytest.raises(UnknownFrame):
            CODEC.encode(name, {})
        with pytest.raises(UnknownFrame):
            CODEC.frame_id(name)
        with pytest.raises(UnknownFrame):
            dbc.message(name, bytes(8))
    assert issubclass(UnknownFrame, KeyError)


def test_bad_values() -> None:
    with pytest.raises(ValueError):
        CODEC.pack_raw("IMU_SAMPLE", 1, 0, -2)  # too few
    with pytest.raises(ValueError):
        CODEC.pack_raw("IMU_SAMPLE", 2**32, 0, 0, 0, 0, 0, 0, 0)  # u32 overflow
    with pytest.raises(ValueError):
        CODEC.pack_raw("IMU_SAMPLE", 1, 0, 2**31, 0, 0, 0, 0, 0)  # i32 overflow
    with pytest.raises(ValueError):
        CODEC.encode("FW_ACK", {"seq": 1, "health": 0})  # missing signal
    with pytest.raises(ValueError):
        CODEC.encode("FW_ACK", {"seq": 1, "health": 0, "faults": 0, "extra": 1})
    with pytest.raises(ValueError):
        CODEC.encode("TT_COMMAND", {"seq": 1, "mode": "sideways", "rate": 0.0, "angle": 0.0})


# ----------------------------------------- the layout rule on other databases

SYNTHETIC_DBC = """VERSION ""
BS_:
BU_: A
BO_ 16 GAPS: 24 A
 SG_ f32 : 32|32@1- (1,0) [0|0] "" A
 SG_ u8 : 8|8@1+ (1,0) [0|255] "" A
 SG_ i64 : 128|64@1- (1,0) [0|0] "" A
 SG_ s16 : 80|16@1- (0.5,-3) [0|0] "" A
 SG_ u16s : 64|16@1+ (2,1) [0|0] "" A
SIG_VALTYPE_ 16 f32 : 1;
"""


@pytest.mark.parametrize("sort", [True, False])
def test_layout_rule_gaps_order_and_float32(sort: bool) -> None:
    """Gaps, a tail pad, float32, scaled signals and (unsorted) signal order.

    cantools' own codec needs the signals sorted by start bit (its default),
    so the reference is always the sorted database; with sort=False the
    FastCodec under test sees the signals in file order.
    """
    ref_db = cantools.database.load_string(SYNTHETIC_DBC, database_format="dbc")
    kwargs = {} if sort else {"sort_signals": None}
    db = cantools.database.load_string(SYNTHETIC_DBC, database_format="dbc", **kwargs)
    codec = FastCodec(db)
    msg = db.get_message_by_name("GAPS")
    names = [s.name for s in msg.signals]
    assert (names == ["u8", "f32", "u16s", "s16", "i64"]) is sort
    assert codec.signal_names("GAPS") == tuple(names)
    assert codec.struct_format("GAPS") == "<1xB2xfHh4xq"
    rng = random.Random(SEED)
    for _ in range(200):
        values = tuple(random_raw(rng, s) for s in msg.signals)
        raw = dict(zip(names, values))
        ref = bytes(ref_db.encode_message("GAPS", raw, scaling=False, strict=False))
        assert codec.pack_raw("GAPS", *values) == ref
        assert same_values(codec.unpack_raw(16, ref), values)
        phys = ref_db.decode_message(16, ref)
        assert same_values(codec.decode(16, ref), {n: phys[n] for n in names})
        assert codec.encode("GAPS", phys) == bytes(ref_db.encode_message("GAPS", phys, strict=False))


@pytest.mark.parametrize(("signal", "reason"), [
    ("SG_ x : 7|16@0+ (1,0) [0|0] \"\" A", "byte order"),
    ("SG_ x : 4|8@1+ (1,0) [0|0] \"\" A", "byte-aligned"),
    ("SG_ x : 0|12@1+ (1,0) [0|0] \"\" A", "12 bits"),
    ("SG_ x : 0|24@1- (1,0) [0|0] \"\" A", "24 bits"),
    ("SG_ m M : 0|8@1+ (1,0) [0|0] \"\" A\n SG_ x m1 : 8|8@1+ (1,0) [0|0] \"\" A", "multiplex"),
])
def test_layout_rule_refuses_what_it_cannot_express(signal: str, reason: str) -> None:
    text = f'VERSION ""\nBS_:\nBU_: A\nBO_ 16 BAD: 8 A\n {signal}\n'
    db = cantools.database.load_string(text, database_format="dbc")
    with pytest.raises(UnsupportedMessage, match=reason):
        FastCodec(db)
