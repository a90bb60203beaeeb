"""A planner slower than the drives' watchdog (flow-controlled stream): the controller keeps the drives alive
while it waits, so the motion is the planned one and every drive ends exactly at the planned counts."""

from __future__ import annotations

import time
import uuid

import can

from bus_synthetic import quintic_stream
from cnc.bus import Controller, ServoNode
from cnc.config import machine_from_dict

WATCHDOG_S = 0.2           # [bus] flow_watchdog_s; the planner below stalls 5 x as long between chunks


def _slow(chunks, pause_s):
    for i, c in enumerate(chunks):
        if i:
            time.sleep(pause_s)
        yield c


def _stream(machine, hdr, chunks, **kw):
    channel = f"slow-{uuid.uuid4().hex}"
    ctrl_bus = can.Bus(interface="virtual", channel=channel)
    node = ServoNode(can.Bus(interface="virtual", channel=channel), machine).start()
    try:
        return Controller(ctrl_bus, machine, **kw).stream(hdr, chunks)
    finally:
        node.stop()
        node.bus.shutdown()
        ctrl_bus.shutdown()


def test_planner_stalls_longer_than_the_watchdog_do_not_fault_the_drives():
    machine = machine_from_dict({"bus": {"flow_watchdog_s": WATCHDOG_S, "prefill_periods": 0,
                                         "low_water_periods": 0}})
    hdr, chunks = quintic_stream(1200, (25.0, -12.3457, 3.21), chunk=300)
    result = _stream(machine, hdr, _slow(chunks, 5 * WATCHDOG_S))
    assert result.first_fault is None and not result.error, result
    assert result.ok and result.program_periods == 1200
    # every frame accounted for: SYNC + setpoint per period, 2 setpoints ahead, 4 CONTROL per drive (shutdown,
    # switch on, enable, shutdown), and one life sign per drive per wait of the planner
    assert result.keep_alives >= 3
    assert result.frames_sent == 2 * result.periods_sent + 2 + 3 * 4 + 3 * result.keep_alives
    # the quintic's end in counts of 1e-4 mm, and the sum of the streamed increments equals it
    assert [(d.actual, d.increment_sum, d.following_error) for d in result.drives] == [
        (250000, 250000, 0), (-123457, -123457, 0), (32100, 32100, 0)]
