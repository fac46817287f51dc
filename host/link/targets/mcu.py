"""The firmware on an emulated Cortex-M7 board: QEMU's mps2-an500 running
build/mcu/rins-fw-m7.elf, as a HIL device.

    UART0  SLCAN (CANable 2.0 dialect)  -> TCP 127.0.0.1:ephemeral -> python-can `slcan` Bus
    UART1  MAVLink 2                    -> TCP 127.0.0.1:ephemeral -> TcpMavlinkMonitor (or MAVProxy)
    UART2  console                      -> QEMU's stdout, kept as lines (run report, panics)

QEMU chooses the ports itself (port 0) and names them on stderr while it
waits for each connection in turn, so there is no race for a port.  QEMU is
started under `setpriv --pdeathsig KILL` (util-linux): it dies with the host
process however that ends; close() stops it otherwise.

The configuration is the Linux target's key = value text, put into the
board's configuration sector with QEMU's generic loader; a benchmark's
sample block goes to PSRAM the same way (docs/mcu.md).

`-icount shift=0` (default on) makes the emulated CPU execute one
instruction per nanosecond of virtual time, so the board's clock counts
instructions: a SysTick tick at 25 MHz is 40 instructions
(INSTRUCTIONS_PER_TICK), and the run report's CPU time per step is an
instruction count.

A device, in the sense of the HIL run's --attach abstraction: it provides a
python-can Bus, a MAVLink monitor, a supervised process (QemuProcess, which
behaves like the Linux target's subprocess.Popen for the run: poll() says
when the firmware has reported the end of its run), the largest lock-step
window its receive buffer allows, and its report.
"""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import can

from .. import slcan
from ..hil.errors import HilError
from ..mavlink_tcp import TcpMavlinkMonitor

if TYPE_CHECKING:
    import numpy as np

REPO = Path(__file__).resolve().parents[3]
IMAGE = REPO / "build" / "mcu" / "rins-fw-m7.elf"
QEMU = os.environ.get("RINS_QEMU", "qemu-system-arm")
MACHINE = "mps2-an500"
CONFIG_SECTOR = 0x003F0000  # MPS2_CONFIG_SECTOR_ADDR (mps2_an500.h)
CONFIG_SECTOR_SIZE = 0x10000
PSRAM = 0x60000000  # MPS2_PSRAM_ADDR: the benchmark's sample block
INSTRUCTIONS_PER_TICK = 40  # BOARD_INSTRUCTIONS_PER_TICK under -icount shift=0
BOOT_TIMEOUT_S = 10.0
_PORT = re.compile(r"waiting for connection on: disconnected:tcp:127\.0\.0\.1:(\d+)")


class BoardError(HilError):
    """The board did not come up, stopped with a panic, or QEMU failed."""


def qemu_available() -> str | None:
    """None if QEMU and the image are there, else what is missing (and how to get it)."""
    if shutil.which(QEMU) is None:
        return f"{QEMU} not found (Debian: apt-get install qemu-system-arm; make test installs it as root)"
    if not IMAGE.exists():
        return f"{IMAGE.relative_to(REPO)} not found (make mcu)"
    return None


def parse_report(lines: list[str]) -> dict:
    """The console's `key: a=1 b=2` report lines as {key: {a: 1, b: 2}} (ints where they are)."""
    report: dict = {}
    for line in lines:
        head, sep, rest = line.partition(": ")
        if not sep or head not in ("run", "cpu", "slcan", "uart", "memory", "bench"):
            continue
        fields = {}
        for item in rest.split():
            key, eq, value = item.partition("=")
            if eq:
                fields[key] = int(value) if value.isdigit() else value
        report[head] = fields
    return report


