"""Bus load of the cyclic traffic: worst-case bits per frame (with bit stuffing) against the bit rate.

Classic CAN, 11-bit identifier, n data bytes (Davis, Burns, Bril, Lukkien 2007, eq. 2)::

    bits(n) = 47 + 8 n + floor((34 + 8 n - 1) / 4)

47 = SOF 1 + ID 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + CRC 15 + CRC delimiter 1 + ACK 2 + EOF 7 + IFS 3; the
34 + 8n bits from SOF to the end of the CRC are subject to stuffing, at worst one stuff bit per 4 bits after the
first. n = 8: 135 bits; n = 0 (SYNC): 55 bits.

CAN FD (11-bit identifier, bit-rate switch), as a time: the arbitration phase (SOF..BRS 17 bits and their
4 worst-case stuff bits, CRC delimiter 1, ACK 2, EOF 7, IFS 3 = 34 bits) at the nominal rate, the data phase
(ESI, DLC, data, stuff count 4, CRC 17/21 with its fixed stuff bits) at the data rate; dynamic stuff bits of
the data phase are counted at worst (one per 4 bits), which slightly overestimates.

One period carries: SYNC, one setpoint frame per axis group, and one STATUS frame per axis every
``status_every`` periods (CONTROL frames occur only at enable/disable and are not cyclic).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from .codec import AXES_PER_FD_FRAME, AXES_PER_FRAME, CLASSIC_DLC, FD_DLC, STATUS_DLC

WARN_LOAD = 0.70
MAX_LOAD = 1.00


class BusLoadError(ValueError):
    """The configuration needs more than 100 % of the bus."""


class BusLoadWarning(UserWarning):
    """The configuration needs more than 70 % of the bus."""


def classic_frame_bits(n: int) -> int:
    """Worst-case bits of a classic base-format frame with n (0..8) data bytes, incl. stuffing and IFS."""
    if not 0 <= n <= 8:
        raise ValueError(f"classic CAN carries 0..8 data bytes, not {n}")
    return 47 + 8 * n + (34 + 8 * n - 1) // 4


def fd_frame_time(n: int, bitrate: float, data_bitrate: float) -> float:
    """Worst-case duration (s) of a CAN FD base-format frame with n data bytes (bit-rate switch on)."""
    if n not in (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64):
        raise ValueError(f"{n} is not a CAN FD payload length")
    arbitration = 17 + (17 - 1) // 4 + 1 + 2 + 7 + 3
    crc = 17 if n <= 16 else 21
    dynamic = 1 + 4 + 8 * n
    data = dynamic + dynamic // 4 + 4 + crc + (4 + crc + 3) // 4
    return arbitration / bitrate + data / data_bitrate


@dataclass(frozen=True)
class BusLoad:
    """Per-period traffic and its share of the bus."""

    bits_per_period: float   # nominal-rate bit times per period (FD: time x bitrate)
    frames_per_period: float
    period_s: float
    bitrate: int
    load: float              # 0..: fraction of the bus time used

    def describe(self) -> str:
        return (f"{self.frames_per_period:.3g} frames / {self.bits_per_period:.1f} bits per "
                f"{self.period_s * 1e3:g} ms period at {self.bitrate / 1e6:g} Mbit/s: "
                f"{100 * self.load:.1f} % bus load")


def bus_load(n_axes: int, period_s: float, bitrate: int, *, status_every: int = 1, fd: bool = False,
             data_bitrate: int = 2_000_000, n_setpoint: int | None = None) -> BusLoad:
    """Worst-case cyclic bus load for n_axes drives at Ts = period_s (s) and the given bit rate (bit/s);
    ``n_setpoint`` setpoint frames per period (default: the fewest that hold n_axes)."""
    per = AXES_PER_FD_FRAME if fd else AXES_PER_FRAME
    if n_setpoint is None:
        n_setpoint = -(-n_axes // per)
    status_bits = n_axes * classic_frame_bits(STATUS_DLC) / status_every
    if fd:
        setpoint_bits = n_setpoint * fd_frame_time(FD_DLC, bitrate, data_bitrate) * bitrate
    else:
        setpoint_bits = n_setpoint * classic_frame_bits(CLASSIC_DLC)
    bits = classic_frame_bits(0) + setpoint_bits + status_bits
    frames = 1 + n_setpoint + n_axes / status_every
    return BusLoad(bits, frames, period_s, bitrate, bits / (bitrate * period_s))


def check_bus_load(load: BusLoad) -> BusLoad:
    """Raise BusLoadError above 100 %, warn (BusLoadWarning) above 70 %; return the load."""
    if load.load > MAX_LOAD:
        raise BusLoadError(f"bus overloaded: {load.describe()} (limit 100 %); raise the bit rate, "
                           "the period, or [bus] status_every")
    if load.load > WARN_LOAD:
        warnings.warn(f"high bus load: {load.describe()} (above 70 %)", BusLoadWarning, stacklevel=2)
    return load
