"""Frame codec: CRC-8 against its catalogue check value and a bitwise reference, struct vs numpy encoders,
the DBC file vs the codec (cantools), and captured virtual-bus traffic decoded with cantools."""

from __future__ import annotations

import threading
import uuid

import can
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc.bus import DBC_PATH
from cnc.bus.codec import (CONTROL_BASE, INC16_MAX, SETPOINT_BASE, SETPOINT_FD_BASE, STATUS_BASE, SYNC_ID,
                           FieldOverflow, check_increments, crc8, decode_control, decode_setpoint, decode_status,
                           encode_control, encode_setpoint, encode_setpoints, encode_status)

cantools = pytest.importorskip("cantools")
DB = cantools.database.load_file(str(DBC_PATH))

int16 = st.integers(-2**15, 2**15 - 1)
int32 = st.integers(-2**31, 2**31 - 1)


def crc8_bitwise(data: bytes) -> int:
    """CRC-8/AUTOSAR bit by bit (no table): poly 0x2F, init 0xFF, xorout 0xFF, no reflection."""
    crc = 0xFF
    for byte in data:
        for bit in range(7, -1, -1):
            top = (crc >> 7) ^ ((byte >> bit) & 1)
            crc = ((crc << 1) & 0xFF) ^ (0x2F if top else 0)
    return crc ^ 0xFF


def test_crc8_catalogue_check_value():
    assert crc8(b"123456789") == 0xDF          # CRC-8/AUTOSAR check value (CRC RevEng catalogue)
    assert crc8_bitwise(b"123456789") == 0xDF


@given(st.binary(min_size=0, max_size=40))
def test_crc8_table_equals_bitwise(data):
    assert crc8(data) == crc8_bitwise(data)


