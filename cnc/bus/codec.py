"""The one module that encodes and decodes the frames of the ``cnc`` servo bus (see ``cnc.dbc``).

Frame set (COB-IDs in CANopen style, little-endian "Intel" byte order, 11-bit identifiers):

=================  =================  ====  ==================================================================
frame              COB-ID             DLC   payload
=================  =================  ====  ==================================================================
SYNC               0x080              0     none; every drive applies its buffered setpoint (one period)
SETPOINT (classic) 0x200 + node(g)    8     3 x int16 increment (counts/period) | uint8 seq | uint8 CRC-8
SETPOINT_FD        0x400 + node(g)    32    7 x int32 increment | uint8 seq | uint8 CRC-8 | 2 bytes 0 (FD)
CONTROL            0x300 + node       5     uint16 controlword (CiA 402) | int8 mode of operation (8 = CSP) |
                                            uint16 SYNC watchdog, periods (0 = keep; life guarding)
STATUS             0x180 + node       8     uint4 state | uint4 fault | uint8 last seq applied |
                                            int32 actual position (counts) | int16 following error (counts)
=================  =================  ====  ==================================================================

``node(g)`` is the node id of the first machine axis of frame g (machine axes 3g, 3g+1, 3g+2 share one classic
frame, 7g .. 7g+6 one FD frame: ``config.setpoint_frames``).
The CRC-8 (polynomial 0x2F, init 0xFF, final XOR 0xFF: CRC-8/AUTOSAR, "CRC8H2F") covers every payload byte
before it (bytes 0..6 classic, 0..28 FD). Field limits: an int16 increment carries at most 32767 counts per
period, i.e. 3276.7 mm/s at 10000 counts/mm and Ts = 1 ms; the FD frame's int32 carries 2^31 - 1.
Nothing wraps: values that do not fit raise ``FieldOverflow``.

Scalar functions use ``struct`` (about 1 us a frame); ``encode_setpoints`` packs a whole chunk with numpy.
"""

from __future__ import annotations

import struct
from enum import IntEnum

import numpy as np

# --- identifiers --------------------------------------------------------------------------------------
SYNC_ID = 0x080
SETPOINT_BASE = 0x200
SETPOINT_FD_BASE = 0x400
CONTROL_BASE = 0x300
STATUS_BASE = 0x180

AXES_PER_FRAME = 3          # classic frame: 3 x int16
AXES_PER_FD_FRAME = 7       # FD frame: 7 x int32
CLASSIC_DLC = 8
FD_DLC = 32
CONTROL_DLC = 5
STATUS_DLC = 8
MODE_CSP = 8                # 0x6060 modes of operation: cyclic synchronous position

INC16_MAX = 2**15 - 1       # counts per period, classic frame
INC32_MAX = 2**31 - 1       # counts per period, FD frame
POS32_MAX = 2**31 - 1       # absolute position, counts
FERR16_MAX = 2**15 - 1      # following error field (saturated at this value)


class State(IntEnum):
    """CiA 402 power state machine states (4-bit field of STATUS)."""

    NOT_READY_TO_SWITCH_ON = 0
    SWITCH_ON_DISABLED = 1
    READY_TO_SWITCH_ON = 2
    SWITCHED_ON = 3
    OPERATION_ENABLED = 4
    FAULT = 7


class Fault(IntEnum):
    """Drive fault codes (4-bit field of STATUS)."""

    NONE = 0
    SEQUENCE_GAP = 1           # a setpoint frame is missing: seq ahead of the expected one
    SEQUENCE_DUPLICATE = 2     # duplicate or out-of-order frame: seq at or behind the last one
    CRC = 3                    # CRC-8 of a setpoint frame does not match
    SYNC_WITHOUT_SETPOINT = 4  # SYNC arrived with no setpoint buffered for that period
    SYNC_TIMEOUT = 5           # watchdog: no SYNC for watchdog_periods x Ts
    FOLLOWING_ERROR = 6        # |commanded - actual| above the limit
    SETPOINT_OVERRUN = 7       # more setpoints buffered than the drive's 2-slot buffer holds
    POSITION_RANGE = 8         # absolute commanded position left the int32 range


class Controlword(IntEnum):
    """CiA 402 controlword commands used here."""

    DISABLE_VOLTAGE = 0x00
    SHUTDOWN = 0x06
    SWITCH_ON = 0x07
    ENABLE_OPERATION = 0x0F
    FAULT_RESET = 0x80


class FieldOverflow(ValueError):
    """A value does not fit its frame field (never wrapped)."""


# --- CRC-8/AUTOSAR ------------------------------------------------------------------------------------
def _crc_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


CRC_TABLE = _crc_table(0x2F)
_CRC_NP = np.array(CRC_TABLE, dtype=np.uint8)


def crc8(data: bytes) -> int:
    """CRC-8/AUTOSAR (poly 0x2F, init 0xFF, xorout 0xFF); check value of b"123456789" is 0xDF."""
    crc = 0xFF
    table = CRC_TABLE
    for byte in data:
        crc = table[crc ^ byte]
    return crc ^ 0xFF


# --- ids ----------------------------------------------------------------------------------------------
def setpoint_id(first_node: int, fd: bool = False) -> int:
    """COB-ID of a setpoint frame whose first axis is driven by ``first_node``."""
    return (SETPOINT_FD_BASE if fd else SETPOINT_BASE) + first_node


