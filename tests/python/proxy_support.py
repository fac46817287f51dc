"""A HIL run through the CAN proxy (rins.link.can_proxy): build/rins-fw
started here on UDP, the proxy between it and the host, the host attached
(rins hil --attach's device), and what the proxy put on the wire observed
independently of both ends."""

from __future__ import annotations

import struct
import subprocess
from contextlib import contextmanager
from pathlib import Path

from rins.link.can_proxy import CanProxy, mode_named
from rins.link.hil import AttachedDevice
from rins.link.hil.bus import free_udp_port
from rins.link.hil.run import HilRun

REPO = Path(__file__).resolve().parents[2]
FW = REPO / "build" / "rins-fw"


class WireObserver:
    """Sits in front of an end's send(): counts, in the order the device gets
    them, IMU samples arriving after a later one and IMU samples arriving
    before their encoder reading."""

    def __init__(self, end):
        self.end = end
        self.imu_seen: set[int] = set()
        self.encoder_seen: set[int] = set()
        self.highest_imu = 0
        self.imu_after_later = 0
        self.imu_before_encoder = 0
        self.imu_frames = 0
        self.datagrams = 0

    def send(self, frames) -> None:
        self.datagrams += 1
        for m in frames:
            if m.is_extended_id:
                continue
            if m.arbitration_id == 0x110 and len(m.data) == 12:
                self.encoder_seen.add(struct.unpack_from("<I", m.data)[0])
            elif m.arbitration_id == 0x100 and len(m.data) == 32:
                seq = struct.unpack_from("<I", m.data)[0]
                self.imu_frames += 1
                self.imu_after_later += seq < self.highest_imu and seq not in self.imu_seen
                self.imu_before_encoder += seq not in self.encoder_seen and seq not in self.imu_seen
                self.highest_imu = max(self.highest_imu, seq)
                self.imu_seen.add(seq)
        self.end.send(frames)

    def __getattr__(self, name):
        return getattr(self.end, name)


@contextmanager
def firmware_behind_proxy(scenario, mode_name: str, tmp_path: Path, window: int = 128, **overrides):
    """Yields (device, mavlink_port, proxy, observer, firmware process)."""
    conf = tmp_path / f"rins-fw-{mode_name}.conf"
    conf.write_text(HilRun.config_text_for(scenario, window=window))
    fw_port, host_port, mavlink_port = free_udp_port(), free_udp_port(), free_udp_port()
    proxy = CanProxy.udp(mode_named(mode_name, **overrides), ("127.0.0.1", host_port), ("127.0.0.1", fw_port))
    observer = WireObserver(proxy.to_device.output)
    proxy.to_device.output = observer
    proxy.start()
    fw = subprocess.Popen([str(FW), "--config", str(conf), "--can", f"udp:127.0.0.1:{fw_port}:{proxy.device_port}",
                           "--mavlink", f"udp:127.0.0.1:{mavlink_port}", "--quiet"],
                          stderr=subprocess.PIPE, text=True)
    try:
        yield AttachedDevice(f"udp:127.0.0.1:{proxy.host_port}:{host_port}"), mavlink_port, proxy, observer, fw
    finally:
        fw.terminate()
        fw.communicate(timeout=10)
        proxy.stop()