def test_every_single_bit_error_detected():
    frame = encode_setpoint([1234, -5678, 32767], 77)
    for bit in range(64):
        bad = bytearray(frame)
        bad[bit // 8] ^= 1 << (bit % 8)
        assert not decode_setpoint(bytes(bad))[2]


@given(st.lists(int16, min_size=3, max_size=3), st.integers(0, 255))
def test_setpoint_roundtrip(incs, seq):
    incs2, seq2, ok = decode_setpoint(encode_setpoint(incs, seq))
    assert (list(incs2), seq2, ok) == (incs, seq, True)


@given(st.lists(int32, min_size=7, max_size=7), st.integers(0, 255))
def test_setpoint_fd_roundtrip(incs, seq):
    data = encode_setpoint(incs, seq, fd=True)
    assert len(data) == 32
    incs2, seq2, ok = decode_setpoint(data, fd=True)
    assert (list(incs2), seq2, ok) == (incs, seq, True)


@pytest.mark.parametrize("bad", [INC16_MAX + 1, -INC16_MAX - 2, 10**6])
def test_increment_overflow_refused_not_wrapped(bad):
    with pytest.raises(FieldOverflow, match="does not fit"):
        encode_setpoint([0, bad, 0], 1)
    rows = np.array([[0, 0, 0]] * 12 + [[0, bad, 0]])
    with pytest.raises(FieldOverflow, match="period 13: axis Y"):
        check_increments(rows, False, 1, ("X", "Y", "Z"))
    with pytest.raises(FieldOverflow):
        encode_setpoints(rows, 1)


@settings(max_examples=30)
@given(st.lists(st.lists(int16, min_size=3, max_size=3), min_size=1, max_size=40), st.integers(0, 255))
def test_vectorized_encoder_equals_struct(rows, seq0):
    inc = np.array(rows, dtype=np.int64)
    packed = encode_setpoints(inc, seq0)
    expect = b"".join(encode_setpoint(r, (seq0 + i) & 0xFF) for i, r in enumerate(rows))
    assert packed == expect


@settings(max_examples=20)
@given(st.lists(st.lists(int32, min_size=3, max_size=3), min_size=1, max_size=10), st.integers(0, 255))
def test_vectorized_fd_encoder_equals_struct(rows, seq0):
    inc = np.array(rows, dtype=np.int64)
    expect = b"".join(encode_setpoint(r, (seq0 + i) & 0xFF, fd=True) for i, r in enumerate(rows))
    assert encode_setpoints(inc, seq0, fd=True) == expect


# --- the DBC file and the codec agree --------------------------------------------------------------------------
@given(st.lists(int16, min_size=3, max_size=3), st.integers(0, 255))
def test_dbc_setpoint_encoding(incs, seq):
    data = encode_setpoint(incs, seq)
    msg = DB.get_message_by_frame_id(SETPOINT_BASE + 1)
    dbc = msg.encode({"INC_1": incs[0], "INC_2": incs[1], "INC_3": incs[2], "SEQ": seq, "CRC": data[7]})
    assert bytes(dbc) == data


@given(st.lists(int32, min_size=7, max_size=7), st.integers(0, 255))
def test_dbc_fd_setpoint_encoding(incs, seq):
    data = encode_setpoint(incs, seq, fd=True)
    msg = DB.get_message_by_frame_id(SETPOINT_FD_BASE + 1)
    assert msg.is_fd and msg.length == 32
    values = {f"INC_{i + 1}": v for i, v in enumerate(incs)} | {"SEQ": seq, "CRC": data[29]}
    assert bytes(msg.encode(values)) == data


@given(st.integers(0, 15), st.integers(0, 15), st.integers(0, 255), int32, int16)
def test_dbc_status_encoding(state, fault, seq, pos, ferr):
    data = encode_status(state, fault, seq, pos, ferr)
    got = DB.decode_message(STATUS_BASE + 2, data, decode_choices=False)
    assert got == {"STATE": state, "FAULT": fault, "LAST_SEQ": seq, "POSITION": pos, "FOLLOWING_ERROR": ferr}
    assert decode_status(data) == (state, fault, seq, pos, ferr)


def test_status_following_error_saturates_position_refused():
    assert decode_status(encode_status(4, 0, 1, 5, 10**6))[4] == 2**15 - 1
    with pytest.raises(FieldOverflow):
        encode_status(4, 0, 1, 2**31, 0)


@given(st.integers(0, 0xFFFF), st.integers(-128, 127), st.integers(0, 0xFFFF))
def test_dbc_control_encoding(cw, mode, wd):
    data = encode_control(cw, mode, wd)
    assert DB.decode_message(CONTROL_BASE + 3, data, decode_choices=False) == {
        "CONTROLWORD": cw, "MODE": mode, "WATCHDOG": wd}
    assert decode_control(data) == (cw, mode, wd)


def test_dbc_frame_set():
    ids = {m.frame_id: m for m in DB.messages}
    assert ids[SYNC_ID].length == 0
    assert all(ids[SETPOINT_BASE + n].length == 8 for n in (1, 4))
    assert all(ids[STATUS_BASE + n].length == 8 for n in range(1, 8))
    sig = {s.name: s for s in ids[SETPOINT_BASE + 1].signals}
    assert (sig["INC_1"].length, sig["INC_1"].is_signed, sig["SEQ"].length, sig["CRC"].length) == (16, True, 8, 8)


# --- captured traffic decoded with cantools ----------------------------------------------------------------------
def test_captured_traffic_decodes_with_cantools():
    from cnc.bus import Controller, ServoNode
    from cnc.config import Machine
    from bus_synthetic import quintic_stream

    chan = f"codec-{uuid.uuid4().hex}"
    machine = Machine()
    ctrl_bus = can.Bus(interface="virtual", channel=chan)
    drive_bus = can.Bus(interface="virtual", channel=chan)
    sniffer = can.Bus(interface="virtual", channel=chan)
    captured: list[can.Message] = []
    done = threading.Event()

    def sniff():
        while True:
            m = sniffer.recv(0.2)
            if m is not None:
                captured.append(m)
            elif done.is_set():
                return                                  # stopped and drained

    th = threading.Thread(target=sniff, daemon=True)
    th.start()
    node = ServoNode(drive_bus, machine).start()
    try:
        header, chunks = quintic_stream(300, (3.0, -2.0, 0.5))
        result = Controller(ctrl_bus, machine).stream(header, chunks)
    finally:
        node.stop()
        done.set()
        th.join(10.0)
        for b in (ctrl_bus, drive_bus, sniffer):
            b.shutdown()
    assert result.ok
    kinds = set()
    sums = np.zeros(3, dtype=np.int64)
    for m in captured:
        decoded = DB.decode_message(m.arbitration_id, m.data, decode_choices=False)
        name = DB.get_message_by_frame_id(m.arbitration_id).name
        kinds.add(name.split("_")[0])
        if name == "SETPOINT_1":
            incs, seq, ok = decode_setpoint(bytes(m.data))
            assert ok and decoded["CRC"] == crc8(bytes(m.data[:7]))
            assert (decoded["INC_1"], decoded["INC_2"], decoded["INC_3"], decoded["SEQ"]) == (*incs, seq)
            sums += incs
        elif name.startswith("STATUS"):
            assert tuple(decoded.values()) == decode_status(bytes(m.data))
        elif name.startswith("CONTROL"):
            assert tuple(decoded.values()) == decode_control(bytes(m.data))
    assert kinds == {"SYNC", "SETPOINT", "STATUS", "CONTROL"}
    final = np.array([d.planned_final for d in result.drives])
    assert np.array_equal(sums, final)              # all increments on the wire sum to the final counts
