#!/usr/bin/env python3
"""mcu_map.py MAP — flash and RAM of the firmware image per module, from the
GNU ld map file (what --gc-sections kept, not the objects' sizes).

Prints one table (module, flash bytes, RAM bytes) and name=value lines:
mcu_<module>_flash_bytes, mcu_<module>_ram_bytes.  Modules: core, app,
dbc (cantools-generated), platform (firmware/src/platform/mps2), libc, libm,
libgcc, heap and stack (the linker script's reserved arena and stack), linker
(alignment fill).  Flash is
what the image loads (.isr_vector, .text, .rodata, .ARM.exidx and .data's
initial values); RAM is .data, .bss and the linker script's reserved heap and
stack.  Standard library only (runs before the venv exists).
"""

from __future__ import annotations

import re
import sys
from collections import defaultdict

FLASH_SECTIONS = {".isr_vector", ".text", ".ARM.exidx"}
RAM_SECTIONS = {".bss", ".heap", ".stack"}
BOTH = {".data"}  # initial values in flash, the variables in RAM


def module_of(path: str) -> str:
    if "/core/" in path:
        return "core"
    if "/app/" in path:
        return "app"
    if "/gen/" in path:
        return "dbc"
    if "/platform/" in path:
        return "platform"
    for lib in ("libc", "libm", "libgcc"):
        if re.search(rf"/{lib}(_nano)?\.a\(", path):
            return lib
    return "linker"


def parse(text: str) -> dict[str, dict[str, int]]:
    body = text.split("Linker script and memory map", 1)[1]
    sizes: dict[str, dict[str, int]] = defaultdict(lambda: {"flash": 0, "ram": 0})
    output = None
    pending = None  # an input section whose address and size are on the next line
    for line in body.splitlines():
        m = re.match(r"^(\.[\w.]+)\s+0x[0-9a-f]+\s+0x[0-9a-f]+", line)
        if m or re.match(r"^(\.[\w.]+)\s*$", line):
            output = line.split()[0]
            pending = None
            continue
        if re.match(r"^/DISCARD/", line):
            output = None
            continue
        m = re.match(r"^ (\S+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
        if m is None and pending is not None:
            m2 = re.match(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
            if m2:
                m = (pending, m2.group(1), m2.group(2), m2.group(3))
            pending = None
        elif m is not None:
            m = m.groups()
        else:
            m3 = re.match(r"^ (\.\S+)\s*$", line)
            pending = m3.group(1) if m3 else None
            m3 = re.match(r"^ \*fill\*\s+0x[0-9a-f]+\s+0x([0-9a-f]+)", line)
            if m3 and output is not None:
                owner = {".heap": "heap", ".stack": "stack"}.get(output, "linker")
                add(sizes, output, owner, int(m3.group(1), 16))
            continue
        _section, _address, size, path = m
        if output is None or int(_address, 16) == 0 and output not in (".isr_vector",):
            continue
        add(sizes, output, module_of(path), int(size, 16))
    return sizes


def add(sizes, output: str, module: str, n: int) -> None:
    if output in FLASH_SECTIONS or output in BOTH:
        sizes[module]["flash"] += n
    if output in RAM_SECTIONS or output in BOTH:
        sizes[module]["ram"] += n


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: mcu_map.py MAP", file=sys.stderr)
        return 2
    with open(sys.argv[1]) as f:
        text = f.read()
    sizes = parse(text)
    order = ["core", "app", "dbc", "platform", "libc", "libm", "libgcc", "heap", "stack", "linker"]
    print(f"{'module':<10} {'flash':>8} {'ram':>8}")
    for module in order:
        if module in sizes:
            print(f"{module:<10} {sizes[module]['flash']:>8} {sizes[module]['ram']:>8}")
    for module in order:
        if module in sizes:
            print(f"mcu_{module}_flash_bytes={sizes[module]['flash']}")
            print(f"mcu_{module}_ram_bytes={sizes[module]['ram']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
