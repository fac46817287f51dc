"""What a HIL run is asked to do (HilOptions) and what it reports
(HilResult): the run's options, their defaults that depend on the
transport, and the record run.json keeps of the link and the firmware."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ...io.faults import describe_faults
from .injections import Injection
from .truth import TruthSource

if TYPE_CHECKING:
    from .device import Device
    from .outputs import TelemetrySink

REPO = Path(__file__).resolve().parents[3]
FIRMWARE = REPO / "build" / "rins-fw"
HELLO_TIMEOUT_S = 10.0  # for TT_COMMAND(0) at start, and for the firmware's exit at the end
CAN_LOG_MODES = ("auto", "plain", "gz", "off")
CAN_LOG_AUTO_LIMIT_S = 3600.0  # "auto": the candump log for runs up to an hour, none beyond


@dataclass
class HilOptions:
    can: str = "udp"  # "udp" or "socketcan:IFNAME" (a started firmware's transport)
    window: int | None = None  # default: 128 over UDP; 32 over SocketCAN (vcan's socket queues are short)
    block: int = 128
    latency: int | None = None  # steps; default block + window + 1
    speed: float = 0.0  # 0: as fast as possible; 1: real time
    mavlink: str = "udpin:127.0.0.1:0"  # where the monitor listens (and the firmware sends)
    gcs: str | None = None  # udp:HOST:PORT of a ground station: the stream forwarded there, its messages back
    mavlink_key: Path | None = None  # MAVLink 2 signing key file for both sides (host/link/signing.py)
    on_start: Callable[[dict], None] | None = None  # with the MAVLink addresses once the firmware has announced itself
    injections: list[Injection] = field(default_factory=list)
    out: Path | None = None  # the run folder (docs/outputs.md); None: the summary only
    formats: tuple[str, ...] = ("csv",)  # of the tables: csv and/or parquet
    metadata: dict = field(default_factory=dict)  # more for run.json and the sidecars (the CLI: the scenario file)
    can_log: str | bool = "auto"  # auto (plain up to an hour, off beyond), plain (can.log), gz (can.log.gz), off
    imu_timeout_s: float = 1.0  # the firmware's: a loaded machine stalls a process for tenths of a second
    firmware: Path = FIRMWARE
    progress: Callable[[int], Any] | None = None  # told of every 1000 samples sent
    ack_timeout_s: float = 10.0  # no acknowledgement progress for this long: the run fails
    ack_retry_s: float = 1.0  # no progress for this long: ask for an acknowledgement again
    hello_timeout_s: float = HELLO_TIMEOUT_S
    device: Device | None = None  # default: build/rins-fw started on `can` (or the board, target mcu)
    keep_telemetry: bool = False  # keep every MAVLink message in result.stream (tests); off: streamed to disk only
    telemetry_sinks: list[TelemetrySink] = field(default_factory=list)  # more writers of the datagrams
    target: str = "linux"  # "linux" (build/rins-fw) or "mcu" (QEMU mps2-an500, SLCAN: host/link/targets/mcu.py)
    mcu_icount: bool = True  # mcu: QEMU -icount shift=0, the board's clock counts instructions
    kind: str = "hil"  # the run folder's kind (run.json): "hil", or "replay" for a log through the firmware
    name: str | None = None  # the run's name (run.json); default the scenario's
    truth: TruthSource = field(default_factory=TruthSource)  # what the rows are compared with (truth.py)


def default_window(can_spec: str, target: str = "linux") -> int:
    if target == "mcu":  # what the board's SLCAN receive buffer holds (host/link/slcan.py)
        from ..slcan import max_window

        return min(128, max_window())
    return 32 if can_spec.startswith("socketcan") else 128


def can_log_mode(option: str | bool, duration_s: float) -> str:
    """The candump log actually written: 'plain', 'gz' or 'off'."""
    mode = {True: "auto", False: "off"}[option] if isinstance(option, bool) else option
    if mode not in CAN_LOG_MODES:
        raise ValueError(f"can_log {option!r}: allowed: {', '.join(CAN_LOG_MODES)}")
    if mode == "auto":
        return "plain" if duration_s <= CAN_LOG_AUTO_LIMIT_S else "off"
    return mode


@dataclass
class HilResult:
    scenario: str
    transport: str
    samples: int | None  # None: a log that does not say its length, not all sent
    wall_s: float
    realtime_factor: float
    host: dict
    firmware: dict
    lost: int
    telemetry_messages: int
    telemetry_lost: int
    statustext: list[str]
    commands: list
    files: dict
    mavlink: dict = field(default_factory=dict)  # addresses, forwarding, signing counts
    alignment: dict = field(default_factory=dict)  # self-aligned runs: alignment.alignment_from_telemetry
    can_log: str = "off"
    interrupted: bool = False
    samples_sent: int = 0
    telemetry_positions_without_attitude: int = 0  # GLOBAL_POSITION_INT no ATTITUDE came for (not in the tables)
    navigation: dict | None = None  # the summary (host/io/navigation.SUMMARY_KEYS) at MAVLink's resolution
    tables: dict = field(default_factory=dict)  # the run folder's tables: {table: {format: file name}}
    complete: bool = True  # the tables hold the whole run
    rows: int = 0  # rows of the navigation table
    turntable: str = "simulated"  # "simulated": it follows the firmware's commands; "recorded": a log's readings
    counts: dict = field(default_factory=dict)  # a logged source's (sources.LoggedSamples.counts; run.json if any)
    notes: list[str] = field(default_factory=list)  # what the log's reader noticed (run.json if any)
    stream: Any = None  # the parsed MAVLink messages (with keep_telemetry; not in run.json)

    def summary(self) -> dict:
        summary = self.__dict__.copy()
        summary.pop("stream", None)
        return summary

    def record(self) -> dict:
        """What run.json holds of the run besides the run folder's own keys
        (kind, name, complete, summary, tables): the link's and the
        firmware's counters, the faults seen as hex with their names."""
        record = self.summary()
        for key in ("scenario", "navigation", "tables", "complete", "rows"):  # the scenario's name is run.json's name
            record.pop(key)
        for key in ("counts", "notes"):  # a log's only
            if not record[key]:
                record.pop(key)
        faults = describe_faults(int(self.firmware.get("faults_seen", 0)))
        record["firmware"] = {**record["firmware"], "faults_seen": faults}
        return record
