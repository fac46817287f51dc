"""CAN frames of a HIL run, packed in blocks: numpy record types with the
byte layout the DBC gives each message, and the IMU_SAMPLE / TT_ENCODER
payloads of a whole chunk of simulated samples in one numpy operation."""

from __future__ import annotations

import math

import can
import numpy as np

from .. import dbc

ID = {name: dbc.codec().frame_id(name) for name in dbc.codec().names()}
RUN_START, RUN_END, ACK_REQUEST = (dbc.choices("HOST_CONTROL", "command")[c]
                                   for c in ("run_start", "run_end", "ack_request"))

_NUMPY_CODES = {"B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4", "Q": "<u8", "q": "<i8",
                "f": "<f4", "d": "<f8"}


def numpy_dtype(message: str) -> np.dtype:
    """A numpy record type with the byte layout the DBC gives the message (from
    the fast codec's struct format, itself derived from the DBC), so a whole
    block of frames packs in one numpy operation."""
    fmt = dbc.codec().struct_format(message)
    assert fmt[0] == "<"
    fields = []
    offset = 0
    count = ""
    names = iter(dbc.codec().signal_names(message))
    for ch in fmt[1:]:
        if ch.isdigit():
            count += ch
            continue
        k = int(count) if count else 1
        count = ""
        if ch == "x":
            offset += k
            continue
        for _ in range(k):
            dt = np.dtype(_NUMPY_CODES[ch])
            fields.append((next(names), dt, offset))
            offset += dt.itemsize
    return np.dtype({"names": [f[0] for f in fields], "formats": [f[1] for f in fields],
                     "offsets": [f[2] for f in fields], "itemsize": dbc.codec().length(message)})


IMU_DTYPE = numpy_dtype("IMU_SAMPLE")
ENCODER_DTYPE = numpy_dtype("TT_ENCODER")
ENCODER_RATE_SCALE = dbc.database().get_message_by_name("TT_ENCODER").get_signal_by_name("rate").scale


def block_frames(chunk, first_seq: int) -> tuple[list[bytes], list[bytes]]:
    """IMU_SAMPLE and TT_ENCODER payloads of every sample of a chunk."""
    from ...sim.turntable import encoder_counts  # here: a bridge reading these frames needs no simulator (numba)

    n = chunk.n
    seq = np.arange(first_seq, first_seq + n, dtype=np.uint32)
    imu = np.zeros(n, dtype=IMU_DTYPE)
    imu["seq"] = seq
    for j, name in enumerate(("dtheta_1", "dtheta_2", "dtheta_3")):
        imu[name] = chunk.gyro_counts[:, j]
    for j, name in enumerate(("dv_1", "dv_2", "dv_3")):
        imu[name] = chunk.accel_counts[:, j]
    enc = np.zeros(n, dtype=ENCODER_DTYPE)
    enc["seq"] = seq
    enc["angle"] = encoder_counts(chunk.encoder_rad)
    enc["rate"] = np.clip(np.round(chunk.table_rate_rad_s / ENCODER_RATE_SCALE), -32768, 32767)
    imu_blob = imu.tobytes()
    enc_blob = enc.tobytes()
    a = IMU_DTYPE.itemsize
    b = ENCODER_DTYPE.itemsize
    return ([imu_blob[i * a:(i + 1) * a] for i in range(n)], [enc_blob[i * b:(i + 1) * b] for i in range(n)])


def jumped_encoder_frame(frame: bytes) -> bytes:
    """The same encoder reading one radian off (fault injection)."""
    codec = dbc.codec()
    seq, angle, rate, status = codec.unpack_raw(ID["TT_ENCODER"], frame)
    return codec.pack_raw("TT_ENCODER", seq, (angle + int(2**32 / (2 * math.pi))) % 2**32, rate, status)


def message(fid: int, data: bytes) -> can.Message:
    """A python-can CAN FD message (bit-rate switch) with a standard identifier."""
    return can.Message(arbitration_id=fid, data=data, is_fd=True, bitrate_switch=True, is_extended_id=False)
