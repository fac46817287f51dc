"""CAN over UDP in cannelloni's wire format (version 2), as a python-can interface.

cannelloni (github.com/mguentner/cannelloni) tunnels SocketCAN frames over
UDP.  Speaking its format lets the host side of the SIL/HIL link talk to a
real cannelloni daemon (and through it to vcan0/can0 on a target) as well as
to our own C implementation, with nothing but a UDP socket on the host.

The package has three layers, one module each; their public names are all
here (``from rins.link.cannelloni import ...``):

* :mod:`.codec`, the wire format (described there) as a pure codec --
  :func:`encode_datagram`, :func:`decode_datagram`, :func:`pack_frames` --
  usable without sockets (tests, log converters, fuzzing), raising
  :class:`CannelloniFormatError` on bad input;
* :mod:`.udp`, the transport: endpoints from the bus arguments
  (:func:`parse_channel`), loopback-only resolution, the socket;
* :mod:`.bus`, :class:`CannelloniBus`, a :class:`can.BusABC` registered under
  the interface name ``cannelloni`` through the ``can.interface`` entry point
  in pyproject.toml, so ``can.Bus(interface="cannelloni", ...)``,
  ``python -m can.logger`` and ``python -m can.viewer`` work on it.
"""

from .bus import CannelloniBus, CannelloniStats
from .codec import (
    CAN_EFF_FLAG,
    CAN_EFF_MASK,
    CAN_ERR_FLAG,
    CAN_RTR_FLAG,
    CAN_SFF_MASK,
    CANFD_BRS,
    CANFD_ESI,
    CANFD_FDF,
    CLASSIC_MAX_LEN,
    FD_LENGTHS,
    HEADER_SIZE,
    LEN_FD_FLAG,
    LEN_MASK,
    MAX_DATAGRAM,
    OP_ACK,
    OP_DATA,
    OP_NACK,
    VERSION,
    CannelloniFormatError,
    decode_datagram,
    encode_datagram,
    encode_frame,
    pack_frames,
)
from .udp import Endpoint, parse_channel

__all__ = [
    "CAN_EFF_FLAG", "CAN_EFF_MASK", "CAN_ERR_FLAG", "CAN_RTR_FLAG", "CAN_SFF_MASK", "CANFD_BRS", "CANFD_ESI",
    "CANFD_FDF", "CLASSIC_MAX_LEN", "FD_LENGTHS", "HEADER_SIZE", "LEN_FD_FLAG", "LEN_MASK", "MAX_DATAGRAM", "OP_ACK",
    "OP_DATA", "OP_NACK", "VERSION", "CannelloniBus", "CannelloniFormatError", "CannelloniStats", "Endpoint",
    "decode_datagram", "encode_datagram", "encode_frame", "pack_frames", "parse_channel",
]
