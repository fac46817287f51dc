"""The device under test of a HIL run: what gives the run its CAN bus, and
maybe a process to supervise.

    FirmwareProcess  build/rins-fw started by the run (`rins hil`), on the
                     transport --can names; it exits after the run's end
    AttachedDevice   a device the run does not start (`rins hil --attach`):
                     a firmware started by hand, on another machine behind a
                     bridge, or a board (a later QEMU target: SLCAN over a TCP
                     socket, python-can's slcan Bus); the run waits for its
                     hello and drives it lock-step

A device (the Device protocol) has `bus` (a python-can Bus, the host's end
of the link, once opened), `label`, `open(config_text, mavlink_port)`,
`exit_code()` (None while running or when nothing is supervised), `pid()`,
`exits_at_end`, `diagnostics()` (what its process said) and `close()`.
HilRun (run.py) only uses these (and, where a device has them,
`has_own_monitor` with its `monitor`, and `report()`: the board of
host/link/targets/mcu.py), so a new kind of device is a new class here.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import can

from .bus import check_can_transport, free_udp_port, open_bus
from .errors import HilError

ATTACH_SPECS = "'udp:HOST:PORT[:LOCALPORT]' or 'socketcan:IFNAME'"


class Device(Protocol):
    """The device under test, as a HIL run drives it."""

    label: str
    exits_at_end: bool  # it exits after the run's end (a started firmware) or keeps running
    bus: can.BusABC | None  # the host's end of the link, once open()

    def open(self, config_text: str, mavlink_port: int) -> None: ...

    def exit_code(self) -> int | None: ...

    def pid(self) -> int | None: ...

    def diagnostics(self) -> str: ...

    def close(self) -> None: ...


@dataclass
class AttachSpec:
    kind: str  # "udp" or "socketcan"
    host: str = ""
    port: int = 0
    local_port: int = 0
    channel: str = ""

    def __str__(self) -> str:
        if self.kind == "udp":
            return f"udp:{self.host}:{self.port}:{self.local_port}"
        return f"socketcan:{self.channel}"


def parse_attach_spec(spec: str) -> AttachSpec:
    """'udp:127.0.0.1:20000' (the device's address; the host binds PORT + 1,
    or LOCALPORT: start the device with --can udp:ADDR:PORT:LOCALPORT) or
    'socketcan:vcan0'."""
    kind, _, rest = spec.partition(":")
    if kind == "socketcan":
        check_can_transport(spec)  # ValueError / BusUnavailable
        return AttachSpec("socketcan", channel=rest)
    if kind == "udp":
        parts = rest.rsplit(":", 2)
        try:
            if len(parts) == 3:
                host, port, local = parts[0], int(parts[1]), int(parts[2])
            else:
                host, _, port_text = rest.rpartition(":")
                port = int(port_text)
                local = port + 1
        except ValueError:
            host = ""
        if host and 0 < port < 65536 and 0 < local < 65536:
            return AttachSpec("udp", host=host, port=port, local_port=local)
    raise ValueError(f"--attach {spec!r}: expected {ATTACH_SPECS}")


class AttachedDevice:
    """A device the host does not start: its bus, nothing to supervise.

    It must have been started with the scenario's firmware configuration
    (`rins hil SCENARIO --write-config FILE`) and must not be in a run yet:
    the host waits for its hello (TT_COMMAND(0)), then drives it.  A
    firmware serves one run: start it again (or with --exit-on-end) for the
    next."""

    exits_at_end = False

    def __init__(self, spec: AttachSpec | str, bus: can.BusABC | None = None):
        self.spec = parse_attach_spec(spec) if isinstance(spec, str) else spec
        self.label = f"attached device on {self.spec}"
        self.bus: can.BusABC | None = bus

    def open(self, config_text: str, mavlink_port: int) -> None:
        if self.bus is not None:
            return
        s = self.spec
        if s.kind == "udp":
            try:
                self.bus = can.Bus(interface="cannelloni", channel=f"{s.host}:{s.local_port}",
                                   remote=f"{s.host}:{s.port}", fd=True, ignore_config=True)
            except can.CanInitializationError as exc:
                raise HilError(f"--attach {s}: {exc}") from None
        else:
            self.bus = can.Bus(interface="socketcan", channel=s.channel, fd=True, ignore_config=True)

    def exit_code(self) -> int | None:
        return None

    def diagnostics(self) -> str:
        return ""

    def pid(self) -> int | None:
        return None

    def stop(self) -> None:
        """Nothing to stop: the device is not ours."""

    def close(self) -> None:
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None


class FirmwareProcess:
    """build/rins-fw started by the run, on the transport `can` names ('udp':
    cannelloni format on 127.0.0.1 ephemeral ports; 'socketcan:IFNAME'), its
    configuration written to `config_dir` (or a temporary file)."""

    exits_at_end = True

    def __init__(self, firmware: Path, can_spec: str = "udp", config_dir: Path | None = None,
                 mavlink_key: Path | None = None):
        self.firmware = firmware
        self.mavlink_key = mavlink_key
        self.can_spec = can_spec
        self.config_dir = config_dir
        self.label = f"{firmware.name} on {can_spec}"
        self.bus: can.BusABC | None = None
        self.process: subprocess.Popen | None = None
        self.config_path: Path | None = None
        self._temporary_config = False
        self._stderr = ""

    def open(self, config_text: str, mavlink_port: int) -> None:
        fw_port = free_udp_port() if self.can_spec == "udp" else None
        self.bus, fw_can = open_bus(self.can_spec, fw_port)
        self.config_path = self._write_config(config_text)
        cmd = [str(self.firmware), "--config", str(self.config_path), "--can", fw_can,
               "--mavlink", f"udp:127.0.0.1:{mavlink_port}", "--exit-on-end", "--quiet",
               # ends with us, however we end (SIGKILL too): no firmware left running with its sockets
               "--parent-death"]
        if self.mavlink_key is not None:
            cmd += ["--mavlink-key", str(self.mavlink_key)]
        # its own process group: a Ctrl-C in the terminal reaches the host,
        # which stops the firmware itself (and writes what the run has)
        self.process = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                        start_new_session=True)

    def _write_config(self, text: str) -> Path:
        if self.config_dir is not None:
            self.config_dir.mkdir(parents=True, exist_ok=True)
            path = self.config_dir / "rins-fw.conf"
            path.write_text(text)
            return path
        handle, name = tempfile.mkstemp(prefix="rins-fw-", suffix=".conf")
        with os.fdopen(handle, "w") as f:
            f.write(text)
        self._temporary_config = True
        return Path(name)

    def exit_code(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def diagnostics(self) -> str:
        if self.process is not None and self.process.poll() is not None and self.process.stderr is not None:
            self._stderr += self.process.stderr.read()
            self.process.stderr.close()
            self.process.stderr = None
        return self._stderr.strip()

    def stop(self) -> None:
        """SIGTERM (the firmware stops cleanly on it), then SIGKILL after 5 s."""
        p = self.process
        if p is None or p.poll() is not None:
            return
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)

    def close(self) -> None:
        self.stop()
        self.diagnostics()
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None
        if self._temporary_config and self.config_path is not None:
            self.config_path.unlink(missing_ok=True)