@dataclass
class QemuBoard:
    """One boot of the image in QEMU (see the module's docstring)."""

    config_text: str = ""
    image: Path = IMAGE
    icount: bool = True
    bench_block: Path | None = None
    console_log: Path | None = None
    process: subprocess.Popen[bytes] | None = None
    console: list[str] = field(default_factory=list)
    ports: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="rins-mcu-")
        self._console_thread: threading.Thread | None = None
        self._stderr: list[str] = []
        self._lock = threading.Lock()

    def command(self) -> list[str]:
        config = Path(self._tmp.name) / "config.txt"
        data = self.config_text.encode()
        if len(data) >= CONFIG_SECTOR_SIZE:
            raise ValueError(f"configuration of {len(data)} bytes does not fit the {CONFIG_SECTOR_SIZE}-byte sector")
        config.write_bytes(data + b"\0")
        cmd = [QEMU, "-M", MACHINE, "-display", "none", "-monitor", "none", "-nodefaults",
               "-serial", "tcp:127.0.0.1:0,server=on,wait=on",   # UART0: SLCAN
               "-serial", "tcp:127.0.0.1:0,server=on,wait=on",   # UART1: MAVLink
               "-serial", "stdio",                               # UART2: console
               "-kernel", str(self.image),
               "-device", f"loader,file={config},addr=0x{CONFIG_SECTOR:x},force-raw=on"]
        if self.bench_block is not None:
            cmd += ["-device", f"loader,file={self.bench_block},addr=0x{PSRAM:x},force-raw=on"]
        if self.icount:
            cmd += ["-icount", "shift=0,align=off,sleep=on"]
        cmd += os.environ.get("RINS_QEMU_EXTRA", "").split()
        if shutil.which("setpriv") is not None:
            cmd = ["setpriv", "--pdeathsig", "KILL", "--"] + cmd
        return cmd

    def start(self) -> None:
        """Starts QEMU (it then waits for the first connection)."""
        self.process = subprocess.Popen(self.command(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE)
        self._console_thread = threading.Thread(target=self._read_console, name="rins-mcu-console", daemon=True)
        self._console_thread.start()

    def qemu(self) -> subprocess.Popen[bytes]:
        """The QEMU process; BoardError before start()."""
        if self.process is None:
            raise BoardError("QEMU is not started (QemuBoard.start() first)")
        return self.process

    def next_port(self, timeout_s: float = BOOT_TIMEOUT_S) -> int:
        """The port of the next UART QEMU is waiting on (UART0, then UART1)."""
        deadline = time.monotonic() + timeout_s
        process = self.qemu()
        stderr = process.stderr
        assert stderr is not None  # start() opens it as a pipe
        buffer = b""
        while time.monotonic() < deadline:
            if process.poll() is not None:
                raise BoardError(f"QEMU exited ({process.returncode}): {self.stderr_text()}")
            ready, _, _ = select.select([stderr], [], [], 0.1)
            if not ready:
                continue
            chunk = os.read(stderr.fileno(), 4096)
            buffer += chunk
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                text = line.decode(errors="replace")
                m = _PORT.search(text)
                if m:
                    self.ports.append(int(m.group(1)))
                    return int(m.group(1))
                self._stderr.append(text)
        raise BoardError(f"QEMU did not open its UART socket within {timeout_s:g} s: {self.stderr_text()}")

    def _read_console(self) -> None:
        stdout = self.qemu().stdout
        assert stdout is not None  # start() opens it as a pipe
        log = self.console_log.open("w") if self.console_log is not None else None
        try:
            for raw in iter(stdout.readline, b""):
                line = raw.decode(errors="replace").rstrip("\r\n")
                with self._lock:
                    self.console.append(line)
                if log is not None:
                    log.write(line + "\n")
                    log.flush()
        finally:
            if log is not None:
                log.close()

    def console_lines(self) -> list[str]:
        with self._lock:
            return list(self.console)

    def panic(self) -> str | None:
        """The panic line, if the firmware reported one."""
        return next((line for line in self.console_lines() if line.startswith("PANIC")), None)

    def wait_for_console(self, prefix: str, timeout_s: float) -> str | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.console_lines():
                if line.startswith(prefix):
                    return line
            if self.panic() is not None or (self.process is not None and self.process.poll() is not None):
                return None
            time.sleep(0.02)
        return None

    def stderr_text(self) -> str:
        return " ".join(self._stderr).strip()

    def stop(self) -> int | None:
        """Stops QEMU (SIGTERM, then SIGKILL) and waits for the console to drain."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self._console_thread is not None:
            self._console_thread.join(timeout=2)
        for pipe in (self.process.stdout, self.process.stderr):
            if pipe is not None:
                pipe.close()
        self._tmp.cleanup()
        return self.process.returncode


class QemuProcess:
    """The board as the HIL run's supervised firmware process: the subset of
    subprocess.Popen the run uses.  poll() is None until the firmware has
    reported the end of its run on the console (the Linux target's
    --exit-on-end), 0 then; 1 after a panic or if QEMU died; terminate() and
    kill() stop QEMU; stderr reads the console."""

    def __init__(self, board: QemuBoard):
        self.board = board
        self.returncode: int | None = None
        self.stderr = self

    def poll(self) -> int | None:
        if self.returncode is not None:
            return self.returncode
        lines = self.board.console_lines()
        if any(line.startswith("PANIC") for line in lines) or self.board.qemu().poll() is not None:
            self.returncode = 1
        elif any(line.startswith("memory: ") for line in lines):  # the report's last line
            self.returncode = 0
        return self.returncode

    def wait(self, timeout: float | None = None) -> int | None:
        start = time.monotonic()
        while self.poll() is None:
            if timeout is not None and time.monotonic() > start + timeout:
                raise subprocess.TimeoutExpired("qemu", timeout)
            time.sleep(0.02)
        return self.returncode

    def terminate(self) -> None:
        self.board.stop()
        if self.returncode is None:
            self.returncode = -signal.SIGTERM

    kill = terminate

    def read(self) -> str:
        """The console (for the run's error messages and results)."""
        return "\n".join(self.board.console_lines())


class McuDevice:
    """The board as a HIL device (host/link/hil/device.py's protocol): boots
    QEMU with the configuration, connects the SLCAN Bus to UART0 and a
    MAVLink monitor to UART1 (its own: has_own_monitor), waits for the banner.
    The firmware on the board serves runs one after the other: it does not
    exit at the end of one."""

    exits_at_end = False
    has_own_monitor = True
    label = "slcan: rins-fw-m7 on QEMU mps2-an500"

    def __init__(self, icount: bool = True, console_log: Path | None = None):
        missing = qemu_available()
        if missing is not None:
            raise FileNotFoundError(missing)
        self.icount = icount
        self.console_log = console_log
        self.board: QemuBoard | None = None
        self.bus: can.BusABC | None = None
        self.monitor: TcpMavlinkMonitor | None = None
        self.process: QemuProcess | None = None
        self.window = slcan.max_window()
        self._stopped = False

    def open(self, config_text: str, mavlink_port: int = 0) -> None:
        self.board = b = QemuBoard(config_text=config_text, icount=self.icount, console_log=self.console_log)
        self.process = QemuProcess(b)
        try:
            b.start()
            self.bus = slcan.open_slcan_bus(f"socket://127.0.0.1:{b.next_port()}")
            self.monitor = TcpMavlinkMonitor("127.0.0.1", b.next_port())
            if b.wait_for_console("ready:", BOOT_TIMEOUT_S) is None:
                raise BoardError(f"the firmware did not come up: {b.panic() or ' | '.join(b.console_lines())}")
        except BaseException:
            self.close()
            raise

    def exit_code(self) -> int | None:
        """None while QEMU runs; 0 once the host stopped it (a clean stop, as
        asked: the firmware itself never exits); QEMU's status otherwise."""
        if self.process is None:
            return None
        code = self.process.poll()
        return 0 if code is not None and self._stopped else code

    def pid(self) -> int | None:
        return None

    def diagnostics(self) -> str:
        if self.board is None:
            return ""
        return self.board.panic() or self.board.stderr_text()

    def stop(self) -> None:
        self._stopped = True
        if self.board is not None:
            self.board.stop()

    def report(self) -> dict:
        """The firmware's run report (console), with the CPU figures worked out."""
        if self.board is None:
            return {}
        report = parse_report(self.board.console_lines())
        cpu, run = report.get("cpu"), report.get("run")
        if cpu and run and run.get("steps"):
            busy = cpu["run_ticks"] - cpu["idle_ticks"]
            cpu["busy_ticks_per_step"] = busy / run["steps"]
            cpu["load"] = busy / cpu["run_ticks"] if cpu["run_ticks"] else 0.0
            if self.board.icount:
                cpu["instructions_per_step"] = busy * cpu["instructions_per_tick"] / run["steps"]
        report["console"] = self.board.console_lines()
        return report

    def close(self) -> None:
        if self.bus is not None:
            try:
                self.bus.shutdown()
            except (can.CanError, OSError):
                pass  # QEMU may already be gone
            self.bus = None
        if self.monitor is not None:
            self.monitor.close()
            self.monitor = None
        self.stop()


# ---------------------------------------------------------------- benchmark

BENCH_MAGIC = b"RINSBNCH"
BENCH_VERSION = 1
SOLUTION_DOUBLES = 26  # the doubles at the head of rins_solution_t, time_s .. f_s_m_s2


@dataclass
class CoreBench:
    steps: int
    ticks: int
    instructions_per_step: float | None  # with icount only
    solution: np.ndarray  # float64[26], the last solution rins_sil_run gave on the board


def write_bench_block(path: Path, gyro_counts, accel_counts, encoder_rad, output_every: int = 100) -> None:
    """The sample block of board_bench.h: header, then the samples as doubles."""
    import numpy as np

    n = len(encoder_rad)
    with path.open("wb") as f:
        f.write(BENCH_MAGIC + np.array([BENCH_VERSION, n, output_every, 0], dtype="<u4").tobytes())
        for a in (gyro_counts, accel_counts, encoder_rad):
            f.write(np.ascontiguousarray(a, dtype="<f8").tobytes())


def core_on_board(config_text: str, gyro_counts, accel_counts, encoder_rad, output_every: int = 100,
                  icount: bool = True, timeout_s: float = 300.0) -> CoreBench:
    """Steps the navigation core over the samples on the board (rins_sil_run,
    as tools/core_instructions.c on the host) and returns its cost and last
    solution, bit for bit."""
    import socket

    import numpy as np

    with tempfile.TemporaryDirectory(prefix="rins-bench-") as tmp:
        block = Path(tmp) / "samples.bin"
        write_bench_block(block, gyro_counts, accel_counts, encoder_rad, output_every)
        board = QemuBoard(config_text=config_text, icount=icount, bench_block=block)
        board.start()
        try:
            with socket.create_connection(("127.0.0.1", board.next_port())), \
                    socket.create_connection(("127.0.0.1", board.next_port())):
                line = board.wait_for_console("bench:", timeout_s)
        finally:
            board.stop()
    if line is None or "FAIL" in line:
        raise BoardError(f"the board's benchmark failed: {line or board.panic() or board.console_lines()}")
    fields = dict(item.split("=", 1) for item in line.split()[1:])
    steps, ticks = int(fields["steps"]), int(fields["ticks"])
    bits = np.array([int(h, 16) for h in fields["solution"].split(",")], dtype=np.uint64)
    return CoreBench(steps, ticks, ticks * INSTRUCTIONS_PER_TICK / steps if icount else None, bits.view(np.float64))
