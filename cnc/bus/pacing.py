"""Real-time pacing: absolute-deadline waits, an optional SCHED_FIFO priority, lateness statistics.

A ``time.sleep`` per loop drifts and wakes late by the OS's whim; the controller instead waits for the absolute
deadline t0 + (k - 1) Ts of SYNC k: it sleeps until ``SPIN_S`` before it and spins the rest on
``time.perf_counter``. A late SYNC is sent at once (periods are never skipped: positions must stay exact), so
lateness does not accumulate once the stall is over.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

SPIN_S = 3e-4          # spin (not sleep) the last 0.3 ms before a deadline


def wait_until(deadline: float) -> None:
    """Return at perf_counter() >= deadline (s): sleep, then spin the last SPIN_S."""
    left = deadline - time.perf_counter()
    if left > SPIN_S:
        time.sleep(left - SPIN_S)
    while time.perf_counter() < deadline:
        pass


@contextlib.contextmanager
def fifo_priority(priority: int) -> Iterator[str]:
    """Run the calling thread under SCHED_FIFO ``priority`` (Linux, needs the right); yields what was set."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        yield "default"
        return
    try:
        old_policy, old_param = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        yield f"default (SCHED_FIFO refused: {exc.strerror})"
        return
    try:
        yield f"SCHED_FIFO {priority}"
    finally:
        os.sched_setscheduler(0, old_policy, old_param)


def lateness_stats(lateness: list[float], ts: float) -> dict[str, Any]:
    """Median / p99 / max lateness (us), missed periods (lateness >= Ts), SYNC gaps above 3 Ts."""
    if not lateness:
        return {}
    lat = np.asarray(lateness)
    out: dict[str, Any] = {
        "lateness_median_us": float(np.median(lat) * 1e6),
        "lateness_p99_us": float(np.percentile(lat, 99) * 1e6),
        "lateness_max_us": float(lat.max() * 1e6),
        "missed_periods": int(np.count_nonzero(lat >= ts)),
    }
    gaps = ts + np.diff(lat)                       # time between consecutive SYNCs, s
    if gaps.size:
        out["max_sync_gap_us"] = float(gaps.max() * 1e6)
        out["sync_gaps_over_3_periods"] = int(np.count_nonzero(gaps > 3 * ts))
    return out
