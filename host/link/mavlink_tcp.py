"""A MAVLink monitor on a TCP byte stream: a board's MAVLink UART, which
QEMU serves as a TCP socket (-serial tcp:127.0.0.1:PORT,server).  The same
interface as the UDP MavlinkMonitor (parse, wait_for, send, close), so a HIL
run reads either; a thread only stores what arrives, pymavlink parses it
when asked (a MAVLink parser reads a byte stream in any split)."""

from __future__ import annotations

import socket
import threading
import time

from pymavlink.dialects.v20 import common as mavlink2

from .mavlink_monitor import MavlinkMonitor


class TcpMavlinkMonitor(MavlinkMonitor):
    """Connects to tcp HOST:PORT (the board's side listens) and collects the stream."""

    def __init__(self, host: str, port: int, connect_timeout_s: float = 10.0, source_system: int = 255,
                 source_component: int = 190):
        # Not the UDP socket of the base class: its state is set up here.
        self.sock = socket.create_connection((host, port), timeout=connect_timeout_s)
        self.sock.settimeout(0.1)
        self.address = f"tcp:{host}:{port}"
        self.port = port
        self.peer = (host, port)
        self._raw: list[tuple[float, bytes, tuple]] = []  # (unix time, bytes, peer): the tlog's clock
        self._from_gcs: list[tuple[float, bytes]] = []
        self.key = None  # no signing on the board's stream (yet)
        self.gcs = None  # no ground-station forwarding: a GCS connects to the board's socket itself
        self.gcs_sock = None
        self.forwarded = {"to_gcs": 0, "from_gcs": 0, "gcs_send_errors": 0}
        self.firmware = self.peer
        self._stop = threading.Event()
        self._encoder = mavlink2.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self.last_sender = self.peer
        self._thread = threading.Thread(target=self._receive, name="rins-mavlink-tcp", daemon=True)
        self._thread.start()

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return  # the board's side closed
            self._raw.append((time.time(), data, self.peer))

    def addresses(self) -> dict:
        return {"monitor": self.address, "firmware": self.address}

    def send(self, message, to: tuple[str, int] | None = None) -> None:
        """Sends a pymavlink message down the stream (`to` is ignored: one peer)."""
        self.sock.sendall(message.pack(self._encoder))
