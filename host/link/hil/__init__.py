"""Hardware-in-the-loop on a virtual target: the library behind `rins hil`.

The firmware (build/rins-fw) runs as its own process and meets the
simulated IMU and turntable on a CAN bus — SocketCAN (vcan0) or CAN over
UDP in cannelloni's format on 127.0.0.1 — always through a python-can Bus.
Its telemetry goes to a MAVLink monitor (pymavlink).  Faults (`inject`) are
made on the simulator side and must be detected on the firmware side
(FW_STATUS counters, FW_ACK fault bits, SYS_STATUS and STATUSTEXT in
MAVLink); docs/hil.md lists them.

    injections  Injection, parse_injection, INJECTION_KINDS, check_injections
    config      firmware_config_text: the firmware's configuration file
    frames      numpy_dtype, block_frames: the DBC's byte layouts, blocks of frames
    schedule    CommandSchedule: the firmware's turntable commands at fixed steps
    sources     SimulatedSamples, LoggedSamples: where the samples come from (simulator or a log)
    truth       TruthSource: what the rows are compared with (the scenario, a log's columns, none)
    bus         open_bus, Sender: the transport, the python-can Bus, batching
    canlog      CanLog: the run's candump log, written in batches a Ctrl-C cannot cut
    device      Device, FirmwareProcess, AttachedDevice, parse_attach_spec: the device under test
    receive     DeviceReports: the device's frames decoded and counted (acks, commands, status)
    outputs     TelemetryRecorder, RecorderProcess: the run folder (host/io) streamed to disk
    alignment   alignment_from_telemetry (+ its format): a self-aligned run's result from the telemetry
    options     HilOptions, HilResult, default_window, can_log_mode: what a run is asked and reports
    run         HilRun (one method per phase), run_hil: the lock-step run
    replay      replay_through_firmware: a recorded log through the firmware (`rins replay --firmware`)
    errors      HilError, BusUnavailable, HilInterrupted

The names are re-exported here and imported on first use, so that reading
INJECTION_KINDS (the command line's help) does not load the DBC and python-can.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

_EXPORTS = {
    "injections": ("Injection", "INJECTION_KINDS", "parse_injection", "check_injections", "InjectionPlan"),
    "config": ("firmware_config_text",),
    "frames": ("ID", "numpy_dtype", "block_frames", "IMU_DTYPE", "ENCODER_DTYPE"),
    "schedule": ("CommandSchedule",),
    "sources": ("SampleSource", "SimulatedSamples", "LoggedSamples"),
    "truth": ("TruthSource",),
    "bus": ("open_bus", "Sender", "parse_can_spec", "check_can_transport"),
    "canlog": ("CanLog",),
    "device": ("Device", "FirmwareProcess", "AttachedDevice", "parse_attach_spec"),
    "receive": ("DeviceReports",),
    "outputs": ("TelemetryRecorder", "RecorderProcess"),
    "alignment": ("alignment_from_telemetry", "format_alignment_from_telemetry"),
    "options": ("FIRMWARE", "HilOptions", "HilResult", "default_window", "can_log_mode"),
    "run": ("HilRun", "run_hil"),
    "replay": ("replay_through_firmware",),
    "errors": ("HilError", "BusUnavailable", "HilInterrupted"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_MODULE_OF)  # noqa: PLE0605 -- the lazily imported names, listed once in _MODULE_OF


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


if TYPE_CHECKING:
    from .alignment import alignment_from_telemetry, format_alignment_from_telemetry  # noqa: F401
    from .bus import Sender, check_can_transport, open_bus, parse_can_spec  # noqa: F401
    from .canlog import CanLog  # noqa: F401
    from .config import firmware_config_text  # noqa: F401
    from .device import AttachedDevice, Device, FirmwareProcess, parse_attach_spec  # noqa: F401
    from .errors import BusUnavailable, HilError, HilInterrupted  # noqa: F401
    from .frames import ENCODER_DTYPE, ID, IMU_DTYPE, block_frames, numpy_dtype  # noqa: F401
    from .injections import INJECTION_KINDS, Injection, InjectionPlan, check_injections, parse_injection  # noqa: F401
    from .options import FIRMWARE, HilOptions, HilResult, can_log_mode, default_window  # noqa: F401
    from .outputs import RecorderProcess, TelemetryRecorder  # noqa: F401
    from .receive import DeviceReports  # noqa: F401
    from .replay import replay_through_firmware  # noqa: F401
    from .run import HilRun, run_hil  # noqa: F401
    from .schedule import CommandSchedule  # noqa: F401
    from .sources import LoggedSamples, SampleSource, SimulatedSamples  # noqa: F401
    from .truth import TruthSource  # noqa: F401
