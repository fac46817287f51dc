"""MAVLink monitor (pymavlink): listens where the firmware sends its telemetry.

Receiving and parsing are split on purpose: during a run a thread only
stores the datagrams (a recv per datagram, the GIL released while waiting),
so a fast-as-possible HIL run is never slowed by Python parsing; the
messages are decoded with pymavlink's parser when asked for.  A GCS-like
client can also talk to the firmware through `send()` (PARAM_*, COMMAND_LONG).
"""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink2


@dataclass
class ParsedStream:
    messages: list = field(default_factory=list)  # pymavlink message objects, in arrival order
    bad_data: int = 0
    lost: int = 0  # messages missing, from the gaps in each sender's 8-bit sequence numbers

    def of_type(self, name: str) -> list:
        return [m for m in self.messages if m.get_type() == name]

    def texts(self) -> list[str]:
        return [m.text for m in self.of_type("STATUSTEXT")]


def parse_address(address: str) -> tuple[str, int]:
    """'udpin:HOST:PORT' (or 'HOST:PORT') -> (host, port)."""
    text = address[len("udpin:"):] if address.startswith("udpin:") else address
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"MAVLink address {address!r}: expected udpin:HOST:PORT")
    return host, int(port)


class MavlinkMonitor:
    """Binds udpin:HOST:PORT and collects what arrives."""

    def __init__(self, address: str = "udpin:127.0.0.1:14550", source_system: int = 255, source_component: int = 190):
        host, port = parse_address(address)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        try:
            self.sock.bind((host, port))
        except OSError as exc:  # name the address: "udpin:127.0.0.1:14550: Address already in use"
            self.sock.close()
            raise OSError(exc.errno, exc.strerror, f"udpin:{host}:{port}") from None
        self.sock.settimeout(0.1)
        self.address = f"udpin:{host}:{self.sock.getsockname()[1]}"
        self.port = self.sock.getsockname()[1]
        self._raw: list[tuple[float, bytes, tuple]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="rins-mavlink", daemon=True)
        self._encoder = mavlink2.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self.last_sender: tuple | None = None
        self._thread.start()

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                data, sender = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            except OSError:
                return
            self._raw.append((time.monotonic(), data, sender))
            self.last_sender = sender

    def take(self) -> list[tuple[float, bytes, tuple]]:
        """Removes and returns the datagrams received so far, for a consumer
        that streams them (a long HIL run) instead of keeping them all."""
        n = len(self._raw)
        taken = self._raw[:n]
        del self._raw[:n]  # the receiving thread only appends: nothing after n is lost
        return taken

    @property
    def datagrams(self) -> int:
        return len(self._raw)

    def parse(self) -> ParsedStream:
        """Decodes everything received so far."""
        parser = mavlink2.MAVLink(None)
        parser.robust_parsing = True
        out = ParsedStream()
        last_seq: dict[tuple[int, int], int] = {}
        for _, data, _ in list(self._raw):
            for msg in parser.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    out.bad_data += 1
                    continue
                out.messages.append(msg)
                source = (msg.get_srcSystem(), msg.get_srcComponent())
                seq = msg.get_seq()
                if source in last_seq:
                    out.lost += (seq - last_seq[source] - 1) % 256
                last_seq[source] = seq
        return out

    def wait_for(self, kind: str, timeout: float = 5.0, predicate=None):
        """Waits for a message of a type (parsing as it goes); returns it or None."""
        deadline = time.monotonic() + timeout
        seen = 0
        parser = mavlink2.MAVLink(None)
        parser.robust_parsing = True
        while time.monotonic() < deadline:
            raw = self._raw[seen:]
            seen += len(raw)
            for _, data, _ in raw:
                for msg in parser.parse_buffer(data) or []:
                    if msg.get_type() == kind and (predicate is None or predicate(msg)):
                        return msg
            time.sleep(0.01)
        return None

    def send(self, message, to: tuple[str, int]) -> None:
        """Sends a pymavlink message (e.g. mavlink2.MAVLink_command_long_message) to the firmware."""
        self.sock.sendto(message.pack(self._encoder), to)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()