def groups(node_ids: tuple[int, ...] | list[int], fd: bool = False) -> list[tuple[int, ...]]:
    """Axis indices per setpoint frame: (0,1,2), (3,4,5), ... (classic) or (0..6), ... (FD)."""
    per = AXES_PER_FD_FRAME if fd else AXES_PER_FRAME
    n = len(node_ids)
    return [tuple(range(i, min(i + per, n))) for i in range(0, n, per)]


# --- setpoints ----------------------------------------------------------------------------------------
_SP16 = struct.Struct("<hhhB")
_SP32 = struct.Struct("<iiiiiiiB")


def encode_setpoint(increments: list[int] | tuple[int, ...], seq: int, fd: bool = False) -> bytes:
    """One setpoint frame payload: increments (counts/period, <= 3 classic / 7 FD), seq 0..255."""
    per, limit, packer = ((AXES_PER_FD_FRAME, INC32_MAX, _SP32) if fd
                          else (AXES_PER_FRAME, INC16_MAX, _SP16))
    if len(increments) > per:
        raise FieldOverflow(f"{len(increments)} axes do not fit one frame (max {per})")
    for i, inc in enumerate(increments):
        if not -limit - 1 <= inc <= limit:
            raise FieldOverflow(f"increment {inc} counts/period on field {i} does not fit "
                                f"{'int32' if fd else 'int16'} (|inc| <= {limit})")
    values = list(increments) + [0] * (per - len(increments))
    body = packer.pack(*values, seq & 0xFF)
    return body + bytes([crc8(body)]) + (b"\0\0" if fd else b"")


def decode_setpoint(data: bytes, fd: bool = False) -> tuple[tuple[int, ...], int, bool]:
    """(increments, seq, crc_ok) of a setpoint payload (all 3 or 7 fields)."""
    packer = _SP32 if fd else _SP16
    n = packer.size
    values = packer.unpack_from(data)
    return values[:-1], values[-1], len(data) > n and crc8(data[:n]) == data[n]


def check_increments(inc: np.ndarray, fd: bool, k0: int = 1, axes: tuple[str, ...] = ()) -> None:
    """Raise FieldOverflow naming the first period k and axis whose increment does not fit."""
    limit = INC32_MAX if fd else INC16_MAX
    bad = np.nonzero((inc > limit) | (inc < -limit - 1))
    if bad[0].size:
        row, col = int(bad[0][0]), int(bad[1][0])
        name = axes[col] if col < len(axes) else str(col)
        raise FieldOverflow(
            f"period {k0 + row}: axis {name} increment {int(inc[row, col])} counts/period does not fit "
            f"the {'int32' if fd else 'int16'} setpoint field (|inc| <= {limit}); "
            + ("lower the feed or the resolution" if fd else "use --fd, or lower the feed or resolution"))


def encode_setpoints(inc: np.ndarray, seq0: int, fd: bool = False) -> bytes:
    """Payloads of n consecutive setpoint frames of one group, concatenated (n x DLC bytes).

    ``inc`` is (n, m) int64 counts/period with m <= 3 (classic) / 7 (FD); row i gets seq (seq0 + i) & 255.
    Vectorized twin of ``encode_setpoint`` (tests compare the two byte for byte).
    """
    per, width, dlc = (AXES_PER_FD_FRAME, 4, FD_DLC) if fd else (AXES_PER_FRAME, 2, CLASSIC_DLC)
    n, m = inc.shape
    if m > per:
        raise FieldOverflow(f"{m} axes do not fit one frame (max {per})")
    check_increments(inc, fd)
    buf = np.zeros((n, dlc), dtype=np.uint8)
    fields = np.zeros((n, per), dtype="<i4" if fd else "<i2")
    fields[:, :m] = inc
    body = per * width
    buf[:, :body] = fields.view(np.uint8).reshape(n, body)
    buf[:, body] = (seq0 + np.arange(n)) & 0xFF
    crc = np.full(n, 0xFF, dtype=np.uint8)
    for j in range(body + 1):
        crc = _CRC_NP[crc ^ buf[:, j]]
    buf[:, body + 1] = crc ^ 0xFF
    return buf.tobytes()


# --- control and status -------------------------------------------------------------------------------
_CONTROL = struct.Struct("<HbH")
_STATUS = struct.Struct("<BBih")


def encode_control(controlword: int, mode: int = MODE_CSP, watchdog_periods: int = 0) -> bytes:
    """CONTROL payload: controlword (uint16), mode of operation (int8), SYNC watchdog (uint16 periods)."""
    if not 0 <= watchdog_periods <= 0xFFFF:
        raise FieldOverflow(f"watchdog of {watchdog_periods} periods does not fit uint16")
    return _CONTROL.pack(controlword, mode, watchdog_periods)


def decode_control(data: bytes) -> tuple[int, int, int]:
    """(controlword, mode, watchdog_periods) of a CONTROL payload."""
    return _CONTROL.unpack_from(data)


def encode_status(state: int, fault: int, last_seq: int, position: int, following_error: int) -> bytes:
    """STATUS payload. Position must fit int32 (else FieldOverflow); following error saturates at int16."""
    if not -POS32_MAX - 1 <= position <= POS32_MAX:
        raise FieldOverflow(f"position {position} counts does not fit int32")
    ferr = max(-FERR16_MAX - 1, min(FERR16_MAX, following_error))
    return _STATUS.pack((state & 0x0F) | ((fault & 0x0F) << 4), last_seq & 0xFF, position, ferr)


def decode_status(data: bytes) -> tuple[int, int, int, int, int]:
    """(state, fault, last_seq, position, following_error) of a STATUS payload."""
    sf, seq, pos, ferr = _STATUS.unpack_from(data)
    return sf & 0x0F, sf >> 4, seq, pos, ferr
