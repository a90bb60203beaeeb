"""A listener that records every frame on a virtual CAN channel from a thread (for the bus tests)."""

from __future__ import annotations

import threading

import can


class Sniffer:
    """Every frame on ``channel`` (python-can ``virtual``) from its creation until :meth:`stop`."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.frames: list[can.Message] = []
        self._done = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        while True:
            m = self.bus.recv(0.2)
            if m is not None:
                self.frames.append(m)
            elif self._done.is_set():
                return                              # stopped and drained

    def stop(self) -> list[can.Message]:
        """Stop listening (after draining what is queued) and return the frames, oldest first."""
        self._done.set()
        self._th.join(10.0)
        self.bus.shutdown()
        return self.frames
