"""The UDP side of the cannelloni link: endpoints from the bus arguments
("host:port", "[v6]:port", "port", "LOCALPORT:REMOTEPORT"), loopback-only
address resolution, and the non-blocking socket."""

from __future__ import annotations

import contextlib
import ipaddress
import re
import socket

import can

Endpoint = tuple[str, int]

_COMPACT_CHANNEL = re.compile(r"^(\d+):(\d+)$")
_BRACKETED = re.compile(r"^\[([^\]]+)\]:(\d+)$")
_LOOPBACK_V4 = "127.0.0.1"


def _parse_port(text: str | int, what: str, allow_zero: bool) -> int:
    try:
        port = int(text)
    except ValueError:
        raise ValueError(f"{what}: port {text!r} is not a number") from None
    low = 0 if allow_zero else 1
    if not low <= port <= 65535:
        raise ValueError(f"{what}: port {port} not in {low}..65535")
    return port


def _parse_endpoint(text: str | int, default_host: str, what: str, allow_zero: bool) -> Endpoint:
    """Parse "host:port", "[v6]:port", "port" (on default_host) or an int port."""
    if isinstance(text, int):
        return default_host, _parse_port(text, what, allow_zero)
    text = str(text).strip()
    if text.isdigit():
        return default_host, _parse_port(text, what, allow_zero)
    bracketed = _BRACKETED.match(text)
    if bracketed:
        return bracketed.group(1), _parse_port(bracketed.group(2), what, allow_zero)
    host, sep, port = text.rpartition(":")
    if not sep or not host or ":" in host:
        raise ValueError(
            f"{what}: {text!r} is not 'host:port', '[ipv6]:port' or 'port' "
            "(write IPv6 addresses in brackets, e.g. [::1]:20000)"
        )
    return host, _parse_port(port, what, allow_zero)


def parse_channel(channel: str | int, remote: str | int | None) -> tuple[Endpoint, Endpoint | None]:
    """Local and remote endpoints from the bus arguments (hosts unresolved).

    ``channel`` is the local address ("host:port", "[v6]:port", "port") or the
    compact form "LOCALPORT:REMOTEPORT" (both on 127.0.0.1), which keeps
    python-can's ``-c`` option self-contained.  ``remote`` may be omitted for
    a receive-only bus; a bare remote port means "on the local host".
    """
    compact = _COMPACT_CHANNEL.match(str(channel).strip()) if isinstance(channel, str) else None
    if compact:
        if remote is not None:
            raise ValueError(f"channel {channel!r} already names the remote port; do not also pass remote=")
        local = (_LOOPBACK_V4, _parse_port(compact.group(1), "channel", allow_zero=True))
        return local, (_LOOPBACK_V4, _parse_port(compact.group(2), "channel", allow_zero=False))
    local = _parse_endpoint(channel, _LOOPBACK_V4, "channel", allow_zero=True)
    if remote is None:
        return local, None
    return local, _parse_endpoint(remote, local[0], "remote", allow_zero=False)


def _resolve(host: str, family: int | None, allow_non_loopback: bool, what: str) -> str:
    """Numeric IP for ``host``; only loopback unless explicitly allowed.

    Loopback-only by default because the link carries unauthenticated frames
    that end up on a (possibly real) CAN bus: exposing it on a LAN must be a
    deliberate choice.  Names other than "localhost" are looked up only when
    non-loopback use was allowed, so the default never touches DNS.
    """
    if host == "localhost":
        host = "::1" if family == socket.AF_INET6 else _LOOPBACK_V4
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        if not allow_non_loopback:
            raise ValueError(
                f"{what}: {host!r} is not an IP address; only loopback (127.0.0.1, ::1) "
                "is allowed unless allow_non_loopback=True"
            ) from None
        infos = socket.getaddrinfo(host, None, family or socket.AF_UNSPEC, socket.SOCK_DGRAM)
        address = ipaddress.ip_address(infos[0][4][0])
    if not (address.is_loopback or allow_non_loopback):
        raise ValueError(
            f"{what}: {address} is not a loopback address; pass allow_non_loopback=True "
            "to use cannelloni over a real network"
        )
    if family is not None and _family(address) != family:
        raise ValueError(f"{what}: {address} is not of the same IP version as the local address")
    return str(address)


def _family(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> int:
    return socket.AF_INET6 if address.version == 6 else socket.AF_INET


def _format_endpoint(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


_RECV_BUFFER = 65535  # a UDP datagram can be this large even if we never send one
_SOCKET_RCVBUF = 1 << 20  # absorb bursts (e.g. a 500-frame batch) while the reader is busy


def _open_socket(family: int, local: Endpoint) -> socket.socket:
    """Non-blocking UDP socket bound to ``local``.

    Non-blocking because receiving waits in a selector (so ``recv`` can time
    out without socket.settimeout, which would also change sending for other
    threads) and sending must be able to honour a timeout.
    """
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        with contextlib.suppress(OSError):  # best effort; capped at net.core.rmem_max
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _SOCKET_RCVBUF)
        sock.bind(local)
        sock.setblocking(False)
    except OSError as exc:
        sock.close()
        raise can.CanInitializationError(f"cannelloni: cannot bind UDP {_format_endpoint(*local)}: {exc}") from exc
    return sock
