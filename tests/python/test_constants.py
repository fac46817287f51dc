"""Constants once: the DBC's value tables are what the C side compiles
(cantools' generated *_CHOICE macros) and what the Python side uses; every
ctypes mirror has its C struct's size; one pi in the firmware; and the SIL
binding rebuilds a stale library or refuses it in one line."""

from __future__ import annotations

import ctypes
import os
import re
import subprocess
import time
from pathlib import Path

import pytest

from rins import core
from rins.link import dbc

REPO = Path(__file__).resolve().parents[2]


def test_the_dbc_value_tables_are_the_generated_c_macros_and_the_python_constants():
    header = (REPO / "build" / "gen" / "can" / "rins_can_db.h").read_text()
    macros = {m: int(v) for m, v in re.findall(r"#define RINS_CAN_DB_(\w+)_CHOICE \((\d+)u\)", header)}
    for message, signal in (("HOST_CONTROL", "command"), ("TT_COMMAND", "mode")):
        for name, value in dbc.choices(message, signal).items():
            assert macros[f"{message}_{signal}_{name}".upper()] == value
    from rins.link.hil import frames
    from rins.sim import turntable

    assert (frames.RUN_START, frames.RUN_END) == (macros["HOST_CONTROL_COMMAND_RUN_START"],
                                                  macros["HOST_CONTROL_COMMAND_RUN_END"])
    assert [turntable.MODE_STOP, turntable.MODE_RATE, turntable.MODE_POSITION, turntable.MODE_MOVE] == \
        [macros[f"TT_COMMAND_MODE_{m}"] for m in ("STOP", "RATE", "POSITION", "MOVE")]


def test_the_app_uses_the_choice_macros_not_literal_numbers():
    app = (REPO / "firmware" / "src" / "app" / "fw_app.c").read_text()
    assert "m.command == RINS_CAN_DB_HOST_CONTROL_COMMAND_RUN_END_CHOICE" in app
    assert not re.search(r"m\.command == \d", app) and "(uint8_t)cmd->mode" not in app


def test_one_pi_in_the_firmware():
    """pi is written once (RINS_PI); the generated double-double split of
    rins_libm.c (PI_HI + PI_LO, in hex) is the argument reduction's, not a second pi."""
    found = []
    for path in sorted((REPO / "firmware").rglob("*.[ch]")):
        code = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)  # comments may quote pi
        found += [f"{path.relative_to(REPO)}: {line.strip()}" for line in code.splitlines() if "3.14159" in line]
        assert not re.search(r"\b(FW_PI|RINS_LIMIT_PI|PI)\b", code), path
    assert found == ["firmware/include/rins/rins_libm.h: #define RINS_PI 3.14159265358979323846"]


def test_every_ctypes_mirror_has_its_c_structs_size():
    lib = core.load_library()
    assert len(core.MIRRORS) == 11 and core.Telemetry in core.MIRRORS.values()
    for c_name, struct in core.MIRRORS.items():
        assert ctypes.sizeof(struct) == lib.rins_sil_sizeof(c_name.encode()) > 0, c_name
    assert lib.rins_sil_sizeof(b"rins_no_such_t") == 0 and lib.rins_sil_sizeof(None) == 0


def test_a_mirror_of_the_wrong_size_is_refused(monkeypatch):
    class Short(ctypes.Structure):
        _fields_ = [("time_boot_ms", ctypes.c_uint32)]

    monkeypatch.setitem(core.MIRRORS, "rins_telemetry_t", Short)
    with pytest.raises(RuntimeError, match="Short mirror has 4 bytes, the library's rins_telemetry_t 124"):
        core.load_library.__wrapped__()


def _tree(tmp_path: Path, makefile: str | None) -> tuple[Path, Path]:
    root = tmp_path / "checkout"
    (root / "firmware" / "src" / "core").mkdir(parents=True)
    (root / "firmware" / "include" / "rins").mkdir(parents=True)
    source = root / "firmware" / "src" / "core" / "rins_nav.c"
    source.write_text("/* core */\n")
    (root / "firmware" / "include" / "rins" / "rins_nav.h").write_text("/* api */\n")
    if makefile is not None:
        (root / "Makefile").write_text(makefile)
    lib = root / "build" / "librins.so"
    lib.parent.mkdir()
    lib.write_text("old")
    past = time.time() - 100
    os.utime(lib, (past, past))
    return root, lib


def test_a_library_older_than_the_core_is_rebuilt_with_make(tmp_path, monkeypatch):
    monkeypatch.delenv("RINS_LIB", raising=False)
    root, lib = _tree(tmp_path, "lib:\n\techo rebuilt > build/librins.so\n")
    assert core.stale_because(lib, root) == (f"{lib} is older than firmware/include/rins/rins_nav.h, "
                                             "firmware/src/core/rins_nav.c")
    assert core.ensure_library(lib, root) == lib
    assert lib.read_text() == "rebuilt\n" and core.stale_because(lib, root) is None


def test_a_stale_library_without_a_makefile_is_refused_in_one_line(tmp_path, monkeypatch):
    monkeypatch.delenv("RINS_LIB", raising=False)
    root, lib = _tree(tmp_path, None)
    with pytest.raises(core.LibraryUnavailable) as exc:
        core.ensure_library(lib, root)
    assert str(exc.value) == (f"{lib} is older than firmware/include/rins/rins_nav.h, firmware/src/core/rins_nav.c "
                              "and cannot be rebuilt here (no Makefile): run 'make lib'")


def test_a_failing_build_is_one_line_with_the_compilers_error(tmp_path, monkeypatch):
    monkeypatch.delenv("RINS_LIB", raising=False)
    root, lib = _tree(tmp_path, "lib:\n\t@echo 'rins_nav.c:3: error: expected ; before }' >&2; exit 1\n")
    with pytest.raises(core.LibraryUnavailable, match=r"'make lib' failed: rins_nav.c:3: error: expected ;"):
        core.ensure_library(lib, root)


@pytest.mark.exclusive
def test_rins_sil_after_an_edit_of_the_core_uses_the_rebuilt_library(tmp_path):
    """The checkout's own library: a core source touched after the build makes
    `rins sil` run make first (and the run then succeeds)."""
    source = REPO / "firmware" / "src" / "core" / "rins_sil.c"
    lib = REPO / "build" / "librins.so"
    before = lib.stat().st_mtime_ns
    os.utime(source, None)  # "edited" now
    proc = subprocess.run([os.sys.executable, "-m", "rins", "sil", str(REPO / "scenarios" / "paper" / "scheme3.toml"),
                           "--duration", "2 s", "--no-progress"], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert lib.stat().st_mtime_ns > before and core.stale_because(lib) is None


def test_the_python_copies_of_the_cores_limits_are_its_values():
    """Limits the host applies before the core sees the data, checked
    against firmware/src/core/rins_limits.h (where they are defined)."""
    from rins.io import imu_log
    from rins.sim import motion

    limits = (REPO / "firmware" / "src" / "core" / "rins_limits.h").read_text()
    defined = {name: float(value) for name, value in re.findall(r"#define (RINS_LIMIT_\w+) ([0-9.eE+-]+)\s", limits)}
    assert imu_log.COUNT_LIMIT == defined["RINS_LIMIT_COUNT"]
    assert motion.MAX_SPEED_MPS == defined["RINS_LIMIT_SPEED_M_S"]
