"""Fault injection on the setpoint frames (``cnc stream --inject``), for tests and demos.

Per setpoint frame one uniform draw picks at most one of: ``drop`` (not sent), ``corrupt`` (one bit flipped,
so the CRC-8 fails), ``duplicate`` (sent twice), ``delay`` (the transmit queue stalls for the drives' watchdog
time + 1 period before it is sent: a FIFO, so the following SYNC waits too). Probabilities sum to at most 1.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import can
import numpy as np


@dataclass
class Injection:
    """Per setpoint frame probabilities of one (exclusive) injected fault; ``delay`` stalls the TX FIFO."""

    drop: float = 0.0
    corrupt: float = 0.0
    duplicate: float = 0.0
    delay: float = 0.0
    seed: int | None = None

    @classmethod
    def parse(cls, text: str) -> Injection:
        """``drop=P,corrupt=P,duplicate=P,delay=P[,seed=N]`` (any subset, each key at most once: a repeated
        one would silently change the probability asked for). ValueError on bad text."""
        values: dict[str, Any] = {}
        for item in filter(None, (p.strip() for p in text.split(","))):
            key, sep, val = item.partition("=")
            key = key.strip()
            if not sep or key not in ("drop", "corrupt", "duplicate", "delay", "seed"):
                raise ValueError(f"bad --inject item {item!r} (keys: drop, corrupt, duplicate, delay, seed)")
            if key in values:
                raise ValueError(f"--inject {key} given twice in {text!r}")
            try:
                values[key] = int(val) if key == "seed" else float(val)
            except ValueError:
                raise ValueError(f"bad --inject value in {item!r}") from None
            if key != "seed" and not 0.0 <= values[key] <= 1.0:
                raise ValueError(f"--inject {key} must be a probability 0..1, got {val}")
        inj = cls(**values)
        if inj.drop + inj.corrupt + inj.duplicate + inj.delay > 1.0:
            raise ValueError("--inject probabilities must sum to at most 1")
        return inj


class Injector:
    """Applies an Injection to the setpoint frames as they are sent; records what it did."""

    def __init__(self, inj: Injection, stall_s: float) -> None:
        self.rng = random.Random(inj.seed)
        self.edges = np.cumsum([inj.drop, inj.corrupt, inj.duplicate, inj.delay])
        self.stall_s = stall_s
        self.events: list[tuple[int, str]] = []

    def send(self, send: Callable[[can.Message], None], msg: can.Message, period: int) -> int:
        """Send ``msg`` (setpoint of ``period``) through ``send`` or not; returns the frames sent."""
        u = self.rng.random()
        kind = int(np.searchsorted(self.edges, u, side="right"))
        if kind == 0:
            self.events.append((period, "drop"))
            return 0
        if kind == 1:
            self.events.append((period, "corrupt"))
            msg.data[0] ^= 0x01                  # a single bit: CRC-8 detects every one
        elif kind == 3:
            self.events.append((period, "delay"))
            time.sleep(self.stall_s)             # FIFO: everything behind it waits too
        send(msg)
        if kind == 2:
            self.events.append((period, "duplicate"))
            send(can.Message(arbitration_id=msg.arbitration_id, data=msg.data, is_fd=msg.is_fd,
                             is_extended_id=False))
            return 2
        return 1
