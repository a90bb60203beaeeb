"""Bus load: worst-case frame bits against literature values and a bit-level stuffing simulator; limits."""

from __future__ import annotations

import random
import warnings

import pytest

from cnc.bus.load import (BusLoadError, BusLoadWarning, bus_load, check_bus_load, classic_frame_bits,
                          fd_frame_time)


def _crc15(bits: list[int]) -> list[int]:
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return [(crc >> i) & 1 for i in range(14, -1, -1)]


def _stuffed_length(cob: int, data: bytes) -> int:
    """Real bit count of a classic base frame: build SOF..CRC, stuff it (5 equal bits -> 1 opposite), add tail."""
    bits = [0] + [(cob >> i) & 1 for i in range(10, -1, -1)] + [0, 0, 0]
    bits += [(len(data) >> i) & 1 for i in range(3, -1, -1)]
    for byte in data:
        bits += [(byte >> i) & 1 for i in range(7, -1, -1)]
    bits += _crc15(bits)
    stuffed, run, last = 0, 0, None
    out = []
    for b in bits:
        if b == last:
            run += 1
        else:
            run, last = 1, b
        out.append(b)
        if run == 5:
            out.append(1 - b)
            stuffed += 1
            run, last = 1, 1 - b
    return len(out) + 1 + 2 + 7 + 3          # CRC delimiter, ACK slot + delimiter, EOF, IFS


def test_literature_values():
    # Davis, Burns, Bril, Lukkien 2007: an 11-bit frame of s bytes takes at most 55 + 10 s bit times
    assert [classic_frame_bits(n) for n in range(9)] == [55 + 10 * n for n in range(9)]
    assert classic_frame_bits(8) == 135


def test_no_real_frame_exceeds_the_bound():
    rng = random.Random(5)
    patterns = [bytes(8), bytes([0xFF] * 8), bytes([0x0F, 0x83, 0xE0, 0xF8, 0x3E, 0x0F, 0x83, 0xE0])]
    for n in range(9):
        worst = 0
        for trial in range(400):
            data = patterns[trial % 3][:n] if trial < 3 else bytes(rng.getrandbits(8) for _ in range(n))
            cob = rng.choice([0x080, 0x201, 0x181, 0x000, 0x7FF, rng.getrandbits(11)])
            worst = max(worst, _stuffed_length(cob, data))
        assert 47 + 8 * n <= worst <= classic_frame_bits(n)


def test_three_axis_load_figures():
    # 1 kHz, 3 axes in one setpoint frame, status every period: (55 + 135 + 3 x 135) bits per ms
    assert bus_load(3, 0.001, 1_000_000).load == pytest.approx((55 + 135 + 3 * 135) / 1000)
    # status every 8 periods: 55 + 135 + 3 x 135 / 8
    assert bus_load(3, 0.001, 1_000_000, status_every=8).load == pytest.approx((55 + 135 + 405 / 8) / 1000)
    # REFERENCE section 5: SYNC + one 8-byte frame per axis is in 40-55 % at 1 Mbit/s
    assert 0.40 <= (55 + 3 * 135) / 1000 <= 0.55
    # six axes need two classic setpoint frames
    assert bus_load(6, 0.001, 1_000_000).bits_per_period == 55 + 2 * 135 + 6 * 135


def test_fd_frame_time_hand_computed():
    # 32 bytes: nominal 17 + 4 stuff + 1 + 2 + 7 + 3 = 34 bits; data phase: 1 + 4 + 256 = 261 dynamic bits,
    # + 65 stuff, + 4 stuff count, + CRC-21, + 7 fixed stuff = 358 bits
    assert fd_frame_time(32, 1e6, 2e6) == pytest.approx(34 / 1e6 + 358 / 2e6)
    assert fd_frame_time(8, 1e6, 1e6) < classic_frame_bits(8) / 1e6 + 30e-6
    with pytest.raises(ValueError):
        fd_frame_time(9, 1e6, 2e6)


def test_limits():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_bus_load(bus_load(3, 0.001, 1_000_000))                    # 59.5 %: silent
    with pytest.warns(BusLoadWarning, match="above 70 %"):
        check_bus_load(bus_load(3, 0.001, 250_000, status_every=8))       # 96 %
    with pytest.raises(BusLoadError, match="limit 100 %"):
        check_bus_load(bus_load(3, 0.001, 125_000, status_every=8))       # 192 %
