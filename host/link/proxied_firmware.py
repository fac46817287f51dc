"""A HIL run through the CAN proxy (rins.link.can_proxy) in a process of its
own, as a real bridge is: build/rins-fw started here on UDP, the proxy
between it and the host, the host attached (rins hil --attach's device);
the proxy's counts (what it added, what it put on the wire in which order)
read from its last line when it stops.  Used by tests/python/test_can_proxy.py
and `make bench`."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..sim.scenario import Scenario
from .hil import AttachedDevice
from .hil.bus import free_udp_port
from .hil.options import FIRMWARE
from .hil.run import HilRun

PROXY_DRAIN_S = 0.5  # longer than any proxy mode holds a frame (100 ms buffer timeout + a few ms of delay)


class ProxyProcess:
    def __init__(self, mode: str, host_port: int, listen_port: int, fw_port: int, device_port: int):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "rins.link.can_proxy", "--mode", mode, "--host", f"127.0.0.1:{host_port}",
             "--listen", f"127.0.0.1:{listen_port}", "--device", f"udp:127.0.0.1:{fw_port}:{device_port}"],
            stderr=subprocess.PIPE, text=True)
        self._stats: dict[str, Any] | None = None
        # the firmware's own counts when it stopped (its last lines on stderr),
        # after the proxy had delivered everything it held: firmware_behind_proxy
        self.firmware_exit_report = ""
        assert self.process.stderr is not None  # a pipe (stderr=PIPE)
        first = self.process.stderr.readline()
        if "can_proxy:" not in first:  # its first line says it is listening
            self.process.kill()
            raise RuntimeError(f"rins.link.can_proxy did not start: {first.strip() or self.process.wait()}")

    def stop(self) -> dict[str, Any]:
        """Stops the proxy (killed if SIGTERM does not end it in 30 s) and
        returns its counts; a proxy that ended without them is an error
        that says what it printed."""
        if self._stats is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                err = self.process.communicate(timeout=30)[1]
            except subprocess.TimeoutExpired:
                self.process.kill()
                err = self.process.communicate()[1]
            lines = [x for x in err.splitlines() if x.startswith("can_proxy stats: ")]
            if not lines:
                raise RuntimeError(f"rins.link.can_proxy ended (exit {self.process.returncode}) without its "
                                   f"counts: {err.strip()[-1000:]}")
            self._stats = json.loads(lines[-1].removeprefix("can_proxy stats: "))
        return self._stats


@contextmanager
def firmware_behind_proxy(scenario: Scenario, mode_name: str, tmp_path: Path,
                          window: int = 128) -> Iterator[tuple[AttachedDevice, int, ProxyProcess]]:
    """Yields (device, mavlink_port, proxy); proxy.stop() gives its counts
    (called on leaving, too).  On leaving, the firmware is stopped only once
    the proxy has had time to deliver what it holds (its longest hold,
    cannelloni's 100 ms buffer timeout, and delays of a few ms): a frame
    still held when a run ends -- foreign traffic the proxy put beside the
    last frames, sorted behind RUN_END -- is then counted in the firmware's
    own report at exit (proxy.firmware_exit_report), where the run's last
    FW_STATUS came before it."""
    conf = tmp_path / f"rins-fw-{mode_name}.conf"
    conf.write_text(HilRun.config_text_for(scenario, window=window))
    fw_port, device_port, host_port, listen_port, mavlink_port = (free_udp_port() for _ in range(5))
    proxy = ProxyProcess(mode_name, host_port, listen_port, fw_port, device_port)
    fw = None
    # its stderr to a file: a pipe nobody reads during the run could fill and stop it
    fw_stderr = tmp_path / f"rins-fw-{mode_name}.stderr"
    try:
        with open(fw_stderr, "w") as err:  # (the firmware keeps its own descriptor)
            fw = subprocess.Popen([str(FIRMWARE), "--config", str(conf), "--can",
                                   f"udp:127.0.0.1:{fw_port}:{device_port}", "--mavlink",
                                   f"udp:127.0.0.1:{mavlink_port}"], stderr=err)
        yield AttachedDevice(f"udp:127.0.0.1:{listen_port}:{host_port}"), mavlink_port, proxy
    finally:
        # both processes stopped however the run ended (killed if they do not stop when asked)
        if fw is not None:
            time.sleep(PROXY_DRAIN_S)
            fw.terminate()
            try:
                fw.wait(timeout=10)
            except subprocess.TimeoutExpired:
                fw.kill()
                fw.wait()
            proxy.firmware_exit_report = fw_stderr.read_text(errors="replace")
        time.sleep(0.2)
        proxy.stop()
