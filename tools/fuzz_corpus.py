"""Writes the fuzz targets' seed corpus (tests/fuzz/corpus/<target>/) from the tests' own inputs.

    .venv/bin/python tools/fuzz_corpus.py        # rewrites tests/fuzz/corpus

Seeds are small and few: the cannelloni test vectors (tests/vectors), the
configuration `rins hil` writes for the paper's scheme 3 and the test
configuration lines, MAVLink parameter and command messages, a clean
lock-step run and a resting IMU, each in the input format of its target
(the record layouts are described at the top of each tests/fuzz/fuzz_*.c).
Run it again after changing a target's input format.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO / "tests" / "fuzz" / "corpus"


def vectors() -> list[tuple[str, bytes]]:
    data = json.loads((REPO / "tests" / "vectors" / "cannelloni_vectors.json").read_text())
    return [(v["name"], bytes.fromhex(v["hex"])) for v in data["valid"] + data["malformed"]]


def cannelloni() -> dict[str, bytes]:
    return dict(vectors())


def udp_receive() -> dict[str, bytes]:
    """[u16 length LE][u8 flags: 1 truncated, 2 foreign][bytes], several datagrams per seed."""
    vs = vectors()
    record = lambda b, flags=0: struct.pack("<HB", len(b), flags) + b  # noqa: E731
    seeds = {name: record(b) for name, b in vs[:8]}
    seeds["all_in_a_row"] = b"".join(record(b) for _, b in vs)
    seeds["foreign_and_truncated"] = record(vs[0][1], 2) + record(vs[1][1], 1) + record(vs[0][1])
    return seeds


def config() -> dict[str, bytes]:
    from rins.link.hil.config import firmware_config_text
    from rins.sim import scenario as sc

    s = sc.load(REPO / "scenarios" / "paper" / "scheme3.toml")
    lines = "  # a comment line\r\n\t\n rotation.dwell_s\t=  12.5 # s\nstep_s 0.01\ntelemetry.imu_hz = 2000\n"
    return {"scheme3": firmware_config_text(s, 0.0, 1.0).encode(), "test_lines": lines.encode(),
            "long_comment": b"#" + b"x" * 1100 + b"\nstep_s = 0.01\n"}


def mavlink() -> dict[str, bytes]:
    """Structured records: [u8 >= 64][kind][target sys][target comp][16-byte id] then the fields;
    raw: [u8 < 64][n][bytes]."""
    from pymavlink.dialects.v20 import common as mavlink2

    ident = lambda name: name.encode().ljust(16, b"\0")  # noqa: E731
    whole = bytes([0xFF, 63, 63, 63])  # no bit flipped; pieces of 64 bytes
    seeds = {
        # kind 85: PARAM_SET (85 % 5 == 0) of parameter 85 % 9 == 4, TEL_ATT_HZ, by its name (bit 0x10)
        "param_set_tel_att_hz": bytes([200, 85, 0, 0]) + ident("TEL_ATT_HZ") + struct.pack("<fB", 5.0, 9) + whole,
        "param_request_list": bytes([200, 2, 0, 0]) + bytes(16) + whole,
        "param_request_read": bytes([200, 1, 0, 0]) + bytes(16) + struct.pack("<h", 3) + whole,
        "command_rotation_stop": bytes([200, 3, 0, 0]) + bytes(16) + bytes([0, 0, 0]) + struct.pack("<ff", 0.0, 0.0)
        + whole,
    }
    link = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    packed = link.param_set_encode(1, 200, b"ROT_RATE_DPS", 3.0, 9).pack(link)
    seeds["raw_param_set"] = bytes([0, len(packed)]) + packed
    return seeds


def fw_app() -> dict[str, bytes]:
    """A clean lock-step run: per sample an encoder record (kind 3) and an IMU record (kind 0), then run end."""
    out = bytearray([0])  # the default gap bound
    for seq in range(1, 21):
        out += bytes([3, 1, 0]) + struct.pack("<IhB", (seq * 4473924) & 0xFFFFFFFF, 105, 0)
        # IMU: how=2 -> last + 1; status; dtheta_1 with its shift byte; dtheta_2, 3; dv_1; dv_2 with shift; dv_3
        out += bytes([0, 1, 2, 0]) + struct.pack("<iB", 0, 0) + struct.pack("<ii", 0, 0)
        out += struct.pack("<i", 0) + struct.pack("<IB", 0, 31) + struct.pack("<i", 0)
    out += bytes([7, 0])  # ack
    out += bytes([4, 0, 2, 1])  # run end after the last sample (how 1: the last seq itself)
    return {"clean_run": bytes(out)}


def nav() -> dict[str, bytes]:
    """[setup] then samples: [how][repeat] 6 counts (int32 with how bits 0, 1; doubles otherwise), encoder."""
    rest = struct.pack("<3i", 0, 0, 0) + struct.pack("<3i", 0, 97930000, 0) + struct.pack("<I", 0)
    seeds = {"rest_given": bytes([0]) + bytes([7, 63]) + rest,
             "rest_self_align": bytes([2]) + (bytes([7, 63]) + rest) * 2}
    doubles = struct.pack("<6d", 1.0, float("nan"), float("inf"), -1e300, 2.0**31, 5e-324) + struct.pack("<d", 7.0)
    seeds["odd_doubles"] = bytes([1]) + bytes([0, 3]) + doubles
    return seeds


def main() -> None:
    for target, make in (("cannelloni", cannelloni), ("udp_receive", udp_receive), ("config", config),
                         ("mavlink", mavlink), ("fw_app", fw_app), ("nav", nav)):
        folder = CORPUS / target
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.iterdir():
            old.unlink()
        for name, data in make().items():
            (folder / name).write_bytes(data)
        print(f"{folder.relative_to(REPO)}: {len(list(folder.iterdir()))} seeds")


if __name__ == "__main__":
    main()
