"""The firmware's fault bits (FW_ACK.faults, HIL's faults_seen) by name.

The names and bits are read from the firmware's own header,
firmware/src/app/fw_app.h (`#define FW_FAULT_<NAME> 0x....u`), the one place
they are defined; nothing here retypes them.  A mask is shown as hex with
its names: 0x0029 (IMU_GAP|IMU_TIMEOUT|ENCODER_JUMP).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

FIRMWARE_HEADER = Path(__file__).resolve().parents[2] / "firmware" / "src" / "app" / "fw_app.h"
_DEFINE = re.compile(r"^#define\s+FW_FAULT_([A-Z0-9_]+)\s+(0x[0-9A-Fa-f]+|\d+)u?\b", re.MULTILINE)


@functools.cache
def fault_bits(header: Path = FIRMWARE_HEADER) -> dict[str, int]:
    """{name: bit} of every FW_FAULT_* bit in the header, in bit order
    (FW_FAULT_COUNT, a count, is checked against them, not returned)."""
    text = header.read_text()
    found = {name: int(value, 0) for name, value in _DEFINE.findall(text)}
    count = found.pop("COUNT", None)
    bits = dict(sorted(found.items(), key=lambda kv: kv[1]))
    if count is not None and count != len(bits):
        raise ValueError(f"{header}: FW_FAULT_COUNT is {count} but {len(bits)} FW_FAULT_* bits are defined")
    for name, bit in bits.items():
        if bit <= 0 or bit & (bit - 1):
            raise ValueError(f"{header}: FW_FAULT_{name} = {bit:#x} is not a single bit")
    return bits


def fault_names(mask: int) -> list[str]:
    """The names of the bits set in mask; an unnamed bit as BIT<n>."""
    bits = fault_bits()
    names = [name for name, bit in bits.items() if mask & bit]
    rest = mask & ~sum(bits.values())
    names += [f"BIT{i}" for i in range(rest.bit_length()) if rest >> i & 1]
    return names


def describe_faults(mask: int) -> str:
    """'0x0029 (IMU_GAP|IMU_TIMEOUT|ENCODER_JUMP)', '0x0000 (none)'."""
    width = max(4, (max(fault_bits().values()).bit_length() + 3) // 4)
    names = fault_names(int(mask))
    return f"0x{int(mask):0{width}X} ({'|'.join(names) if names else 'none'})"
