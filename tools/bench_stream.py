"""Benchmark of the servo bus (python-can virtual interface, drives in-process on a thread).

1. Throughput without --realtime: periods per second streamed, flow-controlled, with exact verification
   (target >= 20,000 periods/s = 20x real time at Ts = 1 ms), for STATUS every 8 periods (default) and
   every period; reference: a bare python-can loop moving the same frames (SYNC + setpoint per period,
   3 STATUS frames every N periods) without any codec or drive logic, in the same process.
2. --realtime at 1 kHz for --seconds (default 60) of the butterfly streamed forth and back: SYNC lateness
   median / p99 / max, missed periods (lateness >= Ts), and how many SYNC gaps exceeded the default
   3-period watchdog (the run itself uses a relaxed watchdog so that it lasts the whole time).

    python tools/bench_stream.py                 # both parts
    python tools/bench_stream.py --seconds 10    # shorter real-time part
    python tools/bench_stream.py --skip-realtime
"""

from __future__ import annotations

import argparse
import statistics
import struct
import sys
import threading
import time
import uuid
from pathlib import Path

import can
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cnc.bus import Controller, ServoNode  # noqa: E402
from cnc.config import Machine, machine_from_dict  # noqa: E402
from cnc.setpoints import SetpointChunk, SetpointHeader  # noqa: E402

BUTTERFLY = Path(__file__).resolve().parents[1] / "gcode_samples" / "butterfly.nc"


def quintic_counts(n: int) -> np.ndarray:
    u = np.arange(n + 1) / n
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return np.round(np.outer(s, [500.0, -300.0, 100.0]) * 1e4).astype(np.int64)


def chunks_of(counts: np.ndarray, size: int = 2000):
    for k0 in range(0, len(counts), size):
        c = counts[k0:k0 + size]
        yield SetpointChunk(k0, (k0 + np.arange(len(c))) * 1e-3, np.zeros(len(c)), c / 1e4, c)


def header(counts: np.ndarray) -> SetpointHeader:
    return SetpointHeader(("X", "Y", "Z"), 1e-3, (1e4, 1e4, 1e4), counts[0].copy())


def stream(machine: Machine, counts: np.ndarray, realtime: bool = False, priority: int = 0):
    chan = f"bench-{uuid.uuid4().hex}"
    bus = can.Bus(interface="virtual", channel=chan)
    node = ServoNode(can.Bus(interface="virtual", channel=chan), machine).start(priority)
    try:
        return Controller(bus, machine, realtime=realtime).stream(header(counts), chunks_of(counts))
    finally:
        node.stop()
        node.bus.shutdown()
        bus.shutdown()


def bare_reference(n: int, status_every: int) -> float:
    """Periods/s of a bare python-can loop with the same frames and flow control, no codec, no drives."""
    chan = f"bare-{uuid.uuid4().hex}"
    a, b = can.Bus(interface="virtual", channel=chan), can.Bus(interface="virtual", channel=chan)
    payload = struct.pack("<hhhBB", 1, 2, 3, 0, 0)

    def servo():
        k = 0
        while k < n:
            m = b.recv(1.0)
            if m is None:
                return
            if m.arbitration_id == 0x80:
                k += 1
                if k % status_every == 0 or k == n:
                    for node in (1, 2, 3):
                        b.send(can.Message(arbitration_id=0x180 + node, data=struct.pack("<BBih", 4, k & 255, k, 0),
                                           is_extended_id=False))

    th = threading.Thread(target=servo, daemon=True)
    th.start()
    sync = can.Message(arbitration_id=0x80, data=b"", is_extended_id=False)
    acked = 0
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        a.send(can.Message(arbitration_id=0x201, data=payload, is_extended_id=False))
        a.send(sync)
        while k - acked > 64:
            m = a.recv(1.0)
            if m is not None and m.arbitration_id == 0x183:
                acked = k - ((k - m.data[1]) & 255)
    while acked < n:
        m = a.recv(1.0)
        if m is None:
            break
        if m.arbitration_id == 0x183:
            acked = n - ((n - m.data[1]) & 255)
    dt = time.perf_counter() - t0
    th.join(2.0)
    a.shutdown()
    b.shutdown()
    return n / dt


def throughput(periods: int, repeats: int) -> None:
    counts = quintic_counts(periods)
    print(f"== throughput, non-realtime, {periods} periods (quintic 500 mm move), median of {repeats}")
    for every in (8, 1):
        machine = machine_from_dict({"bus": {"status_every": every, "window": max(64, 2 * every)}})
        rates, exact = [], True
        for _ in range(repeats):
            r = stream(machine, counts)
            exact &= r.ok
            rates.append(r.timing["periods_per_s"])
        ref = statistics.median(bare_reference(periods, every) for _ in range(repeats))
        med = statistics.median(rates)
        print(f"status every {every}: {med:,.0f} periods/s (runs {', '.join(f'{x:,.0f}' for x in rates)}), "
              f"exact={exact}; bare python-can loop {ref:,.0f} periods/s; ratio {med / ref:.2f}")


def butterfly_counts() -> np.ndarray:
    from cnc.post import iter_setpoints
    head, chunks = iter_setpoints(str(BUTTERFLY), Machine())
    return np.vstack([c.counts for c in chunks])


def realtime(seconds: float, priority: int) -> None:
    one = butterfly_counts()
    forth_back = np.vstack([one, one[::-1][1:]])
    reps = int(np.ceil(seconds * 1000 / (len(forth_back) - 1)))
    counts = np.vstack([forth_back] + [forth_back[1:]] * (reps - 1))[: int(seconds * 1000) + 1]
    # relaxed watchdog so that a stall does not end the run; the gaps are counted below instead
    machine = machine_from_dict({"servo": {"watchdog_periods": 60000}, "bus": {"realtime_priority": priority}})
    print(f"== realtime 1 kHz, butterfly forth and back, {len(counts) - 1} periods "
          f"({(len(counts) - 1) / 1e3:.0f} s), priority {priority or 'default'}")
    r = stream(machine, counts, realtime=True, priority=priority)
    t = r.timing
    print(f"scheduler {t['scheduler']}; exact={r.ok}; lateness median {t['lateness_median_us']:.0f} us, "
          f"p99 {t['lateness_p99_us']:.0f} us, max {t['lateness_max_us']:.0f} us; missed periods "
          f"(lateness >= 1 ms) {t['missed_periods']} of {r.periods_sent}; elapsed {t['elapsed_s']:.1f} s")
    print(f"largest SYNC gap {t['max_sync_gap_us']:.0f} us; SYNC gaps > 3 ms (each would trip the default "
          f"3-period watchdog): {t['sync_gaps_over_3_periods']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=60000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--skip-realtime", action="store_true")
    ap.add_argument("--skip-throughput", action="store_true")
    args = ap.parse_args()
    if not args.skip_throughput:
        throughput(args.periods, args.repeats)
    if not args.skip_realtime:
        for priority in (0, 10):                  # default scheduling, then SCHED_FIFO 10 (if permitted)
            realtime(args.seconds, priority)


if __name__ == "__main__":
    main()
